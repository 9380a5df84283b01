"""Smoke test of benchmarks/: the code paths run and the JSON holds what docs/benchmarks.md lists.

Tiny durations and repetitions (a few seconds); no timing is asserted.
"""

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
sys.path.insert(0, str(BENCHMARKS))

import run_all  # noqa: E402
from bench_realtime import floor_self_ratios  # noqa: E402
from common import BenchmarkError, is_python_system, python_systems  # noqa: E402

from pydrake.systems.framework import DiagramBuilder, LeafSystem  # noqa: E402
from pydrake.systems.primitives import ConstantVectorSource, Gain  # noqa: E402

REALTIME_CASE_KEYS = {"realtime_rate", "ratio_to_floor", "cpu_realtime_rate", "cpu_ratio_to_floor",
                      "wall_s_per_simulated_s", "excess_over_floor_per_step_us", "samples",
                      "ratio_samples", "duration_s", "python_systems"}
PER_CALL_KEYS = {
    "controller_update_position_us", "controller_update_mixed_us",
    "controller_update_position_posture_null_space_us",
    "controller_update_mixed_posture_null_space_us", "controller_law_position_us",
    "controller_law_mixed_us", "controller_law_position_posture_null_space_us",
    "controller_law_mixed_posture_null_space_us", "sensor_output_us", "sensor_ideal_reading_us",
    "contact_switch_outputs_us", "reference_outputs_us", "fmu_rig_plant_alone_step_us",
    "fmu_environment_step_us", "python_law_system_step_us", "fmu_do_step_us",
    "fmu_set_step_get_us"}


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "benchmarks.json"
    run_all.main(["--quick", "--quiet", "--out", str(out), "--duration-s", "0.05",
                  "--repeats", "1", "--calls", "5", "--batches", "1", "--fmu-steps", "20",
                  "--fmu-repeats", "1", "--cases", "floor", "native", "fmu", "floor_replay"])
    return json.loads(out.read_text())


def test_json_has_the_documented_keys_and_positive_figures(written):
    assert {"schema_version", "command", "mode", "sizes", "machine", "realtime", "per_call",
            "profile", "profile_fmu", "targets"} <= set(written)
    import importlib.metadata
    assert written["machine"]["drake"] == importlib.metadata.version("drake")
    cases = written["realtime"]["cases"]
    assert set(cases) == {"floor", "native", "fmu", "floor_replay"}
    for name, row in cases.items():
        assert REALTIME_CASE_KEYS <= set(row), name
        assert row["realtime_rate"] > 0 and row["cpu_realtime_rate"] > 0
        assert row["ratio_to_floor"] > 0 and row["wall_s_per_simulated_s"] > 0
        assert row["duration_s"] == pytest.approx(0.05)
    # The floor's ratio comes from its own runs (each against the floor runs
    # next to it in the round), not a constant: recompute it from the samples.
    floor_samples = cases["floor"]["samples"]
    assert cases["floor"]["ratio_samples"] == pytest.approx(floor_self_ratios(floor_samples))
    assert cases["floor"]["ratio_to_floor"] == pytest.approx(
        float(np.median(floor_self_ratios(floor_samples))))
    assert cases["floor"]["python_systems"] == []
    # Every case ran between two floor runs: one floor run more than the cases.
    assert len(cases["floor"]["samples"]) == 4 and len(cases["native"]["ratio_samples"]) == 1
    # The replay reproduces the closed loop exactly (same plant, same commands
    # at the same steps), and holds no Python system.
    assert cases["floor_replay"]["replay_final_state_error"] == 0.0
    assert cases["floor_replay"]["python_systems"] == []
    assert cases["native"]["ratio_to_replay"] == pytest.approx(
        cases["native"]["ratio_to_floor"] / cases["floor_replay"]["ratio_to_floor"])
    # The closed loop does hold the project's Python systems (the check finds them).
    names = " ".join(cases["native"]["python_systems"])
    for system in ("WristForceTorqueSensor", "HybridForceMotionController", "ContactSwitch"):
        assert system in names
    assert "FmuEnvironment" in " ".join(cases["fmu"]["python_systems"])

    figures = written["per_call"]["figures"]
    assert PER_CALL_KEYS <= set(figures)
    # Two figures are differences of timings (a rig minus its plant alone):
    # with the smoke test's tiny batches noise can make them negative.
    differences = {"fmu_environment_step_us", "python_law_system_step_us"}
    for key in PER_CALL_KEYS:
        assert math.isfinite(figures[key]), key
        if key not in differences:
            assert figures[key] > 0, key
    assert written["per_call"]["operating_point"]["selection"][5] == 1.0
    prices = figures["fmu_step_price_list"]
    assert [row["level"] for row in prices] == list(range(1, 8))
    assert sum(row["increment_us"] for row in prices) == pytest.approx(prices[-1]["cumulative_us"])

    assert set(written["targets"]) == set(run_all.TARGETS)
    for target in written["targets"].values():
        assert isinstance(target["met"], bool) and target["value"] > 0


def test_floor_self_ratios_compare_each_floor_run_with_its_neighbours():
    # Runs 2, 4, 2: the ends see one neighbour (4), the middle two (2 and 2).
    assert floor_self_ratios([2.0, 4.0, 2.0]) == pytest.approx([0.5, 2.0, 0.5])
    assert floor_self_ratios([3.0, 3.0]) == pytest.approx([1.0, 1.0])
    assert floor_self_ratios([3.0]) == []


def test_free_motion_follows_the_lag_and_reports_the_time_reached():
    from pydrake.systems.framework import EventStatus

    from free_motion import simulate_free_motion
    from hybrid_systems.config import IdealVelocityLoop

    result = simulate_free_motion(config=IdealVelocityLoop(), duration_s=0.3)
    assert result["sim_time_s"] == pytest.approx(0.3)
    assert result["realtime_rate"] == pytest.approx(result["sim_time_s"] / result["wall_time_s"])
    # Sampling the continuous command at the plant step costs about
    # h/2 * |d q'_r / dt| <= 0.5 ms * 0.3 rad/s * 2 pi 0.55 Hz ~ 5e-4 rad/s.
    assert result["final_velocity_error_vs_lag_rad_per_s"] < 1e-3
    # Excursion after 0.3 s: about A_i w_i t^2 / 2 <= 0.3 * 2 pi 0.55 * 0.045 = 0.047 rad.
    assert 1e-3 < result["final_joint_excursion_rad"] < 0.05

    # A monitor that stops the run early: the results refer to the time reached.
    def stop_after_0_1_s(context):
        if context.get_time() >= 0.1:
            return EventStatus.ReachedTermination(None, "stop")
        return EventStatus.Succeeded()

    early = simulate_free_motion(config=IdealVelocityLoop(), duration_s=0.3,
                                 monitor=stop_after_0_1_s)
    assert early["sim_time_s"] == pytest.approx(0.1, abs=1.5e-3)
    assert early["final_velocity_error_vs_lag_rad_per_s"] < 1e-3
    assert early["final_joint_excursion_rad"] < result["final_joint_excursion_rad"]


def test_floor_command_moves_the_tcp_down_and_reaches_no_python(written):
    floor = written["realtime"]["floor"]
    V = np.asarray(floor["tcp_velocity_W"])
    np.testing.assert_allclose(V, [0, 0, 0, 0, 0, -0.005], atol=1e-12)
    assert np.linalg.norm(floor["joint_velocity_rad_per_s"]) > 0
    assert any(path.endswith("/plant") for path in floor["systems"])
    assert any(path.endswith("constant_velocity_command") for path in floor["systems"])


def test_profile_counts_calls_per_simulated_second(written):
    profile = written["profile"]
    assert profile["simulated_time_s"] == pytest.approx(0.05)
    rates = profile["project_calls_per_simulated_s"]
    assert rates and all(rate > 0 for rate in rates.values())
    # The sensor runs at the controller's samples only (the force log holds
    # them through a C++ zero-order hold): t = 0 and 0.04 s in 0.05 s.
    sensor = [rate for name, rate in rates.items() if "ideal_reading" in name]
    assert sensor and sensor[0] == pytest.approx(2 / 0.05)
    # The FMU environment steps at its communication step (= the 1 ms plant step).
    fmu_rates = written["profile_fmu"]["project_calls_per_simulated_s"]
    update = [rate for name, rate in fmu_rates.items() if "fmu.py" in name and "_update" in name]
    assert update and 900 < update[0] < 1100


class _PythonSource(LeafSystem):
    """
    .. pydrake_system::

        name: _PythonSource
        input_ports: []
        output_ports:
        - y
    """

    def __init__(self):
        LeafSystem.__init__(self)
        self.DeclareVectorOutputPort("y", 1, lambda context, output: output.SetAtIndex(0, 1.0))


def test_python_system_check_tells_cpp_from_python():
    builder = DiagramBuilder()
    source = builder.AddNamedSystem("cpp_source", ConstantVectorSource([1.0]))
    gain = builder.AddNamedSystem("cpp_gain", Gain(2.0, 1))
    builder.Connect(source.get_output_port(), gain.get_input_port())
    cpp_only = builder.Build()
    assert python_systems(cpp_only) == []
    assert not is_python_system(source) and not is_python_system(cpp_only)

    builder = DiagramBuilder()
    builder.AddNamedSystem("inner", cpp_only)
    py = builder.AddNamedSystem("py_source", _PythonSource())
    builder.AddNamedSystem("gain", Gain(1.0, 1))
    mixed = builder.Build()
    assert is_python_system(py)
    found = python_systems(mixed)
    assert len(found) == 1 and "py_source" in found[0] and "_PythonSource" in found[0]

    from common import require_no_python_systems
    with pytest.raises(BenchmarkError, match="py_source"):
        require_no_python_systems(mixed, "the test diagram")


def test_targets_are_checked_against_their_thresholds():
    report = {"realtime": {"cases": {"native": {"ratio_to_floor": 0.8},
                                     "fmu": {"ratio_to_floor": 0.5}}},
              "per_call": {"figures": {"controller_update_mixed_us": 120.0}}}
    targets = run_all.check_targets(report)
    assert targets["native_ratio_to_floor"]["met"] is True
    assert targets["fmu_ratio_to_floor"]["met"] is False
    assert targets["controller_update_mixed_us"]["met"] is False
    assert "controller_update_position_us" not in targets  # absent figures are not judged


def test_breakdown_reports_every_python_system_beside_the_floor(written):
    breakdown = written["breakdown"]
    assert set(breakdown) == {"native", "fmu"}
    for name, report in breakdown.items():
        systems = report["systems"]
        # Every Python system of the diagram that Drake called, named as in the diagram.
        assert {"controller", "contact_switch", "wrist_ft_sensor"} <= set(systems), name
        for row in systems.values():
            assert row["calls_per_simulated_s"] > 0 and row["share_of_wall"] >= 0
        assert report["python_share"] == pytest.approx(
            sum(row["share_of_wall"] for row in systems.values()))
        assert report["floor_share"] + report["python_share"] + report["rest_share"] == (
            pytest.approx(1.0))
        assert (report["floor_cpu_share"] + report["python_cpu_share"]
                + report["rest_cpu_share"]) == pytest.approx(1.0)
        assert report["floor_share"] == pytest.approx(
            report["wall_s_per_simulated_s"] ** -1 * report["floor_wall_s_per_simulated_s"])
        # The controller samples at t = 0 and 0.04 s in 0.05 s.
        assert systems["controller"]["calls_per_simulated_s"] == pytest.approx(2 / 0.05)
    # The FMU coupling steps at the 1 ms plant step.
    assert 900 < breakdown["fmu"]["systems"]["fmu_environment"]["calls_per_simulated_s"] < 1100


def test_noop_cases_hold_the_native_leaf_count_decorated_and_not():
    # floor_python_noops prices the project's (decorated) systems, the
    # uncached case pydrake's failed per-step lookup (per_step_dispatch).
    # lazy: only these two tests need the case builders and the decorator's check
    from bench_realtime import build_cases
    from common import python_leaf_systems
    from hybrid_systems.per_step_dispatch import has_cached_witness_dispatch

    built = build_cases(("native", "floor_python_noops", "floor_python_noops_uncached"),
                        duration_s=0.01)
    try:
        native_leaves = len(python_leaf_systems(built["native"].diagram))
        for name, cached in (("floor_python_noops", True), ("floor_python_noops_uncached", False)):
            diagram = built[name].diagram
            extras = [diagram.GetSubsystemByName(f"extra_{i}") for i in range(native_leaves)]
            assert len(python_leaf_systems(diagram)) == native_leaves == 3
            assert [has_cached_witness_dispatch(s) for s in extras] == [cached] * native_leaves
    finally:
        for case in built.values():
            case.close()


@pytest.mark.slow
def test_witness_dispatch_ab_runs_and_undoes_the_decorator_in_one_worker():
    # lazy: a slow test's module, not loaded by the default run
    import bench_witness_dispatch

    report = bench_witness_dispatch.run_ab(repeats=1, duration_s=0.01, progress=None)
    assert {"TaskVelocityControllerBase", "WristForceTorqueSensor", "ContactSwitch",
            "AssemblyTaskLatch"} <= set(report["undone"])
    for name, row in report["cases"].items():
        assert row["speedup_wall"] > 0 and row["speedup_cpu"] > 0, name
        assert row["python_leaf_systems"] == (3 if name == "fig5_native" else 4)
    assert "fig5_native" in bench_witness_dispatch.format_report(report)
