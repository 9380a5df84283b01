"""Smoke tests of benchmarks/bench_subsystem_price.py and bench_fig5_structure_ab.py:
they run, build what they say (the idle systems; the two structures), and report the
documented keys (the figures themselves are not checked: a timed test would be noise)."""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

import bench_subsystem_price  # noqa: E402
from common import walk_systems  # noqa: E402


def test_idle_systems_are_added_and_priced():
    plain = bench_subsystem_price.build_with_idle_systems(0, duration_s=0.02)
    plus = bench_subsystem_price.build_with_idle_systems(3, duration_s=0.02)
    try:
        assert len(walk_systems(plus.diagram)) == len(walk_systems(plain.diagram)) + 3
    finally:
        plain.close()
        plus.close()
    report = bench_subsystem_price.run(extra=2, repeats=1, duration_s=0.02)
    assert set(report["cases"]) == {"native_no_loggers", "native_no_loggers_plus_2"}
    for row in report["cases"].values():
        assert row["ratio_to_floor"] > 0 and row["cpu_ratio_to_floor"] > 0
    assert isinstance(report["price_floor_times_per_system"], float)


def test_structure_ab_builds_the_two_structures_and_reports_them():
    import bench_fig5_structure_ab

    report = bench_fig5_structure_ab.run(repeats=2, duration_s=0.02)
    cases = report["cases"]
    assert cases["before"]["systems"] == cases["after"]["systems"] + 4  # the reference's
    for row in cases.values():
        assert len(row["ratio_samples"]) == 2 and row["ratio_to_floor"] > 0
    assert report["speed_up_after_over_before"] > 0
