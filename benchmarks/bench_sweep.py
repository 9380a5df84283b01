"""Sweep benchmark: speedup of 2 workers over 1, and per-point overhead.

Run::

    python benchmarks/bench_sweep.py            # 24 points of 3 s runs, 1-2-1 workers (~2 min)
    python benchmarks/bench_sweep.py --quick    # 8 points of 1 s runs (~40 s; noisy)
    python benchmarks/bench_sweep.py --rounds 3 # 1-2-1-2-1-2-1: median of 3 speedups

The sweep: Fig. 5 (scenarios/fig5_designed.yaml) over the plate stiffness
(6 values, 300 to 3000 N/m) x the design's damping ratio (4 values).

Figures, measured in one run of this script:

- ``speedup_2_over_1``: wall time of the whole sweep (pool start included)
  on 1 worker over that on 2 workers (target >= 1.8 on 2 cores); each
  2-worker run sits between two 1-worker runs and is compared with their
  mean, the median over ``--rounds``;
- ``overhead_ratio``: per point, the time in the worker outside the
  simulation loop (loading the scenario, building the diagram, the gain
  design, metrics, writing signals) over the simulation loop's own time
  (``metrics["wall_time_s"]``); the median over the points of the 1-worker
  runs (target <= 0.25 for 3 s runs).

Writes the figures to benchmarks/results/bench_sweep.json. Not part of the
test run.
"""

import argparse
import datetime
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import RESULTS_DIR, ROOT, machine_info  # noqa: E402

from hybrid_systems.sweep import parse_sweep, resolve_sweep, run_sweep  # noqa: E402

__all__ = ["sweep_spec", "measure", "main"]

TARGETS = {"speedup_2_over_1": (">=", 1.8), "overhead_ratio": ("<=", 0.25)}


def sweep_spec(*, quick):
    stiffness = {"log_range": {"start": 300.0, "stop": 3000.0, "num": 4 if quick else 6}}
    ratios = [0.7, 1.0] if quick else [0.7, 1.0, 1.4, 2.0]
    node = {"base": {"file": str(ROOT / "scenarios" / "fig5_designed.yaml")},
            "overrides": {"duration_s": 1.0 if quick else 3.0},
            "factors": [{"path": "environment.stiffness_N_per_m", **stiffness},
                        {"path": "gain_design.damping_ratio", "values": ratios}]}
    return parse_sweep("bench_sweep", node, filename=ROOT / "benchmarks" / "bench_sweep.yaml")


def _run(resolved, workers, folder):
    import pandas as pd
    start = time.perf_counter()
    summary = run_sweep(resolved, folder, workers=workers, progress=False)
    wall = time.perf_counter() - start
    return wall, summary, pd.read_parquet(Path(folder) / "runs.parquet")


def measure(*, quick, rounds=1):
    """Runs 1, 2, 1, 2, ..., 1 workers (``rounds`` 2-worker runs, each between
    two 1-worker runs); a round's speedup is the mean of the two 1-worker
    walls around it over its 2-worker wall (a change of the machine's load
    moves both alike); the figure is the median over the rounds."""
    resolved = resolve_sweep(sweep_spec(quick=quick))
    order = [1] + [2, 1] * rounds
    runs = []
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        for k, workers in enumerate(order):
            runs.append((workers, *_run(resolved, workers, Path(tmp) / f"run{k}")))
    speedups = [(runs[k - 1][1] + runs[k + 1][1]) / 2 / runs[k][1]
                for k in range(1, len(runs), 2)]
    one = [r for r in runs if r[0] == 1]
    two = [r for r in runs if r[0] == 2]
    tables1 = [t[t["status"] == "ok"] for _, _, _, t in one]
    tables2 = [t[t["status"] == "ok"] for _, _, _, t in two]
    import pandas as pd
    ok = pd.concat(tables1)
    ok2 = pd.concat(tables2)
    overhead = (ok["point_wall_time_s"] - ok["wall_time_s"]) / ok["wall_time_s"]
    return {
        "points": len(resolved.points),
        "duration_s": 1.0 if quick else 3.0,
        "rounds": rounds,
        "failed_points": sum(s.failed for _, _, s, _ in runs),
        "wall_s_1_worker": [w for _, w, _, _ in one],
        "wall_s_2_workers": [w for _, w, _, _ in two],
        "speedups": speedups,
        "speedup_2_over_1": float(statistics.median(speedups)),
        "median_simulation_loop_s": float(statistics.median(ok["wall_time_s"])),
        # The same loop with two workers: slower when the two cores are not
        # both free (other processes), which caps the speedup.
        "median_simulation_loop_s_2_workers": float(statistics.median(ok2["wall_time_s"])),
        "median_point_total_s": float(statistics.median(ok["point_wall_time_s"])),
        "median_overhead_s": float(statistics.median(ok["point_wall_time_s"]
                                                     - ok["wall_time_s"])),
        "overhead_ratio": float(statistics.median(overhead)),
        # CPU time / wall time of the points: the share of a core each worker
        # got (1.0: a core of its own; less: other processes took it).
        "core_share_1_worker": float(ok["point_cpu_time_s"].sum()
                                     / ok["point_wall_time_s"].sum()),
        "core_share_2_workers": float(ok2["point_cpu_time_s"].sum()
                                      / ok2["point_wall_time_s"].sum()),
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="8 points of 1 s runs")
    parser.add_argument("--rounds", type=int, default=1,
                        help="2-worker runs, each between two 1-worker runs (default 1)")
    parser.add_argument("--out", default=str(RESULTS_DIR / "bench_sweep.json"))
    args = parser.parse_args(argv)
    load_before = os.getloadavg()[0]
    figures = measure(quick=args.quick, rounds=args.rounds)
    # Other processes on the machine take cores from the workers: say how busy it was.
    figures["load_average_1min_before"] = load_before
    figures["load_average_1min_after"] = os.getloadavg()[0]
    checks = {}
    for key, (op, threshold) in TARGETS.items():
        value = figures[key]
        checks[key] = {"value": value, "target": f"{op} {threshold}",
                       "met": value >= threshold if op == ">=" else value <= threshold}
    report = {"command": " ".join(["python", "benchmarks/bench_sweep.py", *(argv or
                                                                          sys.argv[1:])]),
              "mode": "quick" if args.quick else "full",
              "date": datetime.datetime.now(datetime.timezone.utc).isoformat(),
              "machine": machine_info(), "figures": figures, "targets": checks}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"sweep of {figures['points']} Fig. 5 points of {figures['duration_s']:g} s")
    print(f"  1 worker : {', '.join(f'{w:.1f}' for w in figures['wall_s_1_worker'])} s")
    print(f"  2 workers: {', '.join(f'{w:.1f}' for w in figures['wall_s_2_workers'])} s")
    print(f"  speedup 2 over 1: {figures['speedup_2_over_1']:.2f} (target >= 1.8)"
          f"{'' if checks['speedup_2_over_1']['met'] else '  NOT MET'}")
    print(f"  per point: simulation loop {figures['median_simulation_loop_s']:.3f} s, "
          f"outside it {figures['median_overhead_s']:.3f} s (medians)")
    print(f"  simulation loop with 2 workers: "
          f"{figures['median_simulation_loop_s_2_workers']:.3f} s a point (median; equal to "
          f"the 1-worker figure when both cores are free)")
    print(f"  core share per worker (CPU / wall time of the points): "
          f"{figures['core_share_1_worker']:.2f} with 1 worker, "
          f"{figures['core_share_2_workers']:.2f} with 2 (1.00: a free core each)")
    print(f"  overhead ratio: {figures['overhead_ratio']:.3f} (target <= 0.25)"
          f"{'' if checks['overhead_ratio']['met'] else '  NOT MET'}")
    print(f"  load average (1 min) before/after: {figures['load_average_1min_before']:.1f} / "
          f"{figures['load_average_1min_after']:.1f} (other processes share the cores)")
    print(f"written to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
