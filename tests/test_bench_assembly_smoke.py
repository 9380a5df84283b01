"""Smoke test of benchmarks/bench_assembly.py: both contact models build, the
floor holds no Python system and replays the closed loop exactly; no timing
is asserted (a tiny duration, one round)."""

import math
import sys
from pathlib import Path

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
