"""Where the project's files are: one source for the data root, the cache and FMU paths.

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
- :func:`resolve_fmu_path`: the one place that turns a scenario's
  ``environment.fmu_path`` into an existing FMU file (building our own FMUs into
  the cache on demand) or raises :class:`FmuPathError` saying where it looked.

This module imports neither pydrake nor fmpy.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from hybrid_systems.errors import ConfigError

__all__ = [
    "CACHE_DIR_ENV",
    "OWN_FMU_MODELS",
    "OWN_FMI_VERSIONS",
    "FmuPathError",
    "repository_root",
    "fmu_sources_dir",
    "scenarios_dir",
    "cache_dir",
    "own_fmu_names",
    "parse_own_fmu_name",
    "resolve_fmu_path",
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


class FmuPathError(ConfigError):
    """``environment.fmu_path`` names no usable FMU file.

    Attributes: ``path`` (the value as given), ``searched`` (every absolute
    path looked at, in order) and ``is_directory`` (a searched path exists
    but is a folder).
    """

    def __init__(self, message, *, path, searched=(), is_directory=False):
        self.path = path
        self.searched = [Path(p) for p in searched]
        self.is_directory = is_directory
        super().__init__(message, field="environment.fmu_path")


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
    # lazy: platformdirs is heavy; loaded only when this runs
    import platformdirs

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


def _is_legacy_build(candidate: Path) -> bool:
    """An archive in the checkout's own ``fmus/`` folder: where builds went before
    the cache; such a file may be stale, so our own names never resolve to it."""
    root = repository_root()
    return root is not None and candidate.resolve().parent == (root / "fmus").resolve()


def resolve_fmu_path(fmu_path, scenario_dir=None) -> Path:
    """The existing, absolute FMU file that ``environment.fmu_path`` names.

    Parameters
    ----------
    fmu_path : str or os.PathLike
        As written in the scenario. ``~`` is expanded.
    scenario_dir : str or os.PathLike, optional
        Folder of the scenario file.

    Returns
    -------
    pathlib.Path
        An absolute path of an existing file.

    Rules, in order:

    1. An absolute path is taken as is.
    2. A relative path is looked up in the scenario's folder, then in the
       current working folder.
    3. One of the project's own FMUs written as ``<Model>_fmi<2|3>.fmu`` or
       ``fmus/<Model>_fmi<2|3>.fmu`` that step 2 did not find resolves to the
       build in the per-user cache, built on demand
       (:func:`hybrid_systems.fmu_build.ensure_fmu`, the one place that builds
       on demand). Archives in the checkout's own ``fmus/`` folder (the old
       build location) are skipped for these names.
    4. Any other relative path is looked up in the checkout root and its
       ``fmus/`` folder (source checkouts only).

    Raises
    ------
    FmuPathError
        (a ConfigError, field ``environment.fmu_path``) when nothing usable was
        found: the message lists every place looked in, says "is a directory"
        for a folder, and for our own FMU names says how to build them.
    """
    text = os.fspath(fmu_path) if fmu_path is not None else ""
    if not str(text).strip():
        raise FmuPathError(f"is empty; name an FMU file, e.g. fmus/{own_fmu_names()[0]}",
                           path=fmu_path)
    path = Path(text).expanduser()
    own = parse_own_fmu_name(path.name) if not path.is_absolute() else None
    own_spelling = own is not None and path.parent in (Path("."), Path("fmus"))

    found, searched, directories = _look_up(_candidates(path, scenario_dir, own_spelling),
                                            skip_legacy_builds=own_spelling)
    if found is not None:
        return found
    if own_spelling:
        return _own_fmu_build(own, text, fmu_path, searched)
    raise _not_found(text, fmu_path, path, own, searched, directories)


def _candidates(path: Path, scenario_dir, own_spelling: bool) -> list[Path]:
    """Where a written FMU path may be, in the order of the rules 1, 2 and 4."""
    candidates: list[Path] = []
    if path.is_absolute():
        candidates.append(path)
    else:
        if scenario_dir is not None:
            candidates.append(Path(scenario_dir).expanduser().resolve() / path)
        candidates.append(Path.cwd() / path)
        root = repository_root()
        if root is not None and not own_spelling:
            candidates += [root / path, root / "fmus" / path]
    return candidates


def _look_up(candidates, *, skip_legacy_builds: bool):
    """(the first candidate that is a file or None, every place looked in, the
    candidates that are folders)."""
    searched, directories = [], []
    for candidate in candidates:
        candidate = Path(os.path.abspath(candidate))
        if candidate in searched:
            continue
        searched.append(candidate)
        if skip_legacy_builds and _is_legacy_build(candidate):
            continue
        if candidate.is_file():
            return candidate, searched, directories
        if candidate.is_dir():
            directories.append(candidate)
    return None, searched, directories


def _own_fmu_build(own, text, fmu_path, searched) -> Path:
    """Rule 3: the build of one of our own FMUs in the per-user cache, built on demand."""
    # lazy: the submodule loads pydrake; keeps it out of importing paths
    from hybrid_systems import fmu_build

    model, version = own
    try:
        built = fmu_build.ensure_fmu(model, version)
    except fmu_build.FmuBuildError as exc:
        raise FmuPathError(
            f"{text!r} is the project's own FMU, but building it into "
            f"{fmu_build.default_out_dir()} failed: {str(exc).splitlines()[0]} (looked "
            f"first in: {', '.join(map(str, searched))}); see the full compiler "
            f"output with `hybrid-sim build-fmus`", path=fmu_path,
            searched=searched + [fmu_build.fmu_path(model, version)]) from exc
    return Path(built).resolve()


def _not_found(text, fmu_path, path: Path, own, searched, directories) -> FmuPathError:
    """The error for a path that names no file: every place looked in, and a hint."""
    where = ", ".join(str(p) for p in searched)
    if directories:
        return FmuPathError(f"{text!r} is a directory, not an FMU file: {directories[0]} "
                            f"(looked in: {where})", path=fmu_path, searched=searched,
                            is_directory=True)
    message = f"FMU file not found: {text!r} (looked in: {where})"
    if own is not None:
        message += (f"; {path.name} is one of the project's own FMUs: write "
                    f"'fmus/{path.name}' to use the build in the per-user cache (built on "
                    f"first use), or build a copy there with "
                    f"`hybrid-sim build-fmus --out-dir {path.parent}`")
    elif path.suffix == ".fmu" and path.name.lower() in {n.lower() for n in own_fmu_names()}:
        message += f"; the project's own FMUs are spelled {own_fmu_names()}"
    elif path.suffix != ".fmu":
        message += "; an FMU file ends in .fmu"
    else:
        message += (f"; the project's own FMUs are {own_fmu_names()} (write them as "
                    f"fmus/<name>; `hybrid-sim build-fmus` builds them)")
    return FmuPathError(message, path=fmu_path, searched=searched)
