"""Soak benchmark of sweeps: a long sweep on recycled workers against one run's memory.

Run::

    python benchmarks/bench_sweep_soak.py                  # 2,000 points of 0.15 s, 2 workers
    python benchmarks/bench_sweep_soak.py --points 200     # shorter
    python benchmarks/bench_sweep_soak.py --points-per-worker 0   # no recycling (to see the leak)

The sweep: Fig. 5 (scenarios/fig5_designed.yaml) over the plate stiffness
(``--points`` values, 300 to 3000 N/m, log spaced), each run ``--duration``
simulated seconds, through ``run_sweep`` with the default local backend
(spawn pool, ``max_tasks_per_child=--points-per-worker``).

Figures, measured in one run of this script:

- ``single_run_peak_rss_MiB``: the peak RSS (``ru_maxrss``) of a fresh
  process that imports the runner and runs one point of the sweep;
- ``worker_peak_rss_MiB``: the largest peak RSS any worker process reached
  over the sweep (each point reports its process's ``ru_maxrss`` after it
  ran, through a task that wraps ``run_point``);
- ``rss_ratio``: the two above divided (goal <= 1.5);
- ``worker_processes``: the distinct worker pids (recycling replaces a
  worker every ``--points-per-worker`` points), and the wall time.

Writes benchmarks/results/bench_sweep_soak.json. Not part of the test run.
"""

import argparse
import datetime
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import RESULTS_DIR, ROOT, machine_info  # noqa: E402

from hybrid_systems.sweep import (POINTS_PER_WORKER, parse_sweep, read_journal,  # noqa: E402
                                  resolve_sweep, run_point, run_sweep)

__all__ = ["sweep_spec", "run_point_with_rss", "main"]

GOAL_RSS_RATIO = 1.5


def sweep_spec(points, duration_s):
    node = {"base": {"file": str(ROOT / "scenarios" / "fig5_designed.yaml")},
            "overrides": {"duration_s": duration_s},
            "factors": [{"path": "environment.stiffness_N_per_m",
                         "log_range": {"start": 300.0, "stop": 3000.0, "num": points}}]}
    return parse_sweep("bench_sweep_soak", node,
                       filename=ROOT / "benchmarks" / "bench_sweep_soak.yaml")


def _peak_rss_mib():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB on Linux


def run_point_with_rss(task):
    """run_point, and the worker process's peak RSS after the point (MiB) in the outcome."""
    outcome = run_point(task)
    outcome["worker_peak_rss_MiB"] = _peak_rss_mib()
    outcome["worker_pid"] = os.getpid()
    return outcome


_SINGLE = """
import json, sys
sys.path.insert(0, {bench!r})
from bench_sweep_soak import run_point_with_rss, sweep_spec
from hybrid_systems.sweep import resolve_sweep, tasks_for
resolved = resolve_sweep(sweep_spec({points}, {duration}))
outcome = run_point_with_rss(tasks_for(resolved)[0])
print(json.dumps({{"status": outcome["status"], "rss": outcome["worker_peak_rss_MiB"]}}))
"""


def single_run_rss(points, duration_s):
    """Peak RSS of a fresh process that runs one point (what a worker holds after one)."""
    code = _SINGLE.format(bench=str(Path(__file__).resolve().parent), points=points,
                          duration=duration_s)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env=dict(os.environ, PYTHONPATH=str(ROOT)))
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["status"] == "ok", result
    return result["rss"]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--points", type=int, default=2000)
    parser.add_argument("--duration", type=float, default=0.15,
                        help="simulated seconds a point (default 0.15)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--points-per-worker", type=int, default=POINTS_PER_WORKER)
    parser.add_argument("--json", default=str(RESULTS_DIR / "bench_sweep_soak.json"))
    args = parser.parse_args(argv)

    single = single_run_rss(args.points, args.duration)
    resolved = resolve_sweep(sweep_spec(args.points, args.duration), allow_large=True)
    with tempfile.TemporaryDirectory(prefix="bench-soak-") as tmp:
        start = time.perf_counter()
        summary = run_sweep(resolved, Path(tmp) / "out", workers=args.workers,
                            progress=sys.stderr.isatty(), task_fn=run_point_with_rss,
                            points_per_worker=args.points_per_worker)
        wall = time.perf_counter() - start
        outcomes = list(read_journal(Path(tmp) / "out" / "runs.jsonl").values())
    rss = [o["worker_peak_rss_MiB"] for o in outcomes if "worker_peak_rss_MiB" in o]
    pids = {o["worker_pid"] for o in outcomes if "worker_pid" in o}
    peak = max(rss)
    figures = {
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "machine": machine_info(),
        "points": args.points, "duration_s": args.duration, "workers": args.workers,
        "points_per_worker": args.points_per_worker,
        "points_ok": summary.ok, "points_failed": summary.failed,
        "single_run_peak_rss_MiB": single, "worker_peak_rss_MiB": peak,
        "rss_ratio": peak / single, "goal_rss_ratio": GOAL_RSS_RATIO,
        "worker_processes": len(pids), "sweep_wall_time_s": wall,
        "load_average_after": os.getloadavg(),
    }
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(figures, indent=2) + "\n")
    recycling = (f"a worker replaced every {args.points_per_worker} points"
                 if args.points_per_worker else "no worker replaced")
    print(f"soak: {args.points} points of {args.duration:g} s on {args.workers} workers, "
          f"{recycling} ({len(pids)} worker processes), {summary.ok} ok, {summary.failed} "
          f"failed, {wall:.0f} s")
    print(f"  peak worker RSS {peak:.0f} MiB / single run RSS {single:.0f} MiB = "
          f"{peak / single:.2f} (goal <= {GOAL_RSS_RATIO})")
    print(f"figures in {args.json}")
    return 0 if summary.failed == 0 else 3


if __name__ == "__main__":
    sys.exit(main())
