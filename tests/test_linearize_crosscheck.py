"""Drake cross-checks of the free-motion linearization (hybrid_systems.analysis.crosscheck).

1. Drake's Linearize of a continuous diagram (continuous MultibodyPlant,
   InverseDynamics realising eq. (6), MatrixGain for -K_P G) equals Gamma of
   eq. (8)/(13). Measured: largest eigenvalue difference 6e-14 (planar) and
   1.5e-6 1/s (YuMi; defective zero eigenvalues amplify the 1e-10 matrix
   difference).
2. The finite-difference Jacobian of the real discrete station over one
   period Ts. Measured largest eigenvalue differences: 5e-4 / 3e-4 / 2.5e-5 to
   the model of the implemented timing, 2e-3 / 5.5e-3 to the paper's sampled
   model (docs/analysis.md).
"""

from pathlib import Path

import numpy as np
import pytest

from hybrid_systems.analysis.crosscheck import (
    drake_continuous_linearization,
    finite_difference_sampled_map,
    implemented_sampled_map,
    spectrum_distance,
)
from hybrid_systems.analysis.linearization import (
    joint_space_selection,
    lag_zoh_matrices,
    sampled_free_motion_matrix,
)
from hybrid_systems.analysis.simulated import (
    scenario_jacobian,
    scenario_position_gain,
    scenario_selection,
)
from hybrid_systems.errors import ConfigError, DimensionError
from hybrid_systems.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
RUNS = [
    ("instability_planar3_elbow_down.yaml", "planar3_instability_elbow_down_classical"),
    ("instability_planar3_elbow_down.yaml", "planar3_instability_elbow_down_modified"),
    ("instability_yumi_z_critical_per_joint.yaml",
     "yumi_right_instability_z_critical_per_joint_classical"),
    ("instability_yumi_z_critical_per_joint.yaml",
     "yumi_right_instability_z_critical_per_joint_modified"),
]


def _scenario(filename, name):
    return load_scenario(SCENARIOS / filename, name)[0]


def test_spectrum_distance_matches_one_to_one():
    d, matched = spectrum_distance([1.0, 2.0], [2.1, 0.0, 0.95])
    assert d == pytest.approx(0.1)
    assert matched == pytest.approx([0.95, 2.1])
    # A double eigenvalue needs two partners, not the same one twice.
    d, _ = spectrum_distance([1.0, 1.0], [1.0, 3.0])
    assert d == pytest.approx(2.0)
    with pytest.raises(DimensionError):
        spectrum_distance([1.0, 2.0], [1.0])


@pytest.mark.parametrize("filename,name", RUNS)
def test_drake_linearize_of_the_continuous_diagram_equals_gamma(filename, name):
    check = drake_continuous_linearization(_scenario(filename, name))
    print(name, check.max_eigenvalue_difference, check.max_matrix_difference)
    assert check.max_jacobian_difference < 1e-9
    assert check.max_matrix_difference < 1e-8
    assert check.max_eigenvalue_difference < 1e-5
    # The sign of the leading eigenvalue survives: classical unstable, modified not.
    lead = check.drake_eigenvalues.real.max()
    assert (lead > 1.0) if "classical" in name else (lead < 1e-6)


def test_implemented_map_with_and_without_the_sample_delay_has_one_spectrum():
    """d = 0 and d = 1 are the same loop observed at shifted instants."""
    s = _scenario(*RUNS[2])
    args = (scenario_jacobian(s), scenario_selection(s), scenario_position_gain(s),
            s.velocity_loop.time_constants_s, "classical")
    z0 = np.linalg.eigvals(implemented_sampled_map(*args, period_s=0.04, plant_step_s=0.001,
                                                   sample_delay_steps=0))
    z1 = np.linalg.eigvals(implemented_sampled_map(*args, period_s=0.04, plant_step_s=0.001,
                                                   sample_delay_steps=1))
    assert spectrum_distance(z0, z1)[0] < 1e-6
    # And with d = 0 it is the paper's ZOH loop up to the lag's position rule
    # (q(k+1) = q(k) + h q'(k+1) instead of the exact integral): a small shift.
    exact = np.linalg.eigvals(sampled_free_motion_matrix(*args, 0.04, reduced=False))
    assert 1e-5 < spectrum_distance(exact, z0)[0] < 1e-2
    with pytest.raises(ConfigError):
        implemented_sampled_map(*args, period_s=0.0405, plant_step_s=0.001)


def test_implemented_map_by_hand_for_one_joint():
    """n = 1, J = 1, S = 0 (position only): G = 1, K_P G = k; compared with 40 explicit steps."""
    J, s, k, t = np.array([[1.0]]), np.array([0.0]), np.array([5.0]), np.array([0.03])
    h, N = 0.001, 40
    M = implemented_sampled_map(J, s, k, t, "modified", period_s=N * h, plant_step_s=h,
                                sample_delay_steps=0)
    a = np.exp(-h / t[0])
    A = np.array([[1.0, h * a], [0.0, a]])
    B = np.array([[h * (1 - a)], [1 - a]])
    x = np.array([1e-3, 2e-3])
    u = -k[0] * x[0]
    for _ in range(N):
        x = A @ x + B[:, 0] * u
    assert M[:2, :2] @ np.array([1e-3, 2e-3]) == pytest.approx(x, rel=1e-12)
    assert M[2, 0] == pytest.approx(-5.0)


@pytest.mark.parametrize("filename,name", RUNS)
def test_finite_difference_map_of_the_station_matches_the_analysis(filename, name):
    check = finite_difference_sampled_map(_scenario(filename, name))
    print(name, check.to_dict())
    # The implemented timing explains most of the difference to the paper's model.
    assert check.max_difference_to_implemented < 2e-3
    assert check.max_difference_to_analysis < 1e-2
    assert check.max_difference_to_implemented < check.max_difference_to_analysis
    assert abs(check.finite_difference_leading_pole - check.analysis_leading_pole) < 5e-3
    if "classical" in name:
        assert abs(check.finite_difference_leading_pole) > 1.05
    else:
        assert abs(check.finite_difference_leading_pole) < 0.7


def test_station_samples_the_state_after_the_plant_step():
    """The measured timing: the command at t_k sees q(t_k + h), held u_prev drives one step."""
    s = _scenario(*RUNS[0])
    check = finite_difference_sampled_map(s)
    M = check.finite_difference_map
    n = 3
    k = scenario_position_gain(s)
    KG = k[:, None] * joint_space_selection(scenario_jacobian(s), scenario_selection(s),
                                            "classical")
    h = s.plant.time_step
    # du/de = -K_P G exactly; du/de' = -K_P G h (one plant step of motion before the sample).
    assert np.abs(M[2 * n:, :n] + KG).max() < 1e-6 * np.abs(KG).max()
    assert M[2 * n:, n:2 * n] == pytest.approx(-KG * h, rel=0.05, abs=1e-4 * np.abs(KG).max() * h)
    # The held command enters through one plant step of the lag: q'-row gain 1 - exp(-h/T)
    # then the lag's decay over the rest of the period.
    _, Gam = lag_zoh_matrices(s.velocity_loop.time_constants_s, h)
    t = np.asarray(s.velocity_loop.time_constants_s)
    expected = np.diag(Gam[n:]) * np.exp(-(0.04 - h) / t)
    assert np.diag(M[n:2 * n, 2 * n:]) == pytest.approx(expected, rel=0.05)
