"""Reduced hybrid model against Drake: time per point, measured in one run.

Run::

    PYTHONPATH=$PWD nice python3 benchmarks/bench_reduced_model.py [--drake-points 3] \
        [--repeats 3] \
        [--sweep-file scenarios/sweeps/compliant_model_check.yaml --sweep compliant_admittance]

Drake: ``--drake-points`` points of ``robustness_discrete`` (3 s runs), each
through ``runner.run_scenario`` (build, simulate, metrics, files), wall time
per point. The reduced model: the whole 63-point sweep, (a) building the
points (resolution, Jacobians, the cached free approach) and (b) simulating
and scoring them in one vectorized batch, and (c) the same for a batch of
8 x as many points (the sweep 8 times over; 504 for the default). (b) and (c)
are timed ``--repeats`` times in a row (the first call included: nothing is
compiled or cached between them, the points' free approach is cached by (a)),
and their median is the figure (on a shared machine one call can be slowed
2x by another job; every repeat is printed). Prints the per-point times and
the ratios Drake / model for (b) and for (a) + (b). Writes
benchmarks/results/bench_reduced_model.json (another sweep than the default:
bench_reduced_model_<sweep>.json). Not part of the test run.
"""

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


def _scenarios(sweep_file, sweep):
    from pydrake.common.yaml import yaml_load_typed

    from hybrid_systems.config import Scenario
    from hybrid_systems.sweep import load_sweep, resolve_sweep

    resolved = resolve_sweep(load_sweep(sweep_file, sweep))
    return resolved, [yaml_load_typed(schema=Scenario, data=p.resolved_text,
                                      child_name=resolved.scenario_name)
                      for p in resolved.points]


def _timed(function, *args):
    start = time.perf_counter()
    function(*args)
    return time.perf_counter() - start


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--drake-points", type=int, default=3)
    parser.add_argument("--sweep-file", default=str(ROOT / "scenarios/sweeps/robustness.yaml"))
    parser.add_argument("--sweep", default="robustness_discrete")
    parser.add_argument("--repeats", type=int, default=3,
                        help="times the model's batches are timed (median reported)")
    args = parser.parse_args(argv)

    from hybrid_systems.analysis import reduced_model, reduced_point
    from hybrid_systems.resolve import resolve_scenario
    from hybrid_systems.runner import run_scenario

    resolved_sweep, scenarios = _scenarios(args.sweep_file, args.sweep)
    picks = [int(i * (len(scenarios) - 1) / max(args.drake_points - 1, 1))
             for i in range(args.drake_points)]
    drake = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in picks:
            start = time.perf_counter()
            run_scenario(scenarios[i], name=resolved_sweep.scenario_name,
                         out_dir=Path(tmp) / f"p{i}", scenario_dir=resolved_sweep.scenario_dir,
                         progress=False)
            drake.append(time.perf_counter() - start)
    drake_per_point = sum(drake) / len(drake)

    start = time.perf_counter()
    points = [reduced_point.point_from_resolved(
        resolve_scenario(s, resolved_sweep.scenario_dir, validate=False)) for s in scenarios]
    build = time.perf_counter() - start
    n = len(points)
    # A larger batch (the sweep 8 times over): the plate loop's cost per step
    # is shared by the batch, so the cost per point falls with its size.
    simulate_runs = [_timed(reduced_model.predict, points) for _ in range(args.repeats)]
    simulate_504_runs = [_timed(reduced_model.predict, points * 8) for _ in range(args.repeats)]
    simulate, simulate_504 = statistics.median(simulate_runs), statistics.median(simulate_504_runs)
    figures = {
        "sweep": args.sweep, "drake_points": picks, "drake_wall_s_per_point": drake_per_point,
        "model_points": n, "model_build_s_per_point": build / n,
        "model_simulate_s_per_point": simulate / n,
        "ratio_simulate": drake_per_point / (simulate / n),
        "ratio_build_and_simulate": drake_per_point / ((build + simulate) / n),
        "large_batch_points": 8 * n,
        "model_simulate_s_per_point_large_batch": simulate_504 / (8 * n),
        "ratio_simulate_large_batch": drake_per_point / (simulate_504 / (8 * n)),
        "model_repeats": args.repeats,
        "model_simulate_s_per_point_each_repeat": [t / n for t in simulate_runs],
        "model_simulate_s_per_point_large_batch_each_repeat": [
            t / (8 * n) for t in simulate_504_runs],
    }
    for key, value in figures.items():
        if isinstance(value, list):
            value = "[" + ", ".join(f"{v:.4g}" if isinstance(v, float) else str(v)
                                    for v in value) + "]"
        print(f"{key}: {value:.4g}" if isinstance(value, float) else f"{key}: {value}")
    out = ROOT / "benchmarks" / "results"
    out.mkdir(parents=True, exist_ok=True)
    name = ("bench_reduced_model.json" if args.sweep == "robustness_discrete"
            else f"bench_reduced_model_{args.sweep}.json")
    (out / name).write_text(json.dumps(figures, indent=2) + "\n")


if __name__ == "__main__":
    main()
