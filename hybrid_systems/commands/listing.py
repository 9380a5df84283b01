"""``hybrid-sim list``: the scenarios of a file, read as YAML (no Drake, no SciPy, no
pandas: tests/test_cli_imports.py)."""

from hybrid_systems.commands.common import EXIT_OK
from hybrid_systems.scenario_file import list_scenarios

__all__ = ["cmd_list"]


def cmd_list(args):
    for name, desc in list_scenarios(args.file):
        print(f"{name}\t{desc}")
    return EXIT_OK
