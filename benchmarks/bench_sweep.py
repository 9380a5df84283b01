"""Sweep benchmark: speedup of 2 workers over 1, and per-point overhead.

Run::

    python benchmarks/bench_sweep.py            # 24 points of 3 s Fig. 5 runs (~2-3 min)
    python benchmarks/bench_sweep.py --quick    # 8 points of 1 s runs (~30 s; noisy)

The sweep: Fig. 5 (scenarios/fig5_designed.yaml) over the plate stiffness
(6 values, 300 to 3000 N/m) x the design's damping ratio (4 values).

Figures, measured in one run of this script:

- ``speedup_2_over_1``: wall time of the whole sweep (pool start included)
  on 1 worker over that on 2 workers (target >= 1.8 on 2 cores);
- ``overhead_ratio``: per point, the time in the worker outside the
  simulation loop (loading the scenario, building the diagram, the gain
  design, metrics, writing signals) over the simulation loop's own time
  (``metrics["wall_time_s"]``); the median over the points of the 1-worker
  run (target <= 0.25 for 3 s runs).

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


def measure(*, quick):
    resolved = resolve_sweep(sweep_spec(quick=quick))
    runs = {}
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        for workers in (1, 2):
            out = Path(tmp) / f"w{workers}"
            start = time.perf_counter()
            summary = run_sweep(resolved, out, workers=workers, progress=False)
            wall = time.perf_counter() - start
            import pandas as pd
            table = pd.read_parquet(out / "runs.parquet")
            runs[workers] = (wall, summary, table)
    wall1, summary1, table1 = runs[1]
    wall2, summary2, table2 = runs[2]
    ok = table1[table1["status"] == "ok"]
    overhead = (ok["point_wall_time_s"] - ok["wall_time_s"]) / ok["wall_time_s"]
    return {
        "points": len(resolved.points),
        "duration_s": 1.0 if quick else 3.0,
        "failed_points": {"1": summary1.failed, "2": summary2.failed},
        "wall_s_1_worker": wall1,
        "wall_s_2_workers": wall2,
        "speedup_2_over_1": wall1 / wall2,
        "median_simulation_loop_s": float(statistics.median(ok["wall_time_s"])),
        # The same loop with two workers: slower when the two cores are not
        # both free (other processes), which caps the speedup.
        "median_simulation_loop_s_2_workers": float(statistics.median(
            table2[table2["status"] == "ok"]["wall_time_s"])),
        "median_point_total_s": float(statistics.median(ok["point_wall_time_s"])),
        "median_overhead_s": float(statistics.median(ok["point_wall_time_s"]
                                                     - ok["wall_time_s"])),
        "overhead_ratio": float(statistics.median(overhead)),
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="8 points of 1 s runs")
    parser.add_argument("--out", default=str(RESULTS_DIR / "bench_sweep.json"))
    args = parser.parse_args(argv)
    load_before = os.getloadavg()[0]
    figures = measure(quick=args.quick)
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
    print(f"  1 worker : {figures['wall_s_1_worker']:.1f} s")
    print(f"  2 workers: {figures['wall_s_2_workers']:.1f} s")
    print(f"  speedup 2 over 1: {figures['speedup_2_over_1']:.2f} (target >= 1.8)"
          f"{'' if checks['speedup_2_over_1']['met'] else '  NOT MET'}")
    print(f"  per point: simulation loop {figures['median_simulation_loop_s']:.3f} s, "
          f"outside it {figures['median_overhead_s']:.3f} s (medians)")
    print(f"  simulation loop with 2 workers: "
          f"{figures['median_simulation_loop_s_2_workers']:.3f} s a point (median; equal to "
          f"the 1-worker figure when both cores are free)")
    print(f"  overhead ratio: {figures['overhead_ratio']:.3f} (target <= 0.25)"
          f"{'' if checks['overhead_ratio']['met'] else '  NOT MET'}")
    print(f"  load average (1 min) before/after: {figures['load_average_1min_before']:.1f} / "
          f"{figures['load_average_1min_after']:.1f} (other processes share the cores)")
    print(f"written to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
