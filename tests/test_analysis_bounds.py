"""alpha_1 (eq. 19), the Lyapunov check (14)-(17), alpha_2 (eq. 25), check_gains."""

import numpy as np
import pytest

from hybrid_systems.analysis.bounds import (
    alpha_1_range,
    alpha_2_bound,
    check_gains,
    dynamically_consistent_inverses,
    lyapunov_check,
    lyapunov_derivative_matrix,
    lyapunov_matrix,
    yumi_mass_matrix,
)
from hybrid_systems.analysis.kinematics import tcp_jacobian
from hybrid_systems.analysis.linearization import free_motion_matrix, joint_space_selection
from hybrid_systems.arm import YUMI_HOME_Q


def test_alpha_1_range_hand_case_and_the_papers_critical_gains():
    T = 0.03
    rng = alpha_1_range([1 / (4 * T)], [T])
    # Paper: K_P = T^-1 / 4 gives 1/(2T) -/+ sqrt(3)/(4T).
    assert rng.lo == pytest.approx(1 / (2 * T) - np.sqrt(3) / (4 * T))
    assert rng.hi == pytest.approx(1 / (2 * T) + np.sqrt(3) / (4 * T))
    assert rng.hi < 1 / T


def test_alpha_1_range_is_empty_with_reasons():
    sigma_bad = alpha_1_range([40.0, 8.0], [0.03, 0.03])     # K T = 1.2 > 1
    assert sigma_bad.empty and "Sigma" in sigma_bad.reason and sigma_bad.to_list() == []
    # Overlap fails: a slow joint at its limit K T = 1 pins alpha = 1/(2T) = 5; a
    # fast one with K T small has [~0, ~1/T] ... choose T = 0.1 (K T = 1) and T = 0.01, K T = 0.99.
    disjoint = alpha_1_range([10.0, 99.0], [0.1, 0.01])
    assert disjoint.empty and "overlap" in disjoint.reason


def test_one_joint_lyapunov_check_matches_the_interval():
    """n = 1, J = 1, S_perp = 1 (G = 1): (18) is exact, so the eigenvalue check and (19) agree."""
    T, K = 0.03, 6.0
    rng = alpha_1_range([K], [T])
    J = np.array([[1.0]])
    for a in np.linspace(0.5, 1.2 / T, 400):
        check = lyapunov_check(J, [0.0], [K], [T], a)
        assert check["positive_definite"] == (a < 1 / T - 1e-9) or abs(a - 1 / T) < 1e-6
        if abs(a - rng.lo) > 1e-6 and abs(a - rng.hi) > 1e-6:
            assert check["derivative_negative_semidefinite"] == (rng.lo < a < rng.hi)


def test_derivative_matrix_is_the_lie_derivative_of_V_p():
    """Second method: -Gamma_Vdot = sym(P Gamma) along the linear error dynamics."""
    J = tcp_jacobian(np.array([0.3, -0.6, -0.9, 0.8, -1.7, 0.5, 1.1]))
    s = np.array([0, 0, 0, 0, 0, 1.0])
    K = np.array([8.0, 8.0, 6.0, 6.0, 5.0, 5.0, 5.0])
    T = np.array([0.04, 0.04, 0.03, 0.03, 0.02, 0.02, 0.02])
    for variant in ("classical", "modified"):
        P = lyapunov_matrix(10.0, K, T)
        A = free_motion_matrix(J, s, K, T, variant)
        G = joint_space_selection(J, s, variant)
        np.testing.assert_allclose(-lyapunov_derivative_matrix(G, 10.0, K, T),
                                   0.5 * (P @ A + A.T @ P), atol=1e-9)


def test_modified_scheme_passes_the_lyapunov_check_at_sampled_postures():
    K = np.full(7, 1 / (4 * 0.03))
    T = np.full(7, 0.03)
    rng = alpha_1_range(K, T)
    q = np.random.default_rng(5).uniform(-2, 2, (300, 7))
    check = lyapunov_check(tcp_jacobian(q), np.array([0, 0, 0, 1.0, 0, 1]), K, T,
                           0.5 * (rng.lo + rng.hi))
    assert check["positive_definite"] and check["derivative_negative_semidefinite"]


def test_alpha_2_hand_case_and_yumi():
    # n = m = 1: J^# D^-1 J^{T#} = 1/(j^2 D), so alpha_2 = j^2 D, for any mass.
    res = alpha_2_bound(np.array([[[0.5]]]), np.array([[[2.0]]]), [30.0])
    assert res.alpha_2 == pytest.approx(0.25 * 30.0)
    q = np.vstack([YUMI_HOME_Q, np.random.default_rng(1).uniform(-1.5, 1.5, (20, 7))])
    J, M = tcp_jacobian(q), yumi_mass_matrix(q)
    JT_sharp, J_sharp = dynamically_consistent_inverses(J, M)
    np.testing.assert_allclose(J @ J_sharp, np.broadcast_to(np.eye(6), (21, 6, 6)), atol=1e-8)
    np.testing.assert_allclose(J_sharp, np.swapaxes(JT_sharp, -1, -2), atol=1e-12)
    D = np.array([4.0, 4.0, 4.0, 40.0, 40.0, 40.0])
    res = alpha_2_bound(J, M, D, q, selection=np.array([0, 0, 0, 0, 0, 1.0]))
    sig = [np.linalg.norm(Js @ np.diag(1 / D) @ Jt, 2) for Js, Jt in zip(J_sharp, JT_sharp)]
    assert res.alpha_2 == pytest.approx(1 / max(sig))
    assert res.worst_posture_rad == tuple(q[int(np.argmax(sig))])
    assert res.alpha_2_selected >= res.alpha_2                 # (24): the tight value is larger


def test_check_gains_reports_reasons():
    good = check_gains(position_gain_per_s=[8.33] * 7, time_constants_s=[0.03] * 7,
                       damping=[40.0], alpha_1=20.0)
    assert good.ok, good.reasons
    bad = check_gains(position_gain_per_s=[50.0] * 7, time_constants_s=[0.03] * 7,
                      damping=[-1.0], alpha_2=2.0, alpha_2_sup=1.0)
    assert not bad.ok
    text = " ".join(bad.reasons)
    assert "Sigma" in text and "D must be > 0" in text and "(25)" in text
    outside = check_gains(position_gain_per_s=[8.33], time_constants_s=[0.03], alpha_1=40.0)
    assert any("outside" in r for r in outside.reasons)
    assert any("not positive" in r for r in outside.reasons)
