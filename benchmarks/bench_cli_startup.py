"""Start-up cost of the command line: ``run``, ``validate`` and ``list`` against their floors.

Run::

    python benchmarks/bench_cli_startup.py              # 5 rounds
    python benchmarks/bench_cli_startup.py --rounds 9

Every figure is a fresh process (``python -m hybrid_systems.cli ...`` from
this checkout), timed from start to exit; the commands are interleaved
round by round, and each figure is the median over the rounds, so other jobs
on the machine shift all of them alike. Measured in one run:

- ``python_start_s``: ``python -c pass``;
- ``reference_s``: ``import pydrake.all``, then the scenario loaded and
  resolved and its station built (``MakeHybridStation``): the work a run
  cannot avoid before it simulates;
- ``run_s``: ``hybrid-sim run`` of the same scenario for 0.1 s simulated
  (writes signals.csv, metrics.json, plot.png); ``run_ratio`` = run_s /
  reference_s (goal <= 1.5);
- ``validate_s``, ``list_s``: ``hybrid-sim validate`` / ``list`` of the file;
  ``validate_beyond_python_s``, ``list_beyond_python_s``: minus python_start_s
  (goal: well under 1 s).

The scenario: ``--file`` / ``--scenario`` (default scenarios/fig3_damping_40.yaml,
gains given; ``--file scenarios/fig5_designed.yaml`` adds the gain design,
which needs scipy.optimize). Writes benchmarks/results/bench_cli_startup.json.
Not part of the test run.
"""

import argparse
import datetime
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

__all__ = ["commands", "measure", "main"]

GOAL_RUN_RATIO = 1.5
GOAL_BEYOND_PYTHON_S = 1.0

_REFERENCE = """
import sys
import pydrake.all  # noqa: F401
from hybrid_systems.resolve import resolve_scenario
from hybrid_systems.scenario import load_scenario
from hybrid_systems.station import MakeHybridStation
scenario, name, folder = load_scenario(sys.argv[1], sys.argv[2] or None,
                                       scenario_text="{duration_s: 0.1}")
MakeHybridStation(resolve_scenario(scenario, folder, validate=False))
"""


def commands(file, scenario, out_dir):
    cli = [sys.executable, "-m", "hybrid_systems.cli"]
    pick = ["--scenario", scenario] if scenario else []
    return {
        "python_start_s": [sys.executable, "-c", "pass"],
        "import_pydrake_all_s": [sys.executable, "-c", "import pydrake.all"],
        "reference_s": [sys.executable, "-c", _REFERENCE, str(file), scenario or ""],
        "run_s": cli + ["run", str(file), *pick, "--scenario_text", "{duration_s: 0.1}",
                        "--out", str(out_dir), "--no-progress"],
        "validate_s": cli + ["validate", str(file), *pick],
        "list_s": cli + ["list", str(file)],
    }


def _time(cmd):
    start = time.perf_counter()
    subprocess.run(cmd, check=True, cwd=ROOT, stdout=subprocess.DEVNULL,
                   env=dict(os.environ, PYTHONPATH=str(ROOT)))
    return time.perf_counter() - start


def measure(file, scenario=None, rounds=5):
    """Median wall time of each command over ``rounds`` interleaved rounds, and the ratios."""
    with tempfile.TemporaryDirectory(prefix="bench-cli-") as tmp:
        cmds = commands(file, scenario, Path(tmp) / "run")
        for cmd in cmds.values():  # warm the file cache and the .pyc files
            _time(cmd)
        samples = {k: [] for k in cmds}
        for _ in range(rounds):
            for key, cmd in cmds.items():
                samples[key].append(_time(cmd))
    figures = {k: statistics.median(v) for k, v in samples.items()}
    figures["run_ratio"] = figures["run_s"] / figures["reference_s"]
    figures["validate_beyond_python_s"] = figures["validate_s"] - figures["python_start_s"]
    figures["list_beyond_python_s"] = figures["list_s"] - figures["python_start_s"]
    figures["samples"] = samples
    return figures


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--file", default=str(ROOT / "scenarios" / "fig3_damping_40.yaml"))
    parser.add_argument("--scenario", default=None)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--json", default=str(ROOT / "benchmarks" / "results" /
                                              "bench_cli_startup.json"))
    args = parser.parse_args(argv)
    figures = measure(args.file, args.scenario, args.rounds)
    figures.update({
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "file": args.file, "scenario": args.scenario, "rounds": args.rounds,
        "load_average": os.getloadavg()})
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(figures, indent=2) + "\n")
    f = figures
    print(f"{Path(args.file).name}, medians of {args.rounds} rounds (load average "
          f"{f['load_average'][0]:.1f}):")
    print(f"  python -c pass {f['python_start_s']:.2f} s; import pydrake.all "
          f"{f['import_pydrake_all_s']:.2f} s; + station build (reference) "
          f"{f['reference_s']:.2f} s")
    print(f"  run 0.1 s {f['run_s']:.2f} s = {f['run_ratio']:.2f} x reference "
          f"(goal <= {GOAL_RUN_RATIO})")
    print(f"  validate {f['validate_s']:.2f} s, {f['validate_beyond_python_s']:.2f} s beyond "
          f"Python's start; list {f['list_s']:.2f} s, {f['list_beyond_python_s']:.2f} s beyond "
          f"(goal: well under {GOAL_BEYOND_PYTHON_S:g} s)")
    print(f"figures in {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
