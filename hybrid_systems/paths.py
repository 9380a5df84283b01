"""PROVISIONAL (replaced by the FMU branch): one FMU path resolution."""
from pathlib import Path

from hybrid_systems.errors import ConfigError


def resolve_fmu_path(fmu_path, scenario_dir=None):
    from hybrid_systems.environments.fmu import resolve_fmu_path as _old
    path = _old(fmu_path, scenario_dir)
    if path is None or not Path(path).is_file():
        raise ConfigError("FMU file not found", field="environment.fmu_path", value=fmu_path)
    return Path(path).resolve()
