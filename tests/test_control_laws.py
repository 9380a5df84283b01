"""Tests of the pure control laws (hybrid_systems.control.laws) and their
pseudo-inverse numerics (hybrid_systems.control.pinv).

Hand derivations on small matrices, projection identities of the paper,
the free-motion stability claim of section 4.2, the damped inverse near a
real singular posture of the YuMi arm (Drake's Jacobian), the orientation
error against Drake's Jacobian, and the bad-input table.
"""

import numpy as np
import pytest

from hybrid_systems.analysis.linearization import free_motion_matrix
from hybrid_systems.config import DIRECTION_NAMES
from hybrid_systems.control import laws, pinv
from hybrid_systems.errors import ConfigError, DimensionError

RNG_SEED = 20240611


# --------------------------------------------------------------------------
# Hand derivations

# J = [[1, 1, 0], [0, 1, 1]]: J J^T = [[2, 1], [1, 2]], (J J^T)^-1 = [[2, -1], [-1, 2]] / 3,
# J^+ = J^T (J J^T)^-1 = [[2, -1], [1, 1], [-1, 2]] / 3.
J_HAND = np.array([[1.0, 1.0, 0.0], [0.0, 1.0, 1.0]])
J_HAND_PINV = np.array([[2.0, -1.0], [1.0, 1.0], [-1.0, 2.0]]) / 3.0


def test_pinv_of_hand_matrix():
    np.testing.assert_allclose(pinv.damped_pinv(J_HAND), J_HAND_PINV, atol=1e-15)
    # Second method: numpy's pinv (only in the test).
    np.testing.assert_allclose(pinv.damped_pinv(J_HAND), np.linalg.pinv(J_HAND), atol=1e-14)


def test_selected_pinv_by_hand():
    # S = diag(1, 0): S J = [[1, 1, 0], [0, 0, 0]]; (S J)^+ = [[1/2, 0], [1/2, 0], [0, 0]]
    # (the row's pinv is r^T / |r|^2), while the classical J^+ S = [[2/3, 0], [1/3, 0], [-1/3, 0]].
    SJ_pinv = pinv.selected_pinv(J_HAND, [1.0, 0.0])
    np.testing.assert_allclose(SJ_pinv, [[0.5, 0.0], [0.5, 0.0], [0.0, 0.0]], atol=1e-15)
    np.testing.assert_allclose(laws.classical_force_projection(J_HAND, [1.0, 0.0]),
                               [[2 / 3, 0.0], [1 / 3, 0.0], [-1 / 3, 0.0]], atol=1e-15)
    # S is given by its diagonal only (there is no rotated task frame).
    with pytest.raises(DimensionError, match=r"\(2,\)"):
        pinv.selected_pinv(J_HAND, np.diag([1.0, 0.0]))


def test_modified_law_by_hand():
    # n = 3, m = 2 (rows "x", "z"), S = diag(0, 1), K_P = diag(2, 3, 4), D = 10, f_d = 0.
    # Position row x: (S_perp J)^+ x_e = [1,1,0]^T/2 * 0.1 = [0.05, 0.05, 0]; times K_P -> [0.1, 0.15, 0].
    # Force row z: f = -4 (pressing down), deadband 0: D^-1 (0 - (-4)) = 0.4;
    # (S J)^+ = [0,1,1]^T/2 -> [0, 0.2, 0.2]. Sum: [0.1, 0.35, 0.2].
    q_r = laws.modified_velocity_command(
        jacobian=J_HAND, pose_error=[0.1, 0.7], force_measured=[3.0, -4.0],
        force_desired=[0.0, 0.0], joint_velocity=np.zeros(3), selection=[0.0, 1.0],
        position_gain=[2.0, 3.0, 4.0], damping=[10.0, 10.0])
    np.testing.assert_allclose(q_r, [0.1, 0.35, 0.2], atol=1e-15)
    # Pressing down with f_d = 0 commands the TCP up in z: (J q'_r)_z > 0.
    assert (J_HAND @ q_r)[1] > 0


def test_modified_law_against_explicit_formula():
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(50):
        n, m = 7, 6
        J = rng.standard_normal((m, n))
        s = (rng.random(m) < 0.5).astype(float)
        x_e, f, f_d, qd, zeta, v_ref = (rng.standard_normal(k) for k in (m, m, m, n, n, m))
        kp = rng.uniform(1, 10, n)
        D = rng.uniform(5, 50, m)
        P = rng.uniform(0, 1, m)
        got = laws.modified_velocity_command(
            jacobian=J, pose_error=x_e, force_measured=f, force_desired=f_d, joint_velocity=qd,
            selection=s, position_gain=kp, damping=D, velocity_feedback=P,
            null_space_vector=zeta, reference_velocity=v_ref)
        S, Sp = np.diag(s), np.diag(1 - s)
        pinv = np.linalg.pinv
        expected = (np.diag(kp) @ pinv(Sp @ J) @ x_e + pinv(Sp @ J) @ v_ref
                    + pinv(S @ J) @ (np.diag(1 / D) @ (f_d - f) - np.diag(P) @ J @ qd)
                    + (np.eye(n) - pinv(J) @ J) @ zeta)
        np.testing.assert_allclose(got, expected, atol=1e-10)


def test_classical_law_against_explicit_formula():
    rng = np.random.default_rng(RNG_SEED + 1)
    for _ in range(50):
        n, m = 7, 6
        J = rng.standard_normal((m, n))
        s = (rng.random(m) < 0.5).astype(float)
        x_e, f, f_d, zeta = (rng.standard_normal(k) for k in (m, m, m, n))
        kp = rng.uniform(1, 10, n)
        D = rng.uniform(5, 50, m)
        got = laws.classical_velocity_command(
            jacobian=J, pose_error=x_e, force_measured=f, force_desired=f_d, selection=s,
            position_gain=kp, damping=D, null_space_vector=zeta)
        S, Sp, Jp = np.diag(s), np.diag(1 - s), np.linalg.pinv(J)
        expected = (np.diag(kp) @ Jp @ Sp @ x_e + Jp @ S @ np.diag(1 / D) @ (f_d - f)
                    + (np.eye(n) - Jp @ J) @ zeta)
        np.testing.assert_allclose(got, expected, atol=1e-10)


def test_full_damping_matrix_is_solved():
    D = np.array([[20.0, 5.0], [5.0, 10.0]])
    got = laws.modified_velocity_command(
        jacobian=J_HAND, pose_error=[0, 0], force_measured=[1.0, 2.0], force_desired=[0, 0],
        joint_velocity=np.zeros(3), selection=[1.0, 1.0], position_gain=[1, 1, 1], damping=D)
    np.testing.assert_allclose(got, J_HAND_PINV @ np.linalg.solve(D, [-1.0, -2.0]), atol=1e-14)


def test_deadband_is_continuous_and_only_in_force_rows():
    width = np.array([0.3, 0.3, 0.3])
    f = np.array([0.2, -0.5, 1.0])
    # Row 0 inside the band -> 0; row 1 -> -0.2; row 2 is a position row: unchanged.
    np.testing.assert_allclose(laws.apply_deadband(f, width, [1, 1, 0]), [0.0, -0.2, 1.0])
    xs = np.linspace(-1, 1, 2001)
    ys = laws.apply_deadband(xs, 0.3)
    assert np.max(np.abs(np.diff(ys))) <= np.max(np.diff(xs)) + 1e-15
    # In the law: f_d = -5, deadband 0.3 -> the equilibrium (zero command) is at f = -5.3.
    for f_z, sign in ((-5.3, 0.0), (-5.0, -1.0), (-5.6, 1.0)):
        q_r = laws.modified_velocity_command(
            jacobian=J_HAND, pose_error=[0, 0], force_measured=[0.0, f_z],
            force_desired=[0.0, -5.0], joint_velocity=np.zeros(3), selection=[0.0, 1.0],
            position_gain=[1, 1, 1], damping=[10.0, 10.0], deadband=[0.3, 0.3])
        vz = (J_HAND @ q_r)[1]
        assert np.sign(np.round(vz, 12)) == sign


# --------------------------------------------------------------------------
# Projections (section 4)


def _random_case(rng, n=7, m=6):
    J = rng.standard_normal((m, n))
    s = (rng.random(m) < 0.5).astype(float)
    if s.all() or not s.any():
        s[0] = 1.0 - s[0]
    return J, s


def test_selected_pinv_identity_after_eq_23():
    rng = np.random.default_rng(RNG_SEED + 2)
    for _ in range(200):
        J, s = _random_case(rng)
        SJp = pinv.selected_pinv(J, s)
        np.testing.assert_allclose(SJp @ J, SJp @ (np.diag(s) @ J), atol=1e-12)


def test_projection_properties():
    rng = np.random.default_rng(RNG_SEED + 3)
    worst_asymmetry = 0.0
    for _ in range(200):
        J, s = _random_case(rng)
        sp = 1.0 - s
        Pm = pinv.selected_pinv(J, sp) @ (np.diag(sp) @ J)
        np.testing.assert_allclose(Pm @ Pm, Pm, atol=1e-11)
        np.testing.assert_allclose(Pm, Pm.T, atol=1e-12)
        N = laws.null_space_projector(J)
        np.testing.assert_allclose(N @ N, N, atol=1e-11)
        np.testing.assert_allclose(N, N.T, atol=1e-12)
        assert np.linalg.norm(J @ N) < 1e-12
        Pc = laws.classical_position_projection(J, sp)
        np.testing.assert_allclose(Pc @ Pc, Pc, atol=1e-11)
        worst_asymmetry = max(worst_asymmetry, np.max(np.abs(Pc - Pc.T)))
    # The classical joint-space "selection" is an oblique projector: not symmetric.
    assert worst_asymmetry > 0.1


def test_null_space_term_moves_no_tcp():
    rng = np.random.default_rng(RNG_SEED + 4)
    for _ in range(100):
        J, s = _random_case(rng)
        zeta = rng.standard_normal(7)
        base = dict(jacobian=J, pose_error=np.zeros(6), force_measured=np.zeros(6),
                    force_desired=np.zeros(6), joint_velocity=np.zeros(7), selection=s,
                    position_gain=np.ones(7), damping=np.ones(6))
        with_zeta = laws.modified_velocity_command(null_space_vector=zeta, **base)
        without = laws.modified_velocity_command(**base)
        assert np.linalg.norm(J @ (with_zeta - without)) < 1e-9
        # Not vacuous: the term is the projection of zeta onto ker J (1-dimensional here).
        np.testing.assert_allclose(with_zeta - without,
                                   (np.eye(7) - np.linalg.pinv(J) @ J) @ zeta, atol=1e-12)
        assert np.linalg.norm(with_zeta - without) > 1e-6


def test_free_motion_modified_has_no_unstable_eigenvalue():
    """1000 random J, T_VR, K_P with Sigma = I - K_P T_VR >= 0: no eigenvalue in the open
    right half plane for the modified scheme (section 4.2); the classical scheme has some."""
    rng = np.random.default_rng(RNG_SEED + 5)
    worst_modified = -np.inf
    classical_unstable = 0
    for _ in range(1000):
        n = int(rng.integers(3, 8))
        m = int(rng.integers(2, min(n, 6) + 1))
        J = rng.standard_normal((m, n))
        s = (rng.random(m) < 0.5).astype(float)
        if s.all():
            s[0] = 0.0
        T = rng.uniform(0.005, 0.1, n)
        kp = rng.uniform(0.01, 1.0, n) / T
        assert np.all(1.0 - kp * T >= 0)
        Gm = free_motion_matrix(J, s, kp, T, "modified")
        worst_modified = max(worst_modified, np.linalg.eigvals(Gm).real.max())
        Gc = free_motion_matrix(J, s, kp, T, "classical")
        classical_unstable += np.linalg.eigvals(Gc).real.max() > 1e-9
    assert worst_modified < 1e-9
    assert classical_unstable > 0


def test_dynamically_consistent_inverse():
    rng = np.random.default_rng(RNG_SEED + 6)
    J = rng.standard_normal((6, 7))
    A = rng.standard_normal((7, 7))
    M = A @ A.T + 7 * np.eye(7)
    JT_sharp = laws.dynamically_consistent_inverse(J, M)
    Minv = np.linalg.inv(M)
    np.testing.assert_allclose(JT_sharp, np.linalg.inv(J @ Minv @ J.T) @ J @ Minv, atol=1e-12)
    np.testing.assert_allclose(JT_sharp @ J.T, np.eye(6), atol=1e-12)
    assert np.linalg.norm(J @ Minv @ (np.eye(7) - J.T @ JT_sharp)) < 1e-12


# --------------------------------------------------------------------------
# Damped inverse


def test_damped_pinv_ramp_and_bound():
    U, _ = np.linalg.qr(np.random.default_rng(1).standard_normal((3, 3)))
    V, _ = np.linalg.qr(np.random.default_rng(2).standard_normal((4, 4)))
    lam0, w0 = 0.05, 1e-2
    for smallest in (1.0, 1e-2, 1e-4, 0.0):
        sigma = np.array([1.0, 0.5, smallest])
        A = U @ np.diag(sigma) @ V[:3]
        result = pinv.damped_pinv_svd(A, lam0, w0)
        w = float(np.prod(sigma))
        lam = lam0 * (1 - w / w0) if w < w0 else 0.0
        assert result.manipulability == pytest.approx(w, abs=1e-15)
        assert result.damping == pytest.approx(lam, abs=1e-15)
        expected = V[:3].T @ np.diag(sigma / (sigma ** 2 + lam ** 2)) @ U.T
        np.testing.assert_allclose(result.pinv, expected, atol=1e-9)
        assert np.all(np.isfinite(result.pinv))
        if lam > 0:
            assert np.linalg.norm(result.pinv, 2) <= 1 / (2 * lam) + 1e-12
    # Continuity at the threshold: lambda -> 0 as w -> w0.
    assert pinv.nakamura_hanafusa_damping(w0 * (1 - 1e-9), lam0, w0) < 1e-9 * lam0 * 1.01


# --------------------------------------------------------------------------
# Orientation error


def _rotation(axis, angle):
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


@pytest.mark.parametrize("angle", [1e-9, 0.3, 2.0, np.pi - 1e-7])
def test_orientation_error_is_rotation_vector(angle):
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    R = _rotation([1, 2, 3], 0.7)
    Rd = _rotation(axis, angle) @ R
    np.testing.assert_allclose(laws.orientation_error(R, Rd), angle * axis, atol=1e-9)
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RotationMatrix
    q = RotationMatrix(R).ToQuaternion()
    qd = RotationMatrix(Rd).ToQuaternion()
    np.testing.assert_allclose(
        laws.orientation_error_quaternion([q.w(), q.x(), q.y(), q.z()],
                                          [-qd.w(), -qd.x(), -qd.y(), -qd.z()]),
        angle * axis, atol=1e-9)
    assert isinstance(q, Quaternion)


def test_orientation_error_first_order_matches_drake_jacobian():
    """e_R(q, q + eps dq) = J_w eps dq + O(eps^2), with Drake's spatial Jacobian of the TCP."""
    from pydrake.multibody.tree import JacobianWrtVariable

    from hybrid_systems.arm import TCP_FRAME_NAME, YUMI_HOME_Q
    from rigs import finalized_yumi_plant

    plant, _ = finalized_yumi_plant(0.001)
    ctx = plant.CreateDefaultContext()
    tcp = plant.GetFrameByName(TCP_FRAME_NAME)
    plant.SetPositions(ctx, YUMI_HOME_Q)
    X0 = tcp.CalcPoseInWorld(ctx)
    J = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, tcp, np.zeros(3),
                                          plant.world_frame(), plant.world_frame())
    dq = np.random.default_rng(3).standard_normal(7)
    residuals = []
    for eps in (1e-3, 1e-4):
        plant.SetPositions(ctx, YUMI_HOME_Q + eps * dq)
        X1 = tcp.CalcPoseInWorld(ctx)
        x_e = laws.pose_error(X0.rotation().matrix(), X0.translation(),
                              X1.rotation().matrix(), X1.translation())
        residuals.append(np.linalg.norm(x_e - J @ (eps * dq)) / np.linalg.norm(J @ (eps * dq)))
    # First order: the relative residual shrinks ~10x with eps (second-order remainder).
    assert residuals[1] < 1e-3
    assert residuals[0] / residuals[1] == pytest.approx(10.0, rel=0.2)


# --------------------------------------------------------------------------
# Selection matrices


def test_selection_matrix_and_complement():
    S = laws.selection_matrix(["z"], list(DIRECTION_NAMES))
    np.testing.assert_array_equal(S, np.diag([0, 0, 0, 0, 0, 1]))
    np.testing.assert_array_equal(laws.selection_complement(S) + S, np.eye(6))
    # Subsets keep the order of the task directions, as named.
    np.testing.assert_array_equal(np.diag(laws.selection_matrix(["z"], ["x", "z"])), [0, 1])
    np.testing.assert_array_equal(np.diag(laws.selection_matrix(["z"], ["z", "x"])), [1, 0])
    np.testing.assert_array_equal(laws.direction_indices(["z", "rx", "x"]), [5, 0, 3])


# --------------------------------------------------------------------------
# Null-space vectors


def test_null_space_vectors_by_hand():
    np.testing.assert_allclose(laws.posture_zeta([0.1, 0.2], [0.0, 0.5], 2.0), [-0.2, 0.6])
    lower, upper = np.array([-1.0, -1.0, -1.0]), np.array([1.0, 1.0, 1.0])
    z = laws.joint_limit_zeta([-0.9, 0.0, 0.95], lower, upper, 0.2, 3.0)
    # Joint 0 is 0.1 inside the lower margin -> +0.3; joint 2 is 0.15 inside the upper -> -0.45.
    np.testing.assert_allclose(z, [0.3, 0.0, -0.45], atol=1e-15)
    np.testing.assert_allclose(laws.clamp_null_space_vector([3.0, 4.0], [0.0, 1.0]), [0.6, 0.8])
    np.testing.assert_allclose(laws.clamp_null_space_vector([0.3, 0.4], [0.0, 1.0]), [0.3, 0.4])


# --------------------------------------------------------------------------
# Contact switch state machine


def _switch_args(**kw):
    args = dict(switched=np.array([0, 0, 0, 0, 0, 1], dtype=bool), threshold=np.full(6, 0.3),
                release=np.full(6, 0.1), return_after_s=0.2)
    args.update(kw)
    return args


def test_switch_transition_sequence():
    state = laws.SwitchState(np.zeros(6), np.full(6, np.nan), np.nan)
    f = np.zeros(6)
    state = laws.contact_switch_transition(state, f, 0.0, **_switch_args())
    assert state.force_mode[5] == 0 and np.isnan(state.switch_time)
    f[5] = 0.31
    f[3] = 5.0  # not a switched direction
    state = laws.contact_switch_transition(state, f, 0.04, **_switch_args())
    assert state.force_mode.tolist() == [0, 0, 0, 0, 0, 1] and state.switch_time == 0.04
    f[5] = 0.2  # between release and threshold: still in contact (hysteresis)
    state = laws.contact_switch_transition(state, f, 0.08, **_switch_args())
    assert state.force_mode[5] == 1 and np.isnan(state.lost_since[5])
    f[5] = 0.05  # lost
    for t in (0.12, 0.16, 0.20, 0.24):
        state = laws.contact_switch_transition(state, f, t, **_switch_args())
        assert state.force_mode[5] == 1
    state = laws.contact_switch_transition(state, f, 0.32, **_switch_args())
    assert state.force_mode[5] == 0  # 0.20 s after the loss at 0.12
    assert state.switch_time == 0.04  # first switch time kept
    never = laws.contact_switch_transition(
        laws.SwitchState(np.array([0, 0, 0, 0, 0, 1.0]), np.full(6, np.nan), 0.04), f, 10.0,
        **_switch_args(return_after_s=None))
    assert never.force_mode[5] == 1


# --------------------------------------------------------------------------
# Bad input


def _law_kwargs(**override):
    kw = dict(jacobian=J_HAND, pose_error=[0.0, 0.0], force_measured=[0.0, 0.0],
              force_desired=[0.0, 0.0], joint_velocity=np.zeros(3), selection=[0.0, 1.0],
              position_gain=[1.0, 1.0, 1.0], damping=[10.0, 10.0])
    kw.update(override)
    return kw


@pytest.mark.parametrize("override, error, fragments", [
    (dict(selection=[0.0, 1.0, 0.0]), DimensionError, ["selection", "(2,)", "(3,)"]),
    (dict(selection=[0.0, 0.5]), ConfigError, ["selection", "0.5", "{0, 1}"]),
    (dict(pose_error=[0.0]), DimensionError, ["pose_error", "(2,)", "(1,)"]),
    (dict(joint_velocity=np.zeros(4)), DimensionError, ["joint_velocity", "(3,)", "(4,)"]),
    (dict(position_gain=[1.0, 0.0, 1.0]), ConfigError, ["position_gain", "> 0", "[1.0, 0.0, 1.0]"]),
    (dict(position_gain=[1.0, 1.0]), DimensionError, ["position_gain", "(3,)", "(2,)"]),
    (dict(damping=[10.0, -1.0]), ConfigError, ["damping", "-1.0", "> 0"]),
    (dict(damping=np.array([[1.0, 2.0], [2.0, 1.0]])), ConfigError,
     ["damping", "positive definite", "smallest eigenvalue -1"]),
    (dict(damping=np.array([[1.0, 0.5], [0.0, 1.0]])), ConfigError, ["damping", "symmetric"]),
    (dict(velocity_feedback=[-0.1, 0.0]), ConfigError, ["velocity_feedback", ">= 0"]),
    (dict(null_space_vector=np.zeros(2)), DimensionError, ["null_space_vector", "(3,)"]),
])
def test_bad_law_inputs(override, error, fragments):
    with pytest.raises(error) as info:
        laws.modified_velocity_command(**_law_kwargs(**override))
    for fragment in fragments:
        assert fragment in str(info.value)


@pytest.mark.parametrize("call, error, fragments", [
    (lambda: laws.selection_matrix(["q"], ["x", "z"]), ConfigError,
     ["directions", "'q'", "rx", "z"]),
    (lambda: laws.selection_matrix(["y"], ["x", "z"]), ConfigError, ["['y']", "['x', 'z']"]),
    (lambda: laws.selection_matrix(["z"], ["x", "x"]), ConfigError, ["task_directions", "twice"]),
    (lambda: laws.direction_indices("z"), ConfigError, ["list of direction names"]),
    (lambda: laws.dynamically_consistent_inverse(J_HAND, np.eye(2)), DimensionError,
     ["M", "(3, 3)", "(2, 2)"]),
])
def test_bad_selection_inputs(call, error, fragments):
    with pytest.raises(error) as info:
        call()
    for fragment in fragments:
        assert fragment in str(info.value)


# --------------------------------------------------------------------------
# Damped inverse at a real singular posture of the YuMi arm

#: Elbow stretched: found by minimizing the smallest singular value of Drake's
#: TCP Jacobian from the home posture with j3 near its stretched angle; the lost
#: TCP motion is a translation along the shoulder-wrist line. Within all limits.
YUMI_ELBOW_SINGULAR_Q = np.array(
    [0.56222519, -0.45888048, -2.17033419, -1.33548037, 1.47016271, 0.28539899, 1.35021969])


def test_damped_pinv_bounded_near_real_yumi_singularity():
    from pydrake.multibody.tree import JacobianWrtVariable

    from hybrid_systems.config import PseudoInverseConfig
    from rigs import finalized_yumi_plant

    plant, _ = finalized_yumi_plant(0.001)
    ctx = plant.CreateDefaultContext()
    tcp = plant.GetFrameByName("tcp")

    def jacobian(q):
        plant.SetPositions(ctx, q)
        return plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, tcp, np.zeros(3),
                                                 plant.world_frame(), plant.world_frame())

    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    assert np.all(YUMI_ELBOW_SINGULAR_Q > lower) and np.all(YUMI_ELBOW_SINGULAR_Q < upper)
    sigma = np.linalg.svd(jacobian(YUMI_ELBOW_SINGULAR_Q), compute_uv=False)
    assert sigma[-1] < 1e-9 * sigma[0]
    cfg = PseudoInverseConfig()
    rng = np.random.default_rng(7)
    exact_norms = []
    for _ in range(20):
        dq = rng.standard_normal(7)
        J = jacobian(YUMI_ELBOW_SINGULAR_Q + 1e-3 * dq / np.linalg.norm(dq))
        result = pinv.damped_pinv_svd(J, cfg.damping, cfg.manipulability_threshold)
        assert np.all(np.isfinite(result.pinv))
        assert result.damping > 0.5 * cfg.damping  # deep inside the ramp
        assert np.linalg.norm(result.pinv, 2) <= 1.0 / (2.0 * result.damping) + 1e-9
        exact_norms.append(1.0 / np.linalg.svd(J, compute_uv=False)[-1])
        # The command for a 1 cm error stays bounded (||q'_r|| <= K_P ||A^+|| ||x_e||).
        q_r = laws.modified_velocity_command(
            jacobian=J, pose_error=np.r_[0, 0, 0, 0.01, 0, 0], force_measured=np.zeros(6),
            force_desired=np.zeros(6), joint_velocity=np.zeros(7), selection=np.zeros(6),
            position_gain=np.full(7, 8.0), damping=np.ones(6), pinv_damping=cfg.damping,
            manipulability_threshold=cfg.manipulability_threshold)
        assert np.linalg.norm(q_r) <= 8.0 * 0.01 / (2.0 * result.damping) + 1e-9
    # The undamped inverse would blow up there.
    assert max(exact_norms) > 1e3


# --------------------------------------------------------------------------
# The Cholesky route of the hot path (pinv._fast_factors)


def _yumi_jacobians(count, seed):
    from hybrid_systems.analysis.kinematics import tcp_jacobian
    from hybrid_systems.arm import YUMI_HOME_Q
    rng = np.random.default_rng(seed)
    q = np.asarray(YUMI_HOME_Q) + rng.uniform(-0.6, 0.6, (count, 7))
    return tcp_jacobian(q), rng


def test_cholesky_route_equals_the_svd_route_over_yumi_postures(monkeypatch):
    # To the route's error bound, cond(A A^T) eps <= 1e-10 relative (measured
    # here: about 2e-12 of the largest command entry).
    J_all, rng = _yumi_jacobians(60, seed=11)
    fast = pinv._fast_factors
    taken = 0
    for J in J_all:
        taken += isinstance(fast(J, 0.0, 0.0), pinv._CholeskyFactors)
        kwargs = dict(jacobian=J, pose_error=rng.normal(0, 1e-3, 6),
                      force_measured=rng.normal(0, 1, 6), force_desired=np.zeros(6),
                      joint_velocity=rng.normal(0, 0.1, 7), position_gain=np.full(7, 2.0),
                      damping=np.array([4, 4, 4, 40, 40, 160.0]),
                      velocity_feedback=np.full(6, 0.5))
        for selection in (np.zeros(6), np.eye(6)[5], np.eye(6)[3] + np.eye(6)[5]):
            for zeta in (None, rng.normal(0, 0.2, 7)):
                for law in (laws.modified_velocity_command, laws.classical_velocity_command):
                    args = dict(kwargs, selection=selection, null_space_vector=zeta)
                    if law is laws.classical_velocity_command:
                        args.pop("velocity_feedback")
                        args.pop("joint_velocity")
                    # The laws look the route up in their own module.
                    monkeypatch.setattr(laws, "_fast_factors", fast)
                    got = law(**args)
                    monkeypatch.setattr(laws, "_fast_factors", lambda A, d, t: pinv._svd_factors(A, d, t))
                    expected = law(**args)
                    np.testing.assert_allclose(got, expected, rtol=0,
                                               atol=1e-10 * np.abs(expected).max())
    assert taken >= 0.9 * len(J_all)  # the route the workspace uses (59 of 60 here)


def test_cholesky_route_falls_back_to_the_svd_when_damped_or_ill_conditioned():
    J_all, _ = _yumi_jacobians(1, seed=3)
    U, s, Vt = np.linalg.svd(J_all[0], full_matrices=False)
    near_singular = (U * np.array([s[0], s[1], s[2], s[3], s[4], 1e-5])) @ Vt
    # Damped (manipulability below the threshold): the SVD with lambda > 0.
    factors = pinv._fast_factors(near_singular, 0.05, 1e-2)
    assert isinstance(factors, tuple) and factors[5] > 0.0
    # Undamped but cond(J J^T) ~ (s_0 / 1e-5)^2 > 1 / _CHOLESKY_MIN_RCOND: the SVD.
    factors = pinv._fast_factors(near_singular, 0.0, 0.0)
    assert isinstance(factors, tuple)
    y = np.arange(6.0)
    np.testing.assert_allclose(pinv._pinv_apply(factors, y), np.linalg.pinv(near_singular) @ y,
                               rtol=1e-9)
    # One row: the closed form, never Cholesky.
    assert isinstance(pinv._fast_factors(J_all[0][:1], 0.0, 0.0), tuple)
