"""Control laws of the velocity-based hybrid force/motion scheme (pure NumPy).

Everything here is a plain function of arrays: no Drake, no state. The Drake
systems in :mod:`hybrid_systems.control.systems` are thin wrappers around it.

Notation (Listmann, Hans, Wahrburg; "the paper")
------------------------------------------------
- ``J`` (m x n): rows of the spatial velocity Jacobian of the TCP, in Drake's
  spatial order ``[rx ry rz x y z]`` restricted to the task directions (in
  the order named), expressed in the world frame W (the only task frame).
- ``S`` (m x m): selection matrix, 1 = force-controlled, 0 = position-controlled
  (section 2.2); ``S_perp = I - S``. The laws take its diagonal, a 0/1
  vector ``selection``.
- ``x_e`` (m): Cartesian pose error ``[e_R; p_d - p]`` (see
  :func:`orientation_error`).
- ``f_ext``, ``f_d`` (m): measured and desired wrench, the wrench the TOOL EXERTS
  ON THE ENVIRONMENT, ``[torque; force]`` (docs/conventions.md).
- ``K_P`` (n, diagonal), ``D`` (m x m, positive definite), ``P`` (m x m, >= 0).

The pseudo-inverse numerics (one SVD per matrix, the Cholesky fast route and
its guard, the row splits of a selection) are in
:mod:`hybrid_systems.control.pinv`; its public names are re-exported here.
"""

import math

import numpy as np

from hybrid_systems.config import DIRECTION_NAMES
from hybrid_systems.control.pinv import (
    _as_matrix, _CholeskyFactors, _fast_factors, _pinv_apply, _row_space_projection_from_split,
    _split_rows, damped_pinv,
)
from hybrid_systems.errors import ConfigError, DimensionError

__all__ = [
    "ROTATIONAL_DIRECTIONS",
    "TRANSLATIONAL_DIRECTIONS",
    "direction_indices",
    "selection_matrix",
    "selection_complement",
    "null_space_projector",
    "classical_position_projection",
    "classical_force_projection",
    "dynamically_consistent_inverse",
    "rotation_vector",
    "orientation_error",
    "orientation_error_quaternion",
    "orientation_error_quaternion_scalars",
    "pose_error",
    "apply_deadband",
    "deadband_per_direction",
    "posture_zeta",
    "joint_limit_zeta",
    "clamp_null_space_vector",
    "modified_velocity_command",
    "classical_velocity_command",
    "validate_gain_vector",
    "validate_positive_definite",
    "validate_selection",
    "SwitchState",
    "contact_switch_transition",
]

ROTATIONAL_DIRECTIONS = DIRECTION_NAMES[:3]
TRANSLATIONAL_DIRECTIONS = DIRECTION_NAMES[3:]


# --------------------------------------------------------------------------
# Directions and selection matrices


def direction_indices(directions, *, parameter="directions", within=DIRECTION_NAMES):
    """Indices of ``directions`` in ``within`` (default: the 6 spatial directions).

    Raises ConfigError naming ``parameter`` for an unknown or repeated name,
    listing the valid ones.
    """
    if isinstance(directions, str):
        raise ConfigError("must be a list of direction names, not a string",
                          field=parameter, value=directions, allowed=list(within))
    names = list(directions)
    out = []
    for name in names:
        if name not in within:
            raise ConfigError(f"unknown direction {name!r}", field=parameter, value=names,
                              allowed=list(within))
        index = within.index(name)
        if index in out:
            raise ConfigError(f"direction {name!r} given twice", field=parameter, value=names,
                              allowed=list(within))
        out.append(index)
    return np.array(out, dtype=int)


def selection_matrix(directions, task_directions):
    """Selection matrix S (m x m) of the hybrid scheme (section 2.2).

    ``S = diag(s_1..s_m)`` with ``s_i = 1`` when task direction i is in
    ``directions`` (force-controlled) and 0 otherwise (position-controlled),
    the task rows in the order of ``task_directions``. ``S_perp = I - S``
    (:func:`selection_complement`) is the complementary projector.
    """
    task = direction_indices(task_directions, parameter="task_directions")
    chosen = direction_indices(directions, parameter="directions")
    missing = [DIRECTION_NAMES[i] for i in chosen if i not in task]
    if missing:
        raise ConfigError(f"force-controlled directions {missing} are not task directions",
                          field="directions", value=list(directions),
                          allowed=list(task_directions))
    return np.diag([1.0 if r in chosen else 0.0 for r in task])


def selection_complement(S):
    """S_perp = I - S (section 2.2)."""
    S = np.asarray(S, dtype=float)
    if S.ndim != 2 or S.shape[0] != S.shape[1]:
        raise DimensionError(f"S must be square; got shape {S.shape}")
    return np.eye(S.shape[0]) - S


# --------------------------------------------------------------------------
# Projections


def null_space_projector(J, J_pinv=None):
    """N = I - J^+ J (n x n), the projector onto ker(J) of eq. (3).

    For the exact Moore-Penrose J^+ it is symmetric and idempotent and
    ``J N = 0``; with a damped J^+ (near a singularity) it is only
    approximately so.
    """
    J = _as_matrix(J, "J")
    if J_pinv is None:
        J_pinv = damped_pinv(J)
    return np.eye(J.shape[1]) - J_pinv @ J


def classical_position_projection(J, selection_perp, J_pinv=None):
    """J^+ S_perp J (n x n), the joint-space selection of Craig and Raibert (section 2.2).

    Idempotent when J has full row rank (J J^+ = I), but not symmetric in
    general: this is the flaw the paper corrects (section 3, Fisher and
    Mujtaba).
    """
    J = _as_matrix(J, "J")
    if J_pinv is None:
        J_pinv = damped_pinv(J)
    return J_pinv @ (_diag_or_matrix(selection_perp, J.shape[0]) @ J)


def classical_force_projection(J, selection, J_pinv=None):
    """J^+ S (n x m), the classical mapping of the force-controller output (section 2.2)."""
    J = _as_matrix(J, "J")
    if J_pinv is None:
        J_pinv = damped_pinv(J)
    return J_pinv @ _diag_or_matrix(selection, J.shape[0])


def dynamically_consistent_inverse(J, M):
    """J^{T#} = (J M^-1 J^T)^-1 J M^-1 (m x n), eq. (5) (Khatib 1995).

    Computed with two linear solves, no explicit inverse:
    ``X = M^-1 J^T`` (solve M X = J^T), then ``J^{T#} = (J X)^-1 X^T``
    (solve (J X) Y = X^T; X^T = J M^-1 because M is symmetric).
    It satisfies ``J^{T#} J^T = I`` and ``J M^-1 (I - J^T J^{T#}) = 0``.
    """
    J = _as_matrix(J, "J")
    M = _as_matrix(M, "M")
    n = J.shape[1]
    if M.shape != (n, n):
        raise DimensionError(f"M must have shape ({n}, {n}) to match J {J.shape}; got {M.shape}")
    X = np.linalg.solve(M, J.T)
    return np.linalg.solve(J @ X, X.T)


# --------------------------------------------------------------------------
# Pose error


def rotation_vector(R):
    """Rotation vector theta * u (axis u, angle theta in [0, pi]) of a rotation matrix.

    Via the unit quaternion (Shepperd's branch choice for accuracy), then
    ``theta = 2 atan2(|v|, w)`` with w >= 0, which is accurate near 0 and pi
    (unlike arccos of the trace).
    """
    R = np.asarray(R, dtype=float)
    w, x, y, z = _quaternion_from_matrix(R)
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    vnorm = math.sqrt(x * x + y * y + z * z)
    if vnorm < 1e-300:
        return np.zeros(3)
    theta = 2.0 * math.atan2(vnorm, w)
    return np.array([x, y, z]) * (theta / vnorm)


def orientation_error(R_WT, R_WTd):
    """Orientation error e_R (3, in W): the rotation vector of R_WTd R_WT^T.

    e_R is the rotation, expressed in W, that carries the current tool
    orientation onto the desired one. To first order, with R_WTd = exp([dtheta]) R_WT
    and dtheta = J_w (q_d - q) (J_w the angular rows of the spatial Jacobian in W),

        e_R = J_w (q_d - q) + O(|q_d - q|^2),

    the same relation as the position part e_p = p_d - p = J_v (q_d - q) + O(.),
    so x_e = [e_R; e_p] is consistent with J's rows [w; v] (docs/controller.md).
    """
    R_WT = np.asarray(R_WT, dtype=float)
    R_WTd = np.asarray(R_WTd, dtype=float)
    if R_WT.shape != (3, 3) or R_WTd.shape != (3, 3):
        raise DimensionError(
            f"R_WT and R_WTd must have shape (3, 3); got {R_WT.shape} and {R_WTd.shape}")
    return rotation_vector(R_WTd @ R_WT.T)


def orientation_error_quaternion(q_WT, q_WTd):
    """:func:`orientation_error` from unit quaternions (w, x, y, z) of R_WT and R_WTd.

    The quaternion of R_WTd R_WT^T is q_d * conj(q); its rotation vector is
    ``2 atan2(|v|, w) v / |v|`` with the sign chosen so that w >= 0 (the
    shorter of the two equivalent rotations). Scalar arithmetic only: this is
    the form the controller uses in its update. Inputs need not be normalized.
    """
    return np.array(orientation_error_quaternion_scalars(q_WT, q_WTd))


def orientation_error_quaternion_scalars(q_WT, q_WTd):
    """:func:`orientation_error_quaternion` as a tuple of 3 floats (the hot path)."""
    w1, x1, y1, z1 = q_WT.tolist() if isinstance(q_WT, np.ndarray) else map(float, q_WT)
    w2, x2, y2, z2 = q_WTd.tolist() if isinstance(q_WTd, np.ndarray) else map(float, q_WTd)
    n1 = math.sqrt(w1 * w1 + x1 * x1 + y1 * y1 + z1 * z1)
    n2 = math.sqrt(w2 * w2 + x2 * x2 + y2 * y2 + z2 * z2)
    if not (n1 > 1e-12 and n2 > 1e-12):
        raise DimensionError(f"quaternions must be non-zero; got {list(q_WT)} and {list(q_WTd)}")
    # q_d * conj(q)
    w = w2 * w1 + x2 * x1 + y2 * y1 + z2 * z1
    x = -w2 * x1 + x2 * w1 - y2 * z1 + z2 * y1
    y = -w2 * y1 + x2 * z1 + y2 * w1 - z2 * x1
    z = -w2 * z1 - x2 * y1 + y2 * x1 + z2 * w1
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    vnorm = math.sqrt(x * x + y * y + z * z)
    if vnorm < 1e-300:
        return (0.0, 0.0, 0.0)
    scale = 2.0 * math.atan2(vnorm, w) / vnorm
    return (x * scale, y * scale, z * scale)


def pose_error(R_WT, p_WT, R_WTd, p_WTd):
    """Spatial pose error x_e = [e_R; p_WTd - p_WT] (6, in W, Drake order)."""
    out = np.empty(6)
    out[:3] = orientation_error(R_WT, R_WTd)
    out[3:] = np.asarray(p_WTd, dtype=float) - np.asarray(p_WT, dtype=float)
    return out


# --------------------------------------------------------------------------
# Deadband and null-space vectors


def deadband_per_direction(task_directions, force_deadband_N, torque_deadband_N_m):
    """Deadband width per task row: N for x, y, z; N m for rx, ry, rz."""
    rows = direction_indices(task_directions, parameter="task_directions")
    if force_deadband_N < 0 or torque_deadband_N_m < 0:
        raise ConfigError("deadbands must be >= 0", field="force_deadband_N/torque_deadband_N_m",
                          value=(force_deadband_N, torque_deadband_N_m), allowed=">= 0")
    return np.where(rows >= 3, float(force_deadband_N), float(torque_deadband_N_m))


def apply_deadband(f, width, selection=None):
    """Continuous deadband: d(f) = sign(f) max(|f| - width, 0).

    Applied only where ``selection`` is 1 (force-controlled rows) when given;
    other rows pass unchanged (they do not enter the force law anyway). With
    f_d != 0 the regulated force settles at |f| = |f_d| + width.
    """
    f = np.asarray(f, dtype=float)
    shrunk = np.sign(f) * np.maximum(np.abs(f) - width, 0.0)
    if selection is None:
        return shrunk
    return np.where(np.asarray(selection) > 0.5, shrunk, f)


def posture_zeta(q, q_rest, gain_per_s):
    """Null-space vector toward a rest posture: zeta = k (q_rest - q), rad/s."""
    q = np.asarray(q, dtype=float)
    q_rest = np.asarray(q_rest, dtype=float)
    if q_rest.shape != q.shape:
        raise DimensionError(f"q_rest must have shape {q.shape}; got {q_rest.shape}")
    return gain_per_s * (q_rest - q)


def joint_limit_zeta(q, lower, upper, margin_rad, gain_per_s):
    """Null-space vector that pushes joints out of a margin at their limits, rad/s.

        zeta_i = k (lower_i + margin - q_i)   if q_i < lower_i + margin,
                 k (upper_i - margin - q_i)   if q_i > upper_i - margin,
                 0                            otherwise,

    continuous in q and zero in the free range. An infinite limit never acts.
    """
    q = np.asarray(q, dtype=float)
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    low_edge = lower + margin_rad
    high_edge = upper - margin_rad
    zeta = np.zeros_like(q)
    below = q < low_edge
    above = q > high_edge
    zeta[below] = gain_per_s * (low_edge[below] - q[below])
    zeta[above] = gain_per_s * (high_edge[above] - q[above])
    return zeta


def clamp_null_space_vector(zeta, joint_velocity):
    """Scale zeta so that ||zeta|| <= ||q'|| (the condition after eq. 26).

    Keeps the force-controlled arm output strictly passive; note that it also
    silences the null-space task when the arm is at rest.
    """
    zeta = np.asarray(zeta, dtype=float)
    limit = float(np.linalg.norm(joint_velocity))
    size = float(np.linalg.norm(zeta))
    if size <= limit or size == 0.0:
        return zeta
    return zeta * (limit / size)


# --------------------------------------------------------------------------
# The two velocity laws (Fig. 1)


def modified_velocity_command(*, jacobian, pose_error, force_measured, force_desired,
                              joint_velocity, selection, position_gain, damping,
                              velocity_feedback=None, null_space_vector=None,
                              reference_velocity=None, deadband=None,
                              pinv_damping=0.0, manipulability_threshold=0.0,
                              validate=True):
    """The paper's modified hybrid law (Fig. 1, eqs. 12a, 12b):

        q'_r = K_P (S_perp J)^+ x_e
             + (S J)^+ ( D^-1 (f_d - f_ext) - P J q' )
             + (I - J^+ J) zeta
             [ + (S_perp J)^+ x'_d   with feed-forward ]

    Parameters
    ----------
    jacobian : (m, n) J, task rows of W.
    pose_error : (m,) x_e.
    force_measured, force_desired : (m,) f_ext and f_d (tool on environment).
    joint_velocity : (n,) q'.
    selection : (m,) diagonal of S (0/1).
    position_gain : (n,) diagonal of K_P, 1/s, > 0.
    damping : (m,) diagonal of D or (m, m) symmetric positive definite D.
    velocity_feedback : (m,) diagonal or (m, m) P (>= 0); None: 0.
    null_space_vector : (n,) zeta; None: 0 (then J^+ is not computed).
    reference_velocity : (m,) x'_d fed forward in the position rows; None: off.
    deadband : (m,) deadband width on f_ext in force-controlled rows; None: off.
    pinv_damping, manipulability_threshold : of every pseudo-inverse.

    Returns q'_r (n,).
    """
    J = np.asarray(jacobian, dtype=float)
    if validate:
        _validate_law_inputs(J, pose_error, force_measured, force_desired, joint_velocity,
                             selection, position_gain, damping, velocity_feedback,
                             null_space_vector, reference_velocity, deadband)
    split = _split_rows(selection)
    q_r = None
    full_factors = position_factors = None
    if split.position_count:
        # Position part: (S_perp J)^+ from the SVD of the position rows only.
        pick = split.position_pick
        factors = position_factors = _fast_factors(J[pick], pinv_damping,
                                                   manipulability_threshold)
        if not split.force_count:
            full_factors = factors
        q_r = np.asarray(position_gain) * _pinv_apply(
            factors, np.asarray(pose_error, dtype=float)[pick])
        if reference_velocity is not None:
            # + (S_perp J)^+ x'_d
            q_r += _pinv_apply(factors, np.asarray(reference_velocity, dtype=float)[pick])
    if split.force_count:
        pick = split.force_pick
        f = np.asarray(force_measured, dtype=float)
        if deadband is not None:
            f = _deadband_rows(f, deadband, split.force)
        cart_velocity = _solve_damping(damping, np.asarray(force_desired, dtype=float) - f)
        if velocity_feedback is not None:
            cart_velocity = cart_velocity - _apply_matrix(
                velocity_feedback, J @ np.asarray(joint_velocity, dtype=float))
        factors = _fast_factors(J[pick], pinv_damping, manipulability_threshold)
        if not split.position_count:
            full_factors = factors
        term = _pinv_apply(factors, cart_velocity[pick])
        q_r = term if q_r is None else q_r + term
    if null_space_vector is not None:
        zeta = np.asarray(null_space_vector, dtype=float)
        q_r += zeta - _row_space_part(J, split, zeta, full_factors, position_factors,
                                      pinv_damping, manipulability_threshold)
    return q_r


def _row_space_part(J, split, zeta, full_factors, position_factors, pinv_damping,
                    manipulability_threshold):
    """J^+ J zeta, the part of zeta that the null-space term (I - J^+ J) zeta removes.

    ``full_factors`` are J's own when one kind of row fills J (they are then reused);
    None for a mixed selection: then from a factorization of the whole J (Cholesky when
    it is exact and safe), else from the position rows' SVD and the force rows, else
    from J's SVD.
    """
    if full_factors is not None:
        return _pinv_apply(full_factors, J @ zeta)
    full_factors = _fast_factors(J, pinv_damping, manipulability_threshold)
    projected = None
    if type(full_factors) is not _CholeskyFactors and \
            type(position_factors) is not _CholeskyFactors:
        projected = _row_space_projection_from_split(
            J, split, position_factors, zeta, pinv_damping, manipulability_threshold)
    if projected is None:
        projected = _pinv_apply(full_factors, J @ zeta)
    return projected



def classical_velocity_command(*, jacobian, pose_error, force_measured, force_desired,
                               selection, position_gain, damping, null_space_vector=None,
                               reference_velocity=None, deadband=None,
                               pinv_damping=0.0, manipulability_threshold=0.0,
                               validate=True):
    """The classical velocity-based hybrid law (section 2.2, Craig and Raibert):

        q'_r = K_P J^+ S_perp J q_e + J^+ S D^-1 (f_d - f_ext) + (I - J^+ J) zeta,

    with the Cartesian error x_e taken for J q_e, i.e.
    ``q'_r = K_P J^+ S_perp x_e + J^+ S D^-1 (f_d - f_ext) + (I - J^+ J) zeta``
    (plus ``J^+ S_perp x'_d`` with feed-forward). One factorization of J serves all
    three terms. Arguments as in :func:`modified_velocity_command` (no
    joint velocity: the classical law has no velocity feedback).
    """
    J = np.asarray(jacobian, dtype=float)
    if validate:
        _validate_law_inputs(J, pose_error, force_measured, force_desired, None, selection, position_gain, damping, None,
                             null_space_vector, reference_velocity, deadband)
    split = _split_rows(selection)
    force_rows, position_rows = split.force, split.position
    factors = _fast_factors(J, pinv_damping, manipulability_threshold)
    cart = np.asarray(pose_error, dtype=float).copy()
    cart[force_rows] = 0.0
    if reference_velocity is not None:
        ff = np.asarray(reference_velocity, dtype=float).copy()
        ff[force_rows] = 0.0
        q_r = np.asarray(position_gain) * _pinv_apply(factors, cart) + _pinv_apply(factors, ff)
    else:
        q_r = np.asarray(position_gain) * _pinv_apply(factors, cart)
    if force_rows.size:
        f = np.asarray(force_measured, dtype=float)
        if deadband is not None:
            f = _deadband_rows(f, deadband, force_rows)
        # J^+ S D^-1 f_e: D^-1 first, then the selection.
        cart_velocity = _solve_damping(damping, np.asarray(force_desired, dtype=float) - f)
        cart_velocity[position_rows] = 0.0
        q_r += _pinv_apply(factors, cart_velocity)
    if null_space_vector is not None:
        zeta = np.asarray(null_space_vector, dtype=float)
        q_r += zeta - _pinv_apply(factors, J @ zeta)
    return q_r


# --------------------------------------------------------------------------
# Contact switch logic (pure)


class SwitchState:
    """Latched state of the contact switch, per spatial direction (6 each).

    ``force_mode[i]``: 1 force-controlled, 0 position-controlled.
    ``lost_since[i]``: time since which contact has been lost (NaN: in contact
    or not force-controlled). ``switch_time``: first switch to force control
    (NaN before).
    """

    __slots__ = ("force_mode", "lost_since", "switch_time")

    def __init__(self, force_mode, lost_since, switch_time):
        self.force_mode = force_mode
        self.lost_since = lost_since
        self.switch_time = switch_time


def contact_switch_transition(state, force_abs, time_s, *, switched, threshold, release,
                              return_after_s):
    """One step of the contact switch state machine; returns the new SwitchState.

    Per switched direction i (``switched`` a 0/1 mask over the 6 directions):

    - position -> force when ``|f_i| > threshold_i``;
    - in force control, contact counts as lost while ``|f_i| < release_i``
      (``release <= threshold``: hysteresis); after ``return_after_s`` of
      continuous loss (None: never) the direction returns to position control.

    ``switch_time`` is set at the first position -> force transition.
    ``force_abs``, ``threshold``, ``release`` and ``switched`` may be tuples of
    Python floats / bools (used as they are, not converted).

    Scalar arithmetic over the directions (6 entries: NumPy's per-call
    overhead would dominate); returns new arrays, the inputs are not modified.
    """
    mode = _float_list(state.force_mode)
    lost = _float_list(state.lost_since)
    force_abs = _read_floats(force_abs)
    threshold = _read_floats(threshold)
    release = _read_floats(release)
    switched = (switched if type(switched) is tuple
                else [bool(s) for s in np.asarray(switched).tolist()])
    switch_time = state.switch_time
    time_s = float(time_s)
    for i, value in enumerate(force_abs):
        if switched[i] and value > threshold[i] and mode[i] < 0.5:
            mode[i] = 1.0
            if math.isnan(switch_time):
                switch_time = time_s
        if not mode[i] > 0.5:
            continue
        if not value < release[i]:
            # Contact regained (or never lost): clear the timer.
            lost[i] = math.nan
        elif return_after_s is not None:
            if math.isnan(lost[i]):
                lost[i] = time_s
            if time_s - lost[i] >= return_after_s:
                mode[i] = 0.0
                lost[i] = math.nan
    return SwitchState(np.array(mode), np.array(lost), switch_time)


def _float_list(values):
    return values.tolist() if isinstance(values, np.ndarray) else [float(v) for v in values]


def _read_floats(values):
    # Values only read: a tuple (of Python floats, as the contact switch keeps its
    # constants) is used as it is.
    return values if type(values) is tuple else _float_list(values)


# --------------------------------------------------------------------------
# Validation helpers


def validate_gain_vector(value, *, name, size, strictly_positive=True):
    """Checks a diagonal gain: shape (size,), finite, > 0 (or >= 0). Returns it as floats."""
    arr = np.asarray(value, dtype=float)
    if arr.shape != (size,):
        raise DimensionError(f"{name} must have shape ({size},); got {arr.shape} ({value!r})")
    if not np.all(np.isfinite(arr)):
        raise ConfigError("must be finite", field=name, value=arr.tolist())
    bad = arr <= 0 if strictly_positive else arr < 0
    if bad.any():
        raise ConfigError(f"entries {np.flatnonzero(bad).tolist()} out of range",
                          field=name, value=arr.tolist(),
                          allowed="> 0" if strictly_positive else ">= 0")
    return arr


def validate_positive_definite(value, *, name, size):
    """Checks D: a (size,) vector of positive entries or a (size, size) SPD matrix."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 1:
        return validate_gain_vector(arr, name=name, size=size)
    if arr.shape != (size, size):
        raise DimensionError(f"{name} must have shape ({size},) or ({size}, {size}); got {arr.shape}")
    if not np.allclose(arr, arr.T, rtol=1e-12, atol=1e-12):
        raise ConfigError("must be symmetric positive definite; it is not symmetric",
                          field=name, value=arr.tolist(), allowed="symmetric positive definite")
    try:
        np.linalg.cholesky(arr)
    except np.linalg.LinAlgError:
        eig = np.linalg.eigvalsh(arr)
        raise ConfigError(f"must be positive definite; smallest eigenvalue {eig[0]:.6g}",
                          field=name, value=arr.tolist(),
                          allowed="symmetric positive definite") from None
    return arr


def validate_selection(selection, *, size, name="selection"):
    """Checks a selection diagonal: shape (size,), entries 0 or 1 (within 1e-9)."""
    arr = np.asarray(selection, dtype=float)
    if arr.shape != (size,):
        raise DimensionError(f"{name} must have shape ({size},) (one per task row); got {arr.shape}")
    if not np.all((np.abs(arr) < 1e-9) | (np.abs(arr - 1.0) < 1e-9)):
        raise ConfigError("entries must be 0 (position) or 1 (force)", field=name,
                          value=arr.tolist(), allowed="{0, 1}")
    return arr


# --------------------------------------------------------------------------
# Internals


def _diag_or_matrix(value, m):
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 1:
        if arr.shape != (m,):
            raise DimensionError(f"selection must have shape ({m},); got {arr.shape}")
        return np.diag(arr)
    if arr.shape != (m, m):
        raise DimensionError(f"selection matrix must have shape ({m}, {m}); got {arr.shape}")
    return arr


def _solve_damping(damping, force_error):
    """D^-1 f_e; a diagonal D divides, a full D is solved (never inverted)."""
    d = np.asarray(damping)
    if d.ndim == 1:
        return force_error / d
    return np.linalg.solve(d, force_error)


def _apply_matrix(value, vector):
    v = np.asarray(value)
    return v * vector if v.ndim == 1 else v @ vector



def _deadband_rows(f, width, rows):
    """f with the continuous deadband of :func:`apply_deadband` applied to ``rows``."""
    # On Python floats (the same values; NumPy's element access cost more than the
    # arithmetic).
    out = f.tolist()
    widths = np.asarray(width, dtype=float).tolist()
    for i in (rows.tolist() if isinstance(rows, np.ndarray) else rows):
        value, w = out[i], widths[i]
        out[i] = value - w if value > w else (value + w if value < -w else 0.0)
    return np.array(out)


def _validate_law_inputs(J, pose_error, force_measured, force_desired, joint_velocity,
                         selection, position_gain, damping, velocity_feedback,
                         null_space_vector, reference_velocity, deadband):
    if J.ndim != 2:
        raise DimensionError(f"jacobian must be a matrix (m, n); got shape {J.shape}")
    m, n = J.shape
    if m == 0 or m > 6:
        raise DimensionError(f"jacobian must have 1..6 task rows; got shape {J.shape}")
    for name, value, size in (("pose_error", pose_error, m), ("force_measured", force_measured, m),
                              ("force_desired", force_desired, m),
                              ("joint_velocity", joint_velocity, n)):
        if value is None and name == "joint_velocity":
            continue  # the classical law takes none
        arr = np.asarray(value, dtype=float)
        if arr.shape != (size,):
            raise DimensionError(f"{name} must have shape ({size},) to match jacobian {J.shape}; "
                                 f"got {arr.shape}")
    validate_selection(selection, size=m)
    validate_gain_vector(position_gain, name="position_gain", size=n)
    validate_positive_definite(damping, name="damping", size=m)
    if velocity_feedback is not None:
        vf = np.asarray(velocity_feedback, dtype=float)
        if vf.ndim == 1:
            validate_gain_vector(vf, name="velocity_feedback", size=m, strictly_positive=False)
        elif vf.shape != (m, m):
            raise DimensionError(f"velocity_feedback must have shape ({m},) or ({m}, {m}); "
                                 f"got {vf.shape}")
    if null_space_vector is not None and np.asarray(null_space_vector).shape != (n,):
        raise DimensionError(f"null_space_vector must have shape ({n},); "
                             f"got {np.asarray(null_space_vector).shape}")
    if reference_velocity is not None and np.asarray(reference_velocity).shape != (m,):
        raise DimensionError(f"reference_velocity must have shape ({m},); "
                             f"got {np.asarray(reference_velocity).shape}")
    if deadband is not None:
        validate_gain_vector(deadband, name="deadband", size=m, strictly_positive=False)


def _quaternion_from_matrix(R):
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method)."""
    trace = R[0, 0] + R[1, 1] + R[2, 2]
    diag = (R[0, 0], R[1, 1], R[2, 2])
    if trace >= max(diag):
        w4 = 2.0 * math.sqrt(max(1.0 + trace, 0.0))
        return (0.25 * w4, (R[2, 1] - R[1, 2]) / w4, (R[0, 2] - R[2, 0]) / w4,
                (R[1, 0] - R[0, 1]) / w4)
    if diag[0] >= diag[1] and diag[0] >= diag[2]:
        x4 = 2.0 * math.sqrt(max(1.0 + R[0, 0] - R[1, 1] - R[2, 2], 0.0))
        return ((R[2, 1] - R[1, 2]) / x4, 0.25 * x4, (R[0, 1] + R[1, 0]) / x4,
                (R[0, 2] + R[2, 0]) / x4)
    if diag[1] >= diag[2]:
        y4 = 2.0 * math.sqrt(max(1.0 - R[0, 0] + R[1, 1] - R[2, 2], 0.0))
        return ((R[0, 2] - R[2, 0]) / y4, (R[0, 1] + R[1, 0]) / y4, 0.25 * y4,
                (R[1, 2] + R[2, 1]) / y4)
    z4 = 2.0 * math.sqrt(max(1.0 - R[0, 0] - R[1, 1] + R[2, 2], 0.0))
    return ((R[1, 0] - R[0, 1]) / z4, (R[0, 2] + R[2, 0]) / z4, (R[1, 2] + R[2, 1]) / z4,
            0.25 * z4)
