"""Gain design of D: continuous closed form, sampled loop, full 2n-state checks, the API."""

import numpy as np
import pytest

from hybrid_systems.analysis.design import (
    compare_designs,
    contact_closed_loop,
    continuous_force_poles,
    critical_damping_1d,
    design_force_damping,
    discrete_damping_for_ratio_1d,
    discrete_pair_damping_ratio,
    pair_damping_ratio,
    sampled_force_loop_1d,
    sampled_force_poles_1d,
)
from hybrid_systems.analysis.kinematics import DIRECTION_NAMES, tcp_jacobian
from hybrid_systems.arm import YUMI_HOME_Q
from hybrid_systems.errors import ConfigError, DimensionError

K_E, T, TS = 1000.0, 0.03, 0.04


def test_continuous_hand_case():
    D = critical_damping_1d(K_E, T)
    assert D == pytest.approx(4 * K_E * T)                   # 120 N s/m
    poles = continuous_force_poles(np.array([[T]]), [0.0], np.array([[K_E]]), [D])
    np.testing.assert_allclose(poles, [-1 / (2 * T)] * 2, atol=1e-4)   # double pole at -(1+P)/(2T)
    P, delta = 0.5, 0.7
    D = 4 * delta ** 2 * K_E * T / (1 + P) ** 2
    poles = continuous_force_poles(np.array([[T]]), [P], np.array([[K_E]]), [D])
    assert pair_damping_ratio(*poles) == pytest.approx(delta)
    assert abs(poles[0]) == pytest.approx(np.sqrt(K_E / (D * T)))


def test_sampled_loop_matches_the_hand_derived_zoh_matrices():
    D, P = 40.0, 0.3
    e = np.exp(-TS / T)
    k = K_E / D
    b = TS - T * (1 - e)
    hand = np.array([[1 - b * k, T * (1 - e) - b * P], [-(1 - e) * k, e - (1 - e) * P]])
    np.testing.assert_allclose(sampled_force_loop_1d(K_E, T, D, P, TS), hand, atol=1e-14)
    alpha, beta, c = 1 + e - (1 - e) * P, e - (1 - e) * P, T * (1 - e) ** 2 - b * e
    np.testing.assert_allclose(np.poly(hand), [1, -(alpha - b * k), beta + c * k], atol=1e-12)


def test_discrete_critical_damping_is_a_double_real_pole_and_differs_from_continuous():
    D_c = critical_damping_1d(K_E, T)
    D_d = discrete_damping_for_ratio_1d(K_E, T, 1.0, 0.0, TS)
    z = sampled_force_poles_1d(K_E, T, D_d, 0.0, TS)
    assert abs(z[0] - z[1]) < 1e-6 and abs(z[0].imag) < 1e-6 and 0 < z[0].real < 1
    # The continuous design sampled at Ts is oscillatory: complex poles, zeta_d < 0.9.
    zc = sampled_force_poles_1d(K_E, T, D_c, 0.0, TS)
    assert abs(zc[0].imag) > 0.1 and discrete_pair_damping_ratio(*zc, TS) < 0.9
    assert D_d > 1.3 * D_c
    print(f"\nK_e=1000 N/m, T=0.03 s, P=0: continuous D_crit = {D_c:.1f} N s/m, "
          f"discrete (Ts=0.04 s) D_crit = {D_d:.1f} N s/m")


@pytest.mark.parametrize("delta", [0.4, 0.7, 1.5])
def test_discrete_root_search_meets_the_target(delta):
    D = discrete_damping_for_ratio_1d(K_E, T, delta, 0.2, TS)
    z = sampled_force_poles_1d(K_E, T, D, 0.2, TS)
    assert discrete_pair_damping_ratio(*z, TS) == pytest.approx(delta, rel=1e-8)


def test_papers_gains_in_discrete_time():
    z5 = sampled_force_poles_1d(K_E, T, 5.0, 0.0, TS)
    z40 = sampled_force_poles_1d(K_E, T, 40.0, 0.0, TS)
    assert np.abs(z5).max() > 1.0                          # Fig. 4: bouncing, unstable
    assert np.abs(z40).max() < 1.0 and abs(z40[0].imag) > 0.1   # Fig. 3: stable, oscillatory
    # In continuous time both are stable: the instability is the sampling.
    assert continuous_force_poles(np.array([[T]]), [0.0], np.array([[K_E]]), [5.0]).real.max() < 0


def test_full_system_has_the_reduced_poles_when_the_reduction_is_exact():
    """task = force rows only, equal T: the 2n-state loop contains the reduced pair, both domains."""
    J = tcp_jacobian(YUMI_HOME_Q)
    res = design_force_damping(J=J[[5]], time_constants_s=[T] * 7, stiffness_N_per_m=K_E,
                               damping_ratio=0.7, velocity_feedback=0.2, force_directions=["z"],
                               task_directions=["z"], period_s=TS)
    for name, entry in res.designs.items():
        full = contact_closed_loop(J=J[[5]], time_constants_s=[T] * 7, force_directions=["z"],
                                   task_directions=["z"], damping=entry["D_N_s_per_m"],
                                   stiffness_N_per_m=K_E, velocity_feedback=0.2, period_s=TS)
        for p in entry["continuous_poles"]:
            assert np.abs(full["continuous_poles"] - p).min() < 1e-6 * abs(p), name
        for z in entry["discrete_poles"]:
            assert np.abs(full["discrete_poles"] - z).min() < 1e-6, name


def test_classical_force_map_decouples_all_six_rows():
    """J J^+ S = S: with equal T and K_P the classical loop has the reduced pair exactly."""
    J = tcp_jacobian(YUMI_HOME_Q)
    res = design_force_damping(J=J, time_constants_s=[T] * 7, stiffness_N_per_m=K_E,
                               damping_ratio=0.6, velocity_feedback=0.0, force_directions=["z"],
                               task_directions=list(DIRECTION_NAMES))
    full = contact_closed_loop(J=J, time_constants_s=[T] * 7, force_directions=["z"],
                               task_directions=list(DIRECTION_NAMES), damping=res.D_N_s_per_m,
                               stiffness_N_per_m=K_E, position_gain_per_s=[8.0] * 7,
                               variant="classical")
    for p in res.continuous_poles:
        assert np.abs(full["continuous_poles"] - p).min() < 1e-6 * abs(p)


def test_several_directions_meet_their_modal_targets():
    J = tcp_jacobian(YUMI_HOME_Q)
    T7 = [0.04, 0.04, 0.03, 0.03, 0.02, 0.02, 0.02]
    res = design_force_damping(J=J, time_constants_s=T7, stiffness_N_per_m=[1000, 500, 2000],
                               damping_ratio=[1.0, 0.7, 1.0], velocity_feedback=[0, 0.5, 0],
                               force_directions=["x", "y", "z"],
                               task_directions=list(DIRECTION_NAMES), period_s=TS)
    np.testing.assert_allclose(res.designs["continuous"]["continuous_damping_ratio"],
                               [1.0, 0.7, 1.0], rtol=1e-8)
    np.testing.assert_allclose(res.designs["discrete"]["discrete_damping_ratio"][1], 0.7, rtol=1e-8)


def test_api_dict_keys_and_errors():
    J = tcp_jacobian(YUMI_HOME_Q)
    res = design_force_damping(J=J, time_constants_s=[T] * 7, stiffness_N_per_m=K_E,
                               damping_ratio=1.0, velocity_feedback=0.0, force_directions=["z"],
                               task_directions=list(DIRECTION_NAMES), period_s=TS)
    d = res.to_dict()
    assert set(d) == {"force_directions", "domain", "period_s", "damping_ratio",
                      "stiffness_N_per_m", "velocity_feedback", "equivalent_time_constants_s",
                      "D_N_s_per_m", "continuous_poles", "discrete_poles", "continuous_design",
                      "discrete_design"}
    assert d["domain"] == "discrete" and d["D_N_s_per_m"] == d["discrete_design"]["D_N_s_per_m"]
    assert d["continuous_design"]["D_N_s_per_m"][0] == pytest.approx(4 * K_E * T)
    table = compare_designs(res, extra_damping=(5.0, 40.0))
    assert "continuous" in table and "discrete" in table and len(table.splitlines()) == 5
    with pytest.raises(ConfigError, match="force_directions"):
        design_force_damping(J=J, time_constants_s=[T] * 7, stiffness_N_per_m=K_E,
                             damping_ratio=1.0, velocity_feedback=0.0, force_directions=["z"],
                             task_directions=["x", "y"])
    with pytest.raises(DimensionError, match="damping_ratio"):
        design_force_damping(J=J, time_constants_s=[T] * 7, stiffness_N_per_m=K_E,
                             damping_ratio=[1.0, 1.0], velocity_feedback=0.0,
                             force_directions=["z"], task_directions=list(DIRECTION_NAMES))
