"""The FMU file a scenario names: :func:`resolve_fmu_path`, the one place that turns a
scenario's ``environment.fmu_path`` into an existing FMU file (building our own FMUs into
the per-user cache on demand) or raises :class:`FmuPathError` saying where it looked.

Where the project's files are (the checkout, the data folders, the cache, our own FMU
names) is :mod:`hybrid_systems.locations`, which the FMU build reads too: the build
imports that module, not this one, so the on-demand build below closes no import circle.

This module imports neither pydrake nor fmpy.
"""

from __future__ import annotations

import os
from pathlib import Path

from hybrid_systems.errors import ConfigError
from hybrid_systems.locations import own_fmu_names, parse_own_fmu_name, repository_root

__all__ = [
    "FmuPathError",
    "resolve_fmu_path",
]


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
