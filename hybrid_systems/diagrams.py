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

from hybrid_systems.scenario import repository_root
from hybrid_systems.station import MakeHybridStation

__all__ = ["normalized_graphviz", "write_diagram", "diagram_text"]

_ID_PATTERN = re.compile(r"\b(cluster|s|_)(\d+)(?=\D)")


def normalized_graphviz(text):
    """Renumbers Drake's system ids (``s12``, ``_19``, ``cluster19...``) in order."""
    mapping = {}

    def repl(match):
        key = match.group(2)
        if key not in mapping:
            mapping[key] = str(len(mapping))
        return f"{match.group(1)}{mapping[key]}"

    return _ID_PATTERN.sub(repl, text)


def diagram_text(scenario, *, scenario_dir=None, max_depth=1):
    """The normalized Graphviz text of the scenario's station."""
    station = MakeHybridStation(scenario, scenario_dir=scenario_dir)
    try:
        return normalized_graphviz(station.diagram.GetGraphvizString(max_depth=max_depth))
    finally:
        station.close()


def write_diagram(scenario, *, name, scenario_dir=None, out_dir=None):
    """Writes ``<out_dir>/<name>.dot`` (and ``.svg`` when graphviz's ``dot`` exists)."""
    out_dir = Path(out_dir) if out_dir is not None else repository_root() / "diagrams"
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
