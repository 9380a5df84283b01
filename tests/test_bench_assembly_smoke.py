"""Smoke test of benchmarks/bench_assembly.py: both contact models build, the
floor holds no Python system and replays the closed loop exactly; no timing
is asserted (a tiny duration, one round)."""

import math
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
sys.path.insert(0, str(BENCHMARKS))

import bench_assembly  # noqa: E402


def test_assembly_benchmark_reports_ratios_for_point_and_hydroelastic():
    report = bench_assembly.run_assembly_realtime(repeats=1, duration_s=0.2)
    assert set(report["contact_models"]) == {"point", "hydroelastic"}
    for row in report["contact_models"].values():
        assert math.isfinite(row["ratio_to_floor"]) and row["ratio_to_floor"] > 0
        assert row["python_systems"], "the closed loop has the Python controller and task"
        # The replay reproduces the closed loop's trajectory (same physics).
        assert row["replay_final_state_error"] < 1e-9
        assert row["replayed_samples"] >= 200


def test_assembly_breakdown_prices_each_python_system_once_per_sample():
    report = bench_assembly.run_assembly_realtime(repeats=1, duration_s=0.04,
                                                  contact_models=("point",))
    cost = report["contact_models"]["point"]["breakdown"]
    systems = cost["systems"]
    # Samples at 0, 4, ..., 36 ms: 10 in 0.04 s, i.e. 250 per simulated second.
    assert systems["controller"]["calls_per_simulated_s"] == pytest.approx(250)
    assert systems["wrist_ft_sensor"]["calls_per_simulated_s"] == pytest.approx(250)
    # The task: its latch and one output evaluation (the five ports, split in
    # C++) per sample (the controller and the logger read the same cached
    # values at a sample; its state is decoded in those calls, no cache entry);
    # the logger publishes at both ends (11 samples), the latch runs at 0..36 ms.
    task = {name: row["calls_per_simulated_s"] * 0.04
            for name, row in systems["task/latch"]["callbacks"].items()}
    assert task == pytest.approx({"PeriodicDiscreteUpdateEvent:_latch": 10,
                                  "VectorOutputPort:_calc_outputs": 11})
    # One Python call per logging sample gives the contact force and the
    # penetration (point contact), split in C++.
    monitor = {name: row["calls_per_simulated_s"] * 0.04 for name, row in
               systems["peg_in_hole_contact_monitor/force_and_penetration"]["callbacks"].items()}
    assert monitor == pytest.approx({"VectorOutputPort:_calc": 11})
    assert len(systems) == 4  # controller, sensor, task latch, monitor
    leaves = report["contact_models"]["point"]["python_leaf_systems"]
    assert len(leaves) == 4 and any("task/latch" in leaf for leaf in leaves)
    assert cost["floor_share"] + cost["python_share"] + cost["rest_share"] == pytest.approx(1.0)


@pytest.mark.slow
def test_assembly_ab_compares_a_tree_with_itself():
    # Two workers of the same tree: the whole-run hashes agree (else run_ab
    # raises), and each round gives both sides' ratios and their quotient.
    import bench_assembly_ab
    root = BENCHMARKS.parent
    report = bench_assembly_ab.run_ab(root, root, rounds=2, duration_s=0.05,
                                      contact_models=("point",))
    assert set(report["whole_run_sha256"]) == {"point", "hydroelastic"}
    row = report["contact_models"]["point"]
    assert len(row["gains"]) == 2 and all(g > 0 and math.isfinite(g) for g in row["gains"])
    assert row["gains"] == [a / b for a, b in zip(row["after_ratios"], row["before_ratios"])]
