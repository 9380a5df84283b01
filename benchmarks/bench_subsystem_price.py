"""Benchmark: what one idle C++ subsystem costs the Fig. 5 run at every plant step.

Run: ``python benchmarks/bench_subsystem_price.py [--extra 20] [--repeats 9]``.

Cases, bracketed by the floor as in bench_realtime (floor, case, floor, ...;
ratio to the mean of the two floor runs around it; medians over the rounds):

- ``native_no_loggers``: scenarios/fig5_designed.yaml without loggers;
- ``native_no_loggers_plus_<k>``: the same plus ``k`` ConstantVectorSources
  connected to nothing (``prebuild_callback``): systems that compute nothing
  and are never evaluated.

The price of one subsystem, in floor-times per simulated second, is
``(1 / ratio_plus - 1 / ratio) / k`` (a ratio r means 1 / r floor-times):
what the Simulator spends on a system at every 1 ms step whether it is used
or not (its context's time, its event collections, its next update time,
its dependency trackers). docs/benchmarks.md, "Results of issue 23, part 5",
reads it: it is why the reference became 2 systems instead of 6.
"""

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import median, write_json  # noqa: E402

import bench_realtime  # noqa: E402
from pydrake.systems.primitives import ConstantVectorSource  # noqa: E402

from hybrid_systems.scenario import load_scenario  # noqa: E402
from hybrid_systems.station import MakeHybridStation  # noqa: E402

__all__ = ["build_with_idle_systems", "run", "main"]


def build_with_idle_systems(count, *, duration_s=None):
    """The native Fig. 5 station without loggers plus ``count`` unconnected
    ConstantVectorSources, as a bench_realtime.Case."""
    scenario, _, folder = load_scenario(bench_realtime.NATIVE_SCENARIO)

    def add_idle(builder):
        for index in range(count):
            builder.AddNamedSystem(f"idle_{index}", ConstantVectorSource(np.zeros(1)))

    station = MakeHybridStation(scenario, scenario_dir=folder, add_loggers=False,
                                prebuild_callback=add_idle)
    resolved = station.scenario
    name = "native_no_loggers" + (f"_plus_{count}" if count else "")
    return bench_realtime.Case(
        name=name, diagram=station.diagram, station=station,
        simulator_config=resolved.simulator,
        duration_s=resolved.duration_s if duration_s is None else duration_s)


def run(*, extra=20, repeats=9, duration_s=None, progress=None):
    """{ratio_to_floor, cpu_ratio_to_floor, price_floor_times_per_system,
    cpu_price_floor_times_per_system, ...}; ratios are medians over ``repeats``
    bracketed rounds."""
    floor = bench_realtime.build_floor(duration_s=duration_s)
    cases = [build_with_idle_systems(0, duration_s=duration_s),
             build_with_idle_systems(extra, duration_s=duration_s)]
    ratios = {case.name: ([], []) for case in cases}
    try:
        for round_index in range(repeats):
            before = bench_realtime.time_advance_wall_cpu(floor)
            for case in cases:
                rate, cpu_rate, _ = bench_realtime.time_advance_wall_cpu(case)
                after = bench_realtime.time_advance_wall_cpu(floor)
                ratios[case.name][0].append(rate / (0.5 * (before[0] + after[0])))
                ratios[case.name][1].append(cpu_rate / (0.5 * (before[1] + after[1])))
                before = after
                if progress is not None:
                    progress(f"round {round_index + 1}/{repeats} {case.name}: "
                             f"ratio {ratios[case.name][0][-1]:.3f}")
    finally:
        floor.close()
        for case in cases:
            case.close()
    base, plus = (ratios[case.name] for case in cases)
    report = {"extra_systems": extra, "repeats": repeats, "cases": {}}
    for case in cases:
        wall, cpu = ratios[case.name]
        report["cases"][case.name] = {"ratio_to_floor": median(wall),
                                      "cpu_ratio_to_floor": median(cpu),
                                      "ratio_samples": wall, "cpu_ratio_samples": cpu}
    # Per round (the two cases ran next to each other), then the median.
    report["price_floor_times_per_system"] = median(
        (1.0 / p - 1.0 / b) / extra for b, p in zip(base[0], plus[0]))
    report["cpu_price_floor_times_per_system"] = median(
        (1.0 / p - 1.0 / b) / extra for b, p in zip(base[1], plus[1]))
    return report


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--extra", type=int, default=20, help="idle systems added")
    parser.add_argument("--repeats", type=int, default=9, help="bracketed rounds")
    parser.add_argument("--duration", type=float, default=None, help="simulated s per run")
    parser.add_argument("--out", type=Path, default=None, help="also write the report as JSON")
    args = parser.parse_args(argv)
    report = run(extra=args.extra, repeats=args.repeats, duration_s=args.duration,
                 progress=print)
    for name, row in report["cases"].items():
        print(f"{name:32s} ratio to floor {row['ratio_to_floor']:.3f} "
              f"(CPU {row['cpu_ratio_to_floor']:.3f})")
    print(f"one idle subsystem: {report['price_floor_times_per_system']:.4f} floor-times "
          f"(CPU {report['cpu_price_floor_times_per_system']:.4f}) per simulated second")
    if args.out is not None:
        print(f"wrote {write_json(args.out, report)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
