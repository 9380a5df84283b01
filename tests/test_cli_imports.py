"""The commands import only what they use (benchmarks/bench_cli_startup.py measures the
time; this checks the property that makes it fast, in fresh processes).

- ``list`` reads YAML: no Drake, no SciPy, no pandas;
- ``validate`` needs Drake's YAML loader and the schema, not SciPy's optimizers or
  linear algebra, matplotlib or pandas;
- the runner (what ``run`` and every sweep worker imports) loads neither matplotlib
  (only a run that draws its plot does) nor scipy.optimize (only the gain design);
- ``design`` (the analysis modules) draws nothing and loads no matplotlib;
- a command imports its own module of ``hybrid_systems.commands`` and no other
  command's (``cli._COMMANDS``, the one table).
"""

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
HEAVY = ("pydrake", "scipy", "scipy.optimize", "scipy.linalg", "matplotlib", "pandas")


def _modules_after(code):
    probe = (code + "\nimport json, sys\n"
             f"print(json.dumps({{m: m in sys.modules for m in {list(HEAVY)!r}}}))\n")
    out = subprocess.run([sys.executable, "-c", probe], cwd=REPO, capture_output=True,
                         text=True, timeout=300, env=dict(os.environ, PYTHONPATH=str(REPO)))
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def _cli(*args):
    return ("from hybrid_systems.cli import main\n"
            f"assert main({list(args)!r}) == 0\n")


def test_list_reads_yaml_only():
    loaded = _modules_after(_cli("list", str(REPO / "scenarios" / "fig5_designed.yaml")))
    assert not any(loaded.values()), loaded


def test_validate_needs_no_scipy_matplotlib_or_pandas():
    loaded = _modules_after(_cli("validate", str(REPO / "scenarios" / "fig5_designed.yaml")))
    assert loaded["pydrake"]
    assert not any(loaded[m] for m in HEAVY if m != "pydrake"), loaded


def test_the_runner_loads_no_plotting_and_no_optimizer():
    loaded = _modules_after("import hybrid_systems.runner")
    assert loaded["pydrake"] and loaded["pandas"]
    assert not loaded["matplotlib"] and not loaded["scipy.optimize"], loaded


def test_every_command_has_its_handler_in_the_table():
    from hybrid_systems import cli

    sub = next(a for a in cli._parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert set(sub.choices) == set(cli._COMMANDS)
    for command in sub.choices:
        assert callable(cli._handler(command)), command


def _command_modules_after(*args):
    probe = (_cli(*args) + "import json, sys\n"
             "print(json.dumps(sorted(m for m in sys.modules "
             "if m.startswith('hybrid_systems.commands.'))))\n")
    out = subprocess.run([sys.executable, "-c", probe], cwd=REPO, capture_output=True,
                         text=True, timeout=300, env=dict(os.environ, PYTHONPATH=str(REPO)))
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_a_command_imports_only_its_own_module():
    scenarios = str(REPO / "scenarios" / "fig5_designed.yaml")
    assert _command_modules_after("list", scenarios) == [
        "hybrid_systems.commands.common", "hybrid_systems.commands.listing"]
    assert _command_modules_after("validate", scenarios) == [
        "hybrid_systems.commands.common", "hybrid_systems.commands.scenario"]


def test_the_analysis_loads_matplotlib_only_to_draw():
    loaded = _modules_after("import hybrid_systems.commands.analysis")
    assert loaded["scipy.optimize"] and not loaded["matplotlib"], loaded
