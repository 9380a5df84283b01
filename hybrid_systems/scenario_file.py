"""Reading scenario files as raw YAML, and listing their scenarios.

PyYAML only (no Drake, no schema): ``hybrid-sim list`` needs nothing more,
and :mod:`hybrid_systems.scenario` builds the typed loading on top of it.
"""

from pathlib import Path

import yaml

from hybrid_systems.errors import Problem, ScenarioError
from hybrid_systems.tagged_yaml import read_tagged_yaml

__all__ = ["MAX_SCENARIO_BYTES", "read_raw", "list_scenarios"]

#: Largest scenario file (or --scenario_text) read, bytes. Scenario files are
#: a few kB; a larger one is a mistake (a data file, a generated list) and
#: would make the YAML parser hold gigabytes before any check could run.
MAX_SCENARIO_BYTES = 1 << 20


def read_raw(filename=None, data=None):
    """The raw YAML of a scenario file (or of ``data``, --scenario_text), tags kept as
    :class:`~hybrid_systems.tagged_yaml.Tagged`; ScenarioError for a file that cannot be read."""
    if filename is not None:
        path = Path(filename)
        if path.is_dir():
            raise ScenarioError(filename=filename, problems=[Problem(
                "", "is a directory, not a scenario file")])
        size = path.stat().st_size
        if size > MAX_SCENARIO_BYTES:
            raise ScenarioError(filename=filename, problems=[Problem(
                "", f"is {size / 1e6:.1f} MB; a scenario file may hold at most "
                    f"{MAX_SCENARIO_BYTES // 1024} KiB (is it a scenario file?)")])
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError) as exc:
            raise ScenarioError(filename=filename, problems=[Problem(
                "", f"cannot be read: {exc}")]) from exc
    else:
        text = data
        if len(text.encode()) > MAX_SCENARIO_BYTES:
            raise ScenarioError(filename=None, problems=[Problem(
                "", f"--scenario_text holds {len(text.encode())} bytes; at most "
                    f"{MAX_SCENARIO_BYTES} are read")])
    try:
        return read_tagged_yaml(text) or {}
    except yaml.YAMLError as exc:
        raise ScenarioError(filename=filename, problems=[Problem("", f"not valid YAML: {exc}")])


def list_scenarios(filename: "PathLike") -> "list[tuple[str, str]]":
    """Names and descriptions of the scenarios in a file, in file order."""
    path = Path(filename)
    if not path.exists():
        raise ScenarioError(filename=filename, problems=[Problem("", "file not found")])
    raw = read_raw(filename=path)
    if not isinstance(raw, dict):
        raise ScenarioError(filename=filename, problems=[Problem(
            "", "a scenario file is a mapping from scenario names to scenarios")])
    out = []
    for name, body in raw.items():
        desc = body.get("description", "") if isinstance(body, dict) else ""
        out.append((str(name), desc))
    return out
