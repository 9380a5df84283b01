"""Where the project's files are: one source for the data root, the cache and our FMUs' names.

The package runs from a source checkout (editable install, ``PYTHONPATH``) or
from a plain ``pip install .`` into site-packages. The data it needs comes from
the same place in both cases:

- :func:`repository_root`: the checkout root (holds ``pyproject.toml``,
  ``fmus/src`` and ``scenarios/``), or None for an installed package;
- :func:`fmu_sources_dir`: the FMUs' C sources, ``fmus/src`` of the checkout or
  the package data ``hybrid_systems/_fmu_sources`` of an install;
- :func:`scenarios_dir`: the shipped scenarios, ``scenarios/`` of the checkout
  or the package data ``hybrid_systems/_scenarios``;
- :func:`cache_dir`: the per-user cache where the project's own FMUs are built
  (``platformdirs.user_cache_dir("hybrid-systems")``; the environment variable
  ``HYBRID_SIM_CACHE_DIR`` overrides it), never site-packages;
- :func:`own_fmu_names`, :func:`parse_own_fmu_name`: the file names of the project's
  own FMUs.

The FMU path of a scenario is resolved by :func:`hybrid_systems.paths.resolve_fmu_path`.
This module imports nothing of the package: the FMU build and the path resolution both
read it.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import platformdirs

__all__ = [
    "CACHE_DIR_ENV",
    "OWN_FMU_MODELS",
    "OWN_FMI_VERSIONS",
    "repository_root",
    "fmu_sources_dir",
    "scenarios_dir",
    "cache_dir",
    "own_fmu_names",
    "parse_own_fmu_name",
]

#: Environment variable that overrides the per-user cache folder (tests, CI).
CACHE_DIR_ENV = "HYBRID_SIM_CACHE_DIR"

#: The project's own FMU models and FMI versions (``fmu_models.MODELS`` checks
#: that it builds exactly these).
OWN_FMU_MODELS = ("GuidedSpring", "SpringDamperWall", "VelocityControlledArm",
                  "CartesianApproach")
OWN_FMI_VERSIONS = (2, 3)

_PACKAGE_DIR = Path(__file__).resolve().parent
_OWN_NAME = re.compile(r"^(?P<model>[A-Za-z]+)_fmi(?P<version>\d+)\.fmu$")


def repository_root() -> Path | None:
    """The source checkout the package runs from, or None for an installed package.

    A checkout is recognised by ``pyproject.toml`` and ``fmus/src`` next to
    the package folder; an installed package has neither beside it.
    """
    root = _PACKAGE_DIR.parent
    if (root / "pyproject.toml").is_file() and (root / "fmus" / "src").is_dir():
        return root
    return None


def _data_dir(package_data: str, checkout_relative: str) -> Path:
    installed = _PACKAGE_DIR / package_data
    if installed.is_dir():
        return installed
    root = repository_root()
    if root is not None and (root / checkout_relative).is_dir():
        return root / checkout_relative
    raise FileNotFoundError(
        f"neither {installed} (an installed package's data) nor <checkout>/{checkout_relative} "
        f"exists; reinstall the package (pip install .) or run from a source checkout")


def fmu_sources_dir() -> Path:
    """The FMUs' C sources (``common/``, ``models/``)."""
    return _data_dir("_fmu_sources", "fmus/src")


def scenarios_dir() -> Path:
    """The scenario files shipped with the project."""
    return _data_dir("_scenarios", "scenarios")


def cache_dir() -> Path:
    """The per-user cache folder of the project (not created here).

    ``$HYBRID_SIM_CACHE_DIR`` if set and not empty, else
    ``platformdirs.user_cache_dir("hybrid-systems")`` (``~/.cache/hybrid-systems``
    on Linux, honouring ``XDG_CACHE_HOME``).
    """
    override = os.environ.get(CACHE_DIR_ENV, "")
    if override:
        return Path(override).expanduser().resolve()
    return Path(platformdirs.user_cache_dir("hybrid-systems", appauthor=False))


def own_fmu_names() -> list[str]:
    """File names of the project's own FMUs, e.g. ``GuidedSpring_fmi2.fmu``."""
    return [f"{m}_fmi{v}.fmu" for m in OWN_FMU_MODELS for v in OWN_FMI_VERSIONS]


def parse_own_fmu_name(name: str) -> tuple[str, int] | None:
    """(model, FMI version) if ``name`` is one of :func:`own_fmu_names`, else None."""
    match = _OWN_NAME.match(name)
    if not match:
        return None
    model, version = match["model"], int(match["version"])
    if model in OWN_FMU_MODELS and version in OWN_FMI_VERSIONS:
        return model, version
    return None
