"""Energy audit (eq. 22-26) on trajectories of the ideal model (21) integrated with scipy."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hybrid_systems.analysis.bounds import alpha_2_bound, dynamically_consistent_inverses
from hybrid_systems.analysis.energy import energy_audit, external_joint_torques
from hybrid_systems.analysis.kinematics import planar_jacobian
from hybrid_systems.errors import DimensionError


def _simulate_ideal(J, M, T, D, K_e, q0_velocity, x0, duration=1.0, samples=4001):
    """Eq. (21) in contact with a spring f_ext = K_e x on all task rows, constant J and M."""
    JT_sharp, _ = dynamically_consistent_inverses(J, M)
    A = np.linalg.pinv(J) @ (JT_sharp / D[:, None])          # S = I: (SJ)^+ D^-1 J^{T#}

    def rhs(_, y):
        x, qd = y[:J.shape[0]], y[J.shape[0]:]
        tau_e = J.T @ (-K_e * x)                              # f_d = 0: tau_e = J^T f_e
        return np.concatenate([J @ qd, (A @ tau_e - qd) / T])

    t = np.linspace(0.0, duration, samples)
    sol = solve_ivp(rhs, (0.0, duration), np.concatenate([x0, q0_velocity]), t_eval=t,
                    rtol=1e-11, atol=1e-13)
    x, qd = sol.y[:J.shape[0]].T, sol.y[J.shape[0]:].T
    tau = external_joint_torques(np.broadcast_to(J, (t.size,) + J.shape), K_e * x)
    return t, qd, tau


def test_one_joint_ideal_model_satisfies_the_inequality_with_equality():
    J, M = np.array([[0.7]]), np.array([[0.3]])
    T, D, K_e = np.array([0.03]), np.array([40.0]), 1000.0
    alpha_2 = alpha_2_bound(J[None], M[None], D).alpha_2
    assert alpha_2 == pytest.approx(0.7 ** 2 * 40.0)           # hand: j^2 D
    t, qd, tau = _simulate_ideal(J, M, T, D, K_e, np.array([0.2]), np.array([-0.004]))
    audit = energy_audit(time_s=t, joint_velocities=qd, tau_e=tau, time_constants_s=T,
                         alpha_2=alpha_2, tolerance=1e-7)
    assert audit.holds, audit.worst_margin
    # Equality case: storage change equals supply plus dissipation up to quadrature error.
    assert np.abs(audit.margin).max() < 1e-4 * np.abs(audit.supply_integral).max()
    assert audit.supply_integral[-1] != 0.0


def test_multi_joint_ideal_model_is_audited_and_the_paper_step_can_fail():
    """Two joints, alpha_2 of (25): reported as found, the margin is computed, not assumed."""
    J = planar_jacobian(np.array([0.4, 1.1]), [0.4, 0.3])
    M = np.array([[0.5, 0.1], [0.1, 0.2]])
    T, D = np.array([0.03, 0.03]), np.array([40.0, 40.0])
    alpha_2 = alpha_2_bound(J[None], M[None], D).alpha_2
    t, qd, tau = _simulate_ideal(J, M, T, D, 1000.0, np.array([0.3, -0.5]), np.array([0.0, -0.003]))
    audit = energy_audit(time_s=t, joint_velocities=qd, tau_e=tau, time_constants_s=T,
                         alpha_2=alpha_2)
    # The storage identity S(t)-S(0) = int alpha_2 q'^T (A tau_e - q') holds along (21):
    JT_sharp, _ = dynamically_consistent_inverses(J, M)
    A = np.linalg.pinv(J) @ (JT_sharp / D[:, None])
    exact_rate = alpha_2 * (np.einsum("ti,ij,tj->t", qd, A, tau) - np.einsum("ti,ti->t", qd, qd))
    from scipy.integrate import cumulative_trapezoid
    identity = cumulative_trapezoid(exact_rate, t, initial=0.0)
    assert np.allclose(identity, audit.storage - audit.storage[0], atol=1e-4 * np.abs(audit.storage - audit.storage[0]).max())
    assert np.isfinite(audit.worst_margin)
    # Finding: starting from rest the inequality holds; with an initial joint
    # velocity q'(0) = (1, 1) rad/s the same ideal loop violates it, so (26)
    # does not follow from (25) for n > 1 (q'^T (I - alpha_2 A) tau_e has no sign).
    t, qd, tau = _simulate_ideal(J, M, T, D, 1000.0, np.zeros(2), np.array([0.0, -0.003]))
    assert energy_audit(time_s=t, joint_velocities=qd, tau_e=tau, time_constants_s=T,
                        alpha_2=alpha_2).holds
    t, qd, tau = _simulate_ideal(J, M, T, D, 1000.0, np.array([1.0, 1.0]), np.array([0.0, -0.003]))
    moving = energy_audit(time_s=t, joint_velocities=qd, tau_e=tau, time_constants_s=T,
                          alpha_2=alpha_2)
    assert not moving.holds and moving.worst_margin < -1e-3


def test_non_passive_trajectory_fails_the_audit():
    """Negative damping, no supply: q' grows on its own, S_f rises with nothing paid in."""
    t = np.linspace(0.0, 0.5, 501)
    qd = np.stack([0.01 * np.exp(4.0 * t), -0.02 * np.exp(4.0 * t)], axis=1)
    audit = energy_audit(time_s=t, joint_velocities=qd, tau_e=np.zeros_like(qd),
                         time_constants_s=[0.03, 0.03], alpha_2=10.0)
    assert not audit.holds
    assert audit.worst_margin < 0
    assert audit.worst_time_s == pytest.approx(t[-1])


def test_shapes_are_checked():
    with pytest.raises(DimensionError, match="joint_velocities"):
        energy_audit(time_s=np.arange(3.0), joint_velocities=np.zeros((4, 2)), tau_e=np.zeros((4, 2)),
                     time_constants_s=[0.03, 0.03], alpha_2=1.0)
