"""The decoupled hybrid force/motion controller: law (pure NumPy) and Drake system.

The modified scheme (Fig. 1, eqs. 12a, 12b) keeps the position part
``K_P (S_perp J)^+ x_e``, whose joint-space selection ``(S_perp J)^+ (S_perp J)``
is the symmetric projector the paper's free-motion stability argument rests
on, but sends the force correction through ``(S J)^+``, which also moves the
position-controlled rows (the coupling c of docs/full_loop_design.md). The
decoupled law keeps that position part and lets the force correction act
only in the null space of the position rows:

    q'_r = K_P J_p^+ x_e,p
         + (J_f N_p)^+ ( D^-1 (f_d - d(f_ext)) - P J q' )_f
         + (I - J^+ J) zeta
         [ + J_p^+ x'_d,p   with feed-forward ]

    J_p = S_perp J, J_f = S J (the position and force rows of J),
    N_p = I - J_p^+ J_p   (orthogonal projector onto ker J_p),

so ``J_p (J_f N_p)^+ = 0`` exactly: the force loop never moves the position
rows, and the closed loop is block-triangular (docs/decoupled_controller.md,
which also derives the poles, the free-motion identity with the modified
scheme and the behaviour near singularities of J_f N_p). With J of full row
rank and undamped inverses, ``(J_f N_p)^+`` equals the force columns of J^+
(the block pseudo-inverse), i.e. the classical scheme's ``J^+ S``.

Numerics (the spec an FMU reproduces, docs/decoupled_controller.md section 7):

- J_p^+ of the position part: exactly as the modified law
  (``laws.modified_velocity_command``: Cholesky route or damped SVD with the
  ``pseudo_inverse`` config);
- N_p from the UNDAMPED SVD of J_p: ``N_p = I - V_r V_r^T`` with V_r the right
  singular vectors of the r singular values above ``max(m_p, n) eps sigma_1``,
  so N_p is an exact orthogonal projector even where J_p^+ is damped;
- ``A = J_f N_p = J_f - (J_f V_r) V_r^T`` and its damped inverse from one SVD,
  ``A^+ = V diag(sigma / (sigma^2 + lambda^2)) U^T`` with the Nakamura-Hanafusa
  lambda of w = prod sigma (``force_pseudo_inverse`` config). Damping changes
  only the gains, not the range: ``J_p A^+ = 0`` still holds;
- the deadband is the continuous one of ``laws.apply_deadband`` on the force
  rows: ``d(f) = sign(f) max(|f| - w, 0)``.

With no force row the law IS the modified law (the same function is called);
with no position row N_p = I and it is again the modified law.
"""

import numpy as np

from pydrake.systems.framework import LeafSystem

from hybrid_systems.config import DecoupledHybridController
from hybrid_systems.control import laws
from hybrid_systems.control.pinv import (_EPS, _fast_factors, _pinv_apply, _split_rows,
                                         damped_pinv_svd)
from hybrid_systems.control.systems import TaskVelocityControllerBase
from hybrid_systems.control.switch_reference import _check_positive
from hybrid_systems.errors import ConfigError

__all__ = [
    "position_null_space_projector",
    "decoupled_force_inverse",
    "decoupled_velocity_command",
    "gain_weighted_position_command",
    "DecoupledForceMotionController",
]


def position_null_space_projector(J_position):
    """N_p = I - V_r V_r^T (n x n): the exact orthogonal projector onto ker J_p.

    V_r: right singular vectors of J_p (m_p x n) for the singular values above
    ``max(m_p, n) eps sigma_1`` (undamped, whatever the position part's
    damping). An empty J_p gives the identity.
    """
    J_position = np.asarray(J_position, dtype=float)
    n = J_position.shape[1]
    if J_position.shape[0] == 0:
        return np.eye(n)
    _, s, Vt = np.linalg.svd(J_position, full_matrices=False)
    if s.size == 0 or s[0] == 0.0:
        return np.eye(n)
    V = Vt[s > max(J_position.shape) * _EPS * s[0]]
    return np.eye(n) - V.T @ V


def decoupled_force_inverse(J_force, J_position, damping=0.0, manipulability_threshold=0.0):
    """(J_f N_p)^+ (n x m_f), damped below the threshold, and the PseudoInverse of A = J_f N_p.

    Returns (A^+, PseudoInverse of A). ``J_position @ A^+`` is zero to
    round-off for any damping (its columns lie in the row space of A, which
    is inside ker J_p).
    """
    J_force = np.asarray(J_force, dtype=float)
    A = J_force @ position_null_space_projector(J_position)
    result = damped_pinv_svd(A, damping, manipulability_threshold)
    return result.pinv, result


def gain_weighted_position_command(J_position, weights, cartesian_gain, pose_error,
                                   reference_velocity=None, pinv_damping=0.0,
                                   manipulability_threshold=0.0):
    """k_bar W^(1/2) (J_p W^(1/2))^+ x_e,p  [+ W^(1/2) (J_p W^(1/2))^+ x'_d,p], W = diag(weights).

    For J_p of full row rank and no damping it is ``W J_p^T (J_p W J_p^T)^-1`` applied to
    k_bar x_e, so ``J_p q'_r = k_bar x_e`` (docs/decoupled_controller.md section 8).
    """
    root = np.sqrt(np.asarray(weights, dtype=float))
    inverse = damped_pinv_svd(J_position * root, pinv_damping, manipulability_threshold).pinv
    target = float(cartesian_gain) * np.asarray(pose_error, dtype=float)
    if reference_velocity is not None:
        target = target + np.asarray(reference_velocity, dtype=float)
    return root * (inverse @ target)


def decoupled_velocity_command(*, jacobian, pose_error, force_measured, force_desired,
                               joint_velocity, selection, position_gain, damping,
                               velocity_feedback=None, null_space_vector=None,
                               reference_velocity=None, deadband=None, pinv_damping=0.0,
                               manipulability_threshold=0.0, force_pinv_damping=0.0,
                               force_manipulability_threshold=0.0, cartesian_gain=None,
                               validate=True):
    """The decoupled hybrid law (module docstring):

        q'_r = K_P (S_perp J)^+ x_e + (S J N_p)^+ (D^-1 (f_d - f_ext) - P J q')
             + (I - J^+ J) zeta       [ + (S_perp J)^+ x'_d with feed-forward ]

    Arguments as :func:`laws.modified_velocity_command`, plus
    ``force_pinv_damping`` and ``force_manipulability_threshold`` of the
    damped (J_f N_p)^+, and ``cartesian_gain``: None (the position part above)
    or k_bar of the gain-weighted position part
    ``k_bar K_P^(1/2) (S_perp J K_P^(1/2))^+ x_e`` (:func:`gain_weighted_position_command`).
    Returns q'_r (n,).
    """
    J = np.asarray(jacobian, dtype=float)
    if validate:
        laws._validate_law_inputs(J, pose_error, force_measured, force_desired, joint_velocity,
                                  selection, position_gain, damping, velocity_feedback,
                                  null_space_vector, reference_velocity, deadband)
    split = _split_rows(selection)
    if cartesian_gain is not None:
        return _weighted_command(J, split, pose_error, force_measured, force_desired,
                                 joint_velocity, position_gain, damping, velocity_feedback,
                                 null_space_vector, reference_velocity, deadband, pinv_damping,
                                 manipulability_threshold, force_pinv_damping,
                                 force_manipulability_threshold, cartesian_gain)
    if not (split.force_count and split.position_count):
        # N_p = I (no position row) or no force term: the modified law itself.
        return laws.modified_velocity_command(
            jacobian=J, pose_error=pose_error, force_measured=force_measured,
            force_desired=force_desired, joint_velocity=joint_velocity, selection=selection,
            position_gain=position_gain, damping=damping, velocity_feedback=velocity_feedback,
            null_space_vector=null_space_vector, reference_velocity=reference_velocity,
            deadband=deadband, pinv_damping=pinv_damping,
            manipulability_threshold=manipulability_threshold, validate=False)
    J_p, J_f = J[split.position_pick], J[split.force_pick]
    # Position part: the modified scheme's, computed the same way.
    factors = _fast_factors(J_p, pinv_damping, manipulability_threshold)
    q_r = np.asarray(position_gain) * _pinv_apply(
        factors, np.asarray(pose_error, dtype=float)[split.position_pick])
    if reference_velocity is not None:
        q_r = q_r + _pinv_apply(factors,
                                np.asarray(reference_velocity, dtype=float)[split.position_pick])
    # Force correction in ker J_p.
    f = np.asarray(force_measured, dtype=float)
    if deadband is not None:
        f = laws._deadband_rows(f, deadband, split.force)
    cart_velocity = laws._solve_damping(damping, np.asarray(force_desired, dtype=float) - f)
    if velocity_feedback is not None:
        cart_velocity = cart_velocity - laws._apply_matrix(
            velocity_feedback, J @ np.asarray(joint_velocity, dtype=float))
    force_inverse, _ = decoupled_force_inverse(J_f, J_p, force_pinv_damping,
                                               force_manipulability_threshold)
    q_r = q_r + force_inverse @ cart_velocity[split.force_pick]
    if null_space_vector is not None:
        zeta = np.asarray(null_space_vector, dtype=float)
        J_pinv = damped_pinv_svd(J, pinv_damping, manipulability_threshold).pinv
        q_r = q_r + (zeta - J_pinv @ (J @ zeta))
    return q_r


def _force_correction(J, split, force_measured, force_desired, joint_velocity, damping,
                      velocity_feedback, deadband, force_pinv_damping,
                      force_manipulability_threshold):
    """(J_f N_p)^+ (D^-1 (f_d - d(f)) - P J q')_f (n,)."""
    f = np.asarray(force_measured, dtype=float)
    if deadband is not None:
        f = laws._deadband_rows(f, deadband, split.force)
    cart_velocity = laws._solve_damping(damping, np.asarray(force_desired, dtype=float) - f)
    if velocity_feedback is not None:
        cart_velocity = cart_velocity - laws._apply_matrix(
            velocity_feedback, J @ np.asarray(joint_velocity, dtype=float))
    force_inverse, _ = decoupled_force_inverse(J[split.force_pick], J[split.position_pick],
                                               force_pinv_damping,
                                               force_manipulability_threshold)
    return force_inverse @ cart_velocity[split.force_pick]


def _weighted_command(J, split, pose_error, force_measured, force_desired, joint_velocity,
                      position_gain, damping, velocity_feedback, null_space_vector,
                      reference_velocity, deadband, pinv_damping, manipulability_threshold,
                      force_pinv_damping, force_manipulability_threshold, cartesian_gain):
    """The law with the gain-weighted position part (every selection, free motion too)."""
    n = J.shape[1]
    q_r = np.zeros(n)
    if split.position_count:
        pick = split.position_pick
        q_r = gain_weighted_position_command(
            J[pick], position_gain, cartesian_gain, np.asarray(pose_error, dtype=float)[pick],
            None if reference_velocity is None
            else np.asarray(reference_velocity, dtype=float)[pick],
            pinv_damping, manipulability_threshold)
    if split.force_count:
        q_r = q_r + _force_correction(J, split, force_measured, force_desired, joint_velocity,
                                      damping, velocity_feedback, deadband, force_pinv_damping,
                                      force_manipulability_threshold)
    if null_space_vector is not None:
        zeta = np.asarray(null_space_vector, dtype=float)
        J_pinv = damped_pinv_svd(J, pinv_damping, manipulability_threshold).pinv
        q_r = q_r + (zeta - J_pinv @ (J @ zeta))
    return q_r


class DecoupledForceMotionController(TaskVelocityControllerBase):
    """
    .. pydrake_system::

        name: DecoupledForceMotionController
        input_ports:
        - estimated_state
        - X_WT_desired
        - V_WT_desired
        - F_TCP_W_measured
        - selection
        - F_TCP_W_desired
        output_ports:
        - velocity_command

    The decoupled hybrid law (docs/decoupled_controller.md, eq. D1), sampled
    every ``period_s`` and held (zero-order hold, first sample at t = 0,
    initial command 0), on the ports of HybridForceMotionController::

        q'_r = K_P (S_perp J)^+ x_e + (S J N_p)^+ (D^-1 (f_d - f_ext) - P J q')
               + (I - J^+ J) zeta,        N_p = I - (S_perp J)^+ (S_perp J)

    (the paper's eq. 12b position part; the force part of eq. 12a confined to
    ker(S_perp J)). J, x_e, f (deadbanded), S and zeta as in
    HybridForceMotionController. Pure law: :func:`decoupled_velocity_command`.

    Preconditions: ``plant`` finalized; the arm's joints have one position per
    velocity; K_P defaults to T_VR^-1 / 4, which needs ``time_constants_s``.
    """

    def __init__(self, plant, config, *, model_instance=None, time_constants_s=None,
                 q_rest=None):
        LeafSystem.__init__(self)
        self._init_task(plant, config, model_instance, (DecoupledHybridController,))
        self._init_hybrid_gains(config, time_constants_s, velocity_feedback=True)
        force_pinv = config.force_pseudo_inverse
        _check_positive(force_pinv.damping, "controller.force_pseudo_inverse.damping",
                        allow_zero=True)
        _check_positive(force_pinv.manipulability_threshold,
                        "controller.force_pseudo_inverse.manipulability_threshold",
                        allow_zero=True)
        self._force_pinv_damping = float(force_pinv.damping)
        self._force_pinv_threshold = float(force_pinv.manipulability_threshold)
        self._cartesian_gain = None
        if config.position_inverse == "gain_weighted":
            k_bar = config.cartesian_position_gain_per_s
            if k_bar is None:
                k_bar = float(np.exp(np.mean(np.log(self._kp))))   # geometric mean of K_P
            _check_positive(k_bar, "controller.cartesian_position_gain_per_s")
            self._cartesian_gain = float(k_bar)
        elif config.position_inverse != "joint":
            raise ConfigError("unknown position inverse", field="controller.position_inverse",
                              value=config.position_inverse, allowed=["joint", "gain_weighted"])
        self._init_common(config, q_rest)
        if not np.any(self._deadband > 0):
            self._deadband = None
        self._declare_ports()

    def compute_command(self, q, v, X_WT_desired, V_WT_desired, F_measured, selection6,
                        F_desired):
        """q'_r from sampled inputs (the update's body; also usable outside a Diagram)."""
        J, x_e, selection, f, f_d, ff, zeta = self._task_sample(
            q, v, X_WT_desired, V_WT_desired, F_measured, selection6, F_desired)
        return decoupled_velocity_command(
            jacobian=J, pose_error=x_e, force_measured=f, force_desired=f_d, joint_velocity=v,
            selection=selection, position_gain=self._kp, damping=self._damping,
            velocity_feedback=self._velocity_feedback, null_space_vector=zeta,
            reference_velocity=ff, deadband=self._deadband, pinv_damping=self._pinv_damping,
            manipulability_threshold=self._pinv_threshold,
            force_pinv_damping=self._force_pinv_damping,
            force_manipulability_threshold=self._force_pinv_threshold,
            cartesian_gain=self._cartesian_gain, validate=False)

    def _update(self, context, discrete_state):
        command = self.compute_command(*self._inputs(context))
        discrete_state.get_mutable_vector(self._command_index).SetFromVector(command)
