"""Benchmark: issue 23 part 5's Fig. 5 structure against the one before it, in one process.

Run: ``python benchmarks/bench_fig5_structure_ab.py [--repeats 15]``.

Two builds of scenarios/fig5_designed.yaml as the runner builds it, taking
turns between floor runs (floor, before, floor, after, floor, ...):

- ``after``: the station as it is (the reference of 2 systems; the contact
  switch's zero desired wrench computed once);
- ``before``: the same station with the reference built in its general form
  (6 systems: constant sources and multiplexers) and the desired wrench
  recomputed at every sample, i.e. the structure before part 5.

Both give the same signals bit for bit (tests/test_fig5_station_structure.py),
so any difference is the structure's cost. Reports each build's ratio to the
floor (medians) and the per-round speed-up after / before (wall and CPU).
"""

import argparse
import contextlib
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import median, walk_systems, write_json  # noqa: E402

import bench_realtime  # noqa: E402
from pydrake.systems.framework import DiagramBuilder  # noqa: E402

from hybrid_systems.control import switch_reference  # noqa: E402

__all__ = ["structure_before_part_4", "run", "main"]


@contextlib.contextmanager
def structure_before_part_4():
    """Inside: CartesianApproachReference builds its general form and ContactSwitch
    declares F_TCP_W_desired as recomputed per sample (systems built inside keep it)."""
    reference = switch_reference.CartesianApproachReference
    switch = switch_reference.ContactSwitch
    build, desired_is_zero = reference._build, switch._desired_is_zero

    def general_build(self):
        breaks, samples = self._path_samples()
        builder = DiagramBuilder()
        self._build_with_constant_orientation(builder, breaks, samples)
        builder.BuildInto(self)

    reference._build = general_build
    switch._desired_is_zero = lambda self: False
    try:
        yield
    finally:
        reference._build, switch._desired_is_zero = build, desired_is_zero


def run(*, repeats=15, duration_s=None, progress=None):
    floor = bench_realtime.build_floor(duration_s=duration_s)
    with structure_before_part_4():
        before = bench_realtime.build_scenario_case("before", bench_realtime.NATIVE_SCENARIO,
                                                    duration_s=duration_s)
    after = bench_realtime.build_scenario_case("after", bench_realtime.NATIVE_SCENARIO,
                                               duration_s=duration_s)
    cases = (before, after)
    wall = {case.name: [] for case in cases}
    cpu = {case.name: [] for case in cases}
    try:
        for round_index in range(repeats):
            # Alternate which build goes first, so neither always follows the other.
            order = cases if round_index % 2 == 0 else cases[::-1]
            previous = bench_realtime.time_advance_wall_cpu(floor)
            for case in order:
                rate, cpu_rate, _ = bench_realtime.time_advance_wall_cpu(case)
                following = bench_realtime.time_advance_wall_cpu(floor)
                wall[case.name].append(rate / (0.5 * (previous[0] + following[0])))
                cpu[case.name].append(cpu_rate / (0.5 * (previous[1] + following[1])))
                previous = following
            if progress is not None:
                progress(f"round {round_index + 1}/{repeats}: before {wall['before'][-1]:.3f} "
                         f"after {wall['after'][-1]:.3f}")
    finally:
        for case in (floor, *cases):
            case.close()
    systems = {case.name: len(walk_systems(case.diagram)) for case in cases}
    return {
        "repeats": repeats,
        "cases": {name: {"ratio_to_floor": median(wall[name]),
                         "cpu_ratio_to_floor": median(cpu[name]),
                         "ratio_samples": wall[name], "cpu_ratio_samples": cpu[name],
                         "systems": systems[name]} for name in wall},
        "speed_up_after_over_before": median(a / b for a, b in zip(wall["after"],
                                                                    wall["before"])),
        "cpu_speed_up_after_over_before": median(a / b for a, b in zip(cpu["after"],
                                                                        cpu["before"])),
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15, help="bracketed rounds")
    parser.add_argument("--duration", type=float, default=None, help="simulated s per run")
    parser.add_argument("--out", type=Path, default=None, help="also write the report as JSON")
    args = parser.parse_args(argv)
    report = run(repeats=args.repeats, duration_s=args.duration, progress=print)
    for name, row in report["cases"].items():
        print(f"{name:8s} ratio to floor {row['ratio_to_floor']:.3f} "
              f"(CPU {row['cpu_ratio_to_floor']:.3f})")
    print(f"after / before, per round: {report['speed_up_after_over_before']:.3f} "
          f"(CPU {report['cpu_speed_up_after_over_before']:.3f})")
    if args.out is not None:
        print(f"wrote {write_json(args.out, report)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
