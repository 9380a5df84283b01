"""Graphviz of a scenario's station diagram, normalized so it can be kept in git.

Drake numbers systems by a process-wide counter, so two builds of the same
diagram differ only in those numbers; ``normalized_graphviz`` renumbers them in
order of appearance, so the shipped ``diagrams/*.dot`` can be checked for being
current.
"""

import re
import shutil
import subprocess
from pathlib import Path

from hybrid_systems.station import MakeHybridStation

__all__ = ["normalized_graphviz", "write_diagram", "diagram_text"]

_ID_PATTERN = re.compile(r"(?<![A-Za-z0-9])(clusters|cluster|s|_)(\d+)(?=\D)")


_EDGE = re.compile(r"^s\d+:y\d+:e -> s\d+:u\d+:w$")


def normalized_graphviz(text):
    """Renumbers Drake's system ids (``s12``, ``_19``, ``cluster19...``) in order,
    and sorts each run of edge lines (Drake emits connections in pointer order)."""
    mapping = {}

    def repl(match):
        key = match.group(2)
        if key not in mapping:
            mapping[key] = str(len(mapping))
        return f"{match.group(1)}{mapping[key]}"

    lines = _ID_PATTERN.sub(repl, text).split("\n")
    out, run = [], []
    for line in lines + [None]:
        if line is not None and _EDGE.match(line):
            run.append(line)
            continue
        out.extend(sorted(run))
        run = []
        if line is not None:
            out.append(line)
    return "\n".join(out)


def diagram_text(scenario, *, scenario_dir=None, max_depth=1):
    """The normalized Graphviz text of the scenario's station."""
    station = MakeHybridStation(scenario, scenario_dir=scenario_dir)
    try:
        return normalized_graphviz(station.diagram.GetGraphvizString(max_depth=max_depth))
    finally:
        station.close()


def write_diagram(scenario, *, name, scenario_dir=None, out_dir=None):
    """Writes ``<out_dir>/<name>.dot`` (and ``.svg`` when graphviz's ``dot`` exists).

    ``out_dir`` defaults to the current folder (never into the installed
    package); the repository's shipped ones are ``--out-dir diagrams``.
    """
    out_dir = Path(out_dir) if out_dir is not None else Path.cwd()
    out_dir.mkdir(parents=True, exist_ok=True)
    dot_path = out_dir / f"{name}.dot"
    dot_path.write_text(diagram_text(scenario, scenario_dir=scenario_dir))
    paths = [dot_path]
    dot = shutil.which("dot")
    if dot is not None:
        svg_path = out_dir / f"{name}.svg"
        subprocess.run([dot, "-Tsvg", str(dot_path), "-o", str(svg_path)], check=True)
        paths.append(svg_path)
    return paths
