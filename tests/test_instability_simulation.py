"""The free-motion instability of the classical scheme, shown in the Drake station.

Each case of ``analysis.instability.instability_cases()`` ships as a scenario
file (scenarios/instability_*.yaml) with a classical and a modified run at the
product's Ts = 0.04 s and at Ts = 2 ms. Simulated from a 1e-5 rad/s joint
velocity (consistent in plant and lag), the position-row pose error of the
classical run grows and its measured rate (slope of ln ||x_e,p|| at the
samples) equals the rate of the sampled analysis, ln(rho) / Ts; the modified
run decays. At Ts = 2 ms the rate is that of the continuous eigenvalue of
eq. (8). Wall time about 20 s.
"""

from pathlib import Path

import numpy as np
import pytest

from hybrid_systems.analysis.instability import instability_cases
from hybrid_systems.analysis.simulated import free_motion_growth, predicted_free_motion
from hybrid_systems.config import PlanarArm
from hybrid_systems.scenario_file import list_scenarios
from hybrid_systems.scenario import load_scenario
from hybrid_systems.robots import robot_plant
from hybrid_systems.velocity_loop import joint_inertia_diagonal

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def _plant_context_instance(scenario):
    plant, instance, context = robot_plant(scenario)
    return plant, context, instance
FILES = {
    "planar3_instability_elbow_down": "instability_planar3_elbow_down.yaml",
    "yumi_right_instability_z_critical_per_joint": "instability_yumi_z_critical_per_joint.yaml",
    "yumi_right_instability_z_varied_position_gains": "instability_yumi_z_varied_position_gains.yaml",
}
# Fit windows: after the non-dominant modes have died out, before the
# classical error leaves the linear range (joint motion < ~5e-3 rad).
CLASSICAL_WINDOW = {"planar3": (0.4, 2.0), "yumi_right": (0.4, 1.2)}
MODIFIED_WINDOW = {"planar3": (0.2, 1.0), "yumi_right": (0.2, 0.8)}
# Measured vs predicted rate (relative). Measured: 0.04 %, 0.4 %, 0.35 % at
# Ts = 0.04 s; 0.3 %, 0.03 %, 0.3 % at Ts = 2 ms (docs/analysis.md).
RATE_TOLERANCE = 0.03
CASES = {case.name: case for case in instability_cases()}


def _load(case_name, suffix):
    return load_scenario(SCENARIOS / FILES[case_name], f"{case_name}_{suffix}")[0]


def test_every_case_ships_with_both_schemes_and_both_periods():
    assert set(FILES) == set(CASES)
    for name, filename in FILES.items():
        assert "instability" in filename
        names = [n for n, _ in list_scenarios(SCENARIOS / filename)]
        assert names == [f"{name}_{s}" for s in
                         ("classical", "modified", "classical_ts_2ms", "modified_ts_2ms")]


@pytest.mark.parametrize("case_name", list(FILES))
def test_scenario_parameters_are_the_cases(case_name):
    case = CASES[case_name]
    for suffix, kind, period in (("classical", "ClassicalHybridController", 0.04),
                                 ("modified", "ModifiedHybridController", 0.04),
                                 ("classical_ts_2ms", "ClassicalHybridController", 0.002),
                                 ("modified_ts_2ms", "ModifiedHybridController", 0.002)):
        s = _load(case_name, suffix)
        assert type(s.controller).__name__ == kind
        assert s.controller.period_s == period
        assert s.initial_joint_positions_rad == pytest.approx(list(case.posture_rad), abs=0)
        assert s.controller.position_gain_per_s == pytest.approx(
            list(case.position_gain_per_s), rel=1e-15)
        assert s.velocity_loop.time_constants_s == pytest.approx(list(case.time_constants_s),
                                                                 rel=1e-15)
        assert tuple(s.controller.task_directions) == tuple(case.task_directions)
        assert tuple(s.contact_switch.directions) == tuple(case.force_directions)
        assert s.contact_switch.initial_force_controlled
        assert s.reference.distance_m == 0.0
        assert type(s.environment).__name__ == "NoEnvironment"
        assert np.max(np.abs(s.initial_joint_velocities_rad_per_s)) <= 1e-3
        if case.arm == "planar3":
            assert isinstance(s.robot, PlanarArm)
            assert tuple(s.robot.link_lengths_m) == tuple(case.link_lengths_m)
            # Servo at bandwidth 30 / T_VR (see the file's header), from M_ii at the posture.
            m = joint_inertia_diagonal(*_plant_context_instance(s))
            w = 30.0 / np.asarray(s.velocity_loop.time_constants_s)
            assert s.velocity_loop.servo_stiffness_N_m_per_rad == pytest.approx(m * w ** 2,
                                                                                 rel=1e-6)
            assert s.velocity_loop.servo_damping_N_m_s_per_rad == pytest.approx(2 * m * w,
                                                                                 rel=1e-5)
        # The analysis says what the file's header says.
        prediction = predicted_free_motion(s)
        if suffix.startswith("classical"):
            assert prediction["continuous_rate_per_s"] > 0
            assert prediction["sampled_spectral_radius"] > 1
        else:
            assert prediction["continuous_rate_per_s"] < 0
            assert prediction["sampled_spectral_radius"] < 1


@pytest.mark.parametrize("case_name", list(FILES))
def test_classical_grows_at_the_sampled_rate(case_name):
    case = CASES[case_name]
    start, end = CLASSICAL_WINDOW[case.arm]
    g = free_motion_growth(_load(case_name, "classical"), fit_start_s=start, fit_end_s=end)
    p = g.prediction
    print(case_name, g.to_dict())
    assert g.growth_factor > 10.0
    assert g.measured_rate_per_s == pytest.approx(p["sampled_rate_per_s"], rel=RATE_TOLERANCE)
    # It is the sampled loop that is measured, not the continuous one.
    assert (abs(g.measured_rate_per_s - p["sampled_rate_per_s"])
            < 0.3 * abs(p["continuous_rate_per_s"] - p["sampled_rate_per_s"]))
    assert g.fit_residual < 0.05


@pytest.mark.parametrize("case_name", list(FILES))
def test_modified_decays(case_name):
    case = CASES[case_name]
    start, end = MODIFIED_WINDOW[case.arm]
    g = free_motion_growth(_load(case_name, "modified"), fit_start_s=start, fit_end_s=end)
    print(case_name, g.to_dict())
    assert g.growth_factor < 0.1
    assert g.measured_rate_per_s < 0.0
    assert g.error_norm[-1] < 0.1 * g.error_norm[1:].max()


@pytest.mark.parametrize("case_name", list(FILES))
def test_fast_sampling_grows_at_the_continuous_eigenvalue(case_name):
    case = CASES[case_name]
    start, end = CLASSICAL_WINDOW[case.arm]
    g = free_motion_growth(_load(case_name, "classical_ts_2ms"), fit_start_s=start,
                           fit_end_s=end)
    print(case_name, g.to_dict())
    assert g.growth_factor > 10.0
    assert g.measured_rate_per_s == pytest.approx(case.max_real_part("classical"),
                                                  rel=RATE_TOLERANCE)
