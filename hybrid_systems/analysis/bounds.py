"""The paper's stability bounds: alpha_1 of eq. (19), the Lyapunov check of (14)-(17), alpha_2 of (25).

Free motion (eqs. 13-19). With V_p = 1/2 x^T P x, x = [e; e'],

    P = [[a K^-1, a K^-1 T], [a K^-1 T, K^-1 T]]                       (14)

and the error dynamics T e'' + e' + K G e = 0 (K = K_P, T = T_VR, G of eq. 8
or 13), the derivative along solutions is V_p' = -x^T Gamma_Vdot x with

    Gamma_Vdot = [[a sym(G), G^T / 2], [G / 2, K^-1 (I - a T)]]       (17)

(the paper writes (17) without the minus sign and asks for Gamma_Vdot >= 0,
which is the same condition). P > 0 iff a < 1 / T_i for every joint (16);
for a symmetric projector G, Gamma_Vdot >= 0 iff
a^2 K^-1 T - a K^-1 + G / 4 <= 0, and with G <= I this holds at every
posture when, joint by joint, T_i a^2 - a + K_i / 4 <= 0, i.e. (19)

    (1 - sqrt(1 - K_i T_i)) / (2 T_i) <= a <= (1 + sqrt(1 - K_i T_i)) / (2 T_i),

which needs Sigma = I - K_P T_VR >= 0.

Contact (eqs. 21-25): alpha_2 = 1 / sup_q sigma_max(J^# D^-1 J^{T#}) with the
dynamically consistent inverses J^{T#} = (J M^-1 J^T)^-1 J M^-1 (eq. 5) and
J^# = M^-1 J^T (J M^-1 J^T)^-1 = (J^{T#})^T, a right inverse (J J^# = I).
"""

from dataclasses import dataclass, field
import functools

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from hybrid_systems.analysis.linearization import _check_stack, _diag_vector, joint_space_selection
from hybrid_systems.errors import DimensionError
from hybrid_systems.arm import add_yumi_right_arm

__all__ = [
    "Alpha1Range",
    "alpha_1_range",
    "lyapunov_matrix",
    "lyapunov_derivative_matrix",
    "lyapunov_check",
    "yumi_mass_matrix",
    "dynamically_consistent_inverses",
    "Alpha2Result",
    "alpha_2_bound",
    "GainCheck",
    "check_gains",
]


@dataclass(frozen=True)
class Alpha1Range:
    """The interval of eq. (19) intersected over joints; empty with a reason."""

    lo: float
    hi: float
    empty: bool
    reason: str = ""
    # Per-joint bounds, 1/s.
    joint_lo: tuple = ()
    joint_hi: tuple = ()

    def contains(self, alpha_1):
        return (not self.empty) and self.lo <= alpha_1 <= self.hi

    def to_list(self):
        """[lo, hi], or [] when empty (the JSON form of ``alpha_1_range``)."""
        return [] if self.empty else [self.lo, self.hi]


def alpha_1_range(position_gain_per_s, time_constants_s):
    """Eq. (19): alpha_1 in [max_i lo_i, min_i hi_i], lo/hi_i = (1 -/+ sqrt(1 - K_i T_i)) / (2 T_i).

    Empty when some Sigma_i = 1 - K_i T_i < 0 (the quadratic (18) has no real
    root for that joint) or when the joint intervals do not overlap.
    """
    k = np.atleast_1d(np.asarray(position_gain_per_s, dtype=float))
    t = np.atleast_1d(np.asarray(time_constants_s, dtype=float))
    if k.shape != t.shape:
        raise DimensionError(f"position_gain_per_s {k.shape} and time_constants_s {t.shape} "
                             "must have the same shape")
    _diag_vector(k, k.size, "position_gain_per_s")
    _diag_vector(t, t.size, "time_constants_s")
    sigma = 1.0 - k * t
    if np.any(sigma < 0):
        bad = [int(i) for i in np.flatnonzero(sigma < 0)]
        return Alpha1Range(np.nan, np.nan, True,
                           f"Sigma = I - K_P T_VR is not positive semidefinite: 1 - K_i T_i < 0 "
                           f"for joints {bad} (values {sigma[bad].round(6).tolist()})")
    root = np.sqrt(sigma)
    lo_i = (1.0 - root) / (2.0 * t)
    hi_i = (1.0 + root) / (2.0 * t)
    lo, hi = float(lo_i.max()), float(hi_i.min())
    if lo > hi:
        return Alpha1Range(lo, hi, True,
                           f"the joint intervals do not overlap: max lower bound {lo:.6g} "
                           f"(joint {int(lo_i.argmax())}) > min upper bound {hi:.6g} "
                           f"(joint {int(hi_i.argmin())})", tuple(lo_i), tuple(hi_i))
    return Alpha1Range(lo, hi, False, "", tuple(lo_i), tuple(hi_i))


def lyapunov_matrix(alpha_1, position_gain_per_s, time_constants_s):
    """P of eq. (14), V_p = 1/2 x^T P x, shape (2n, 2n)."""
    k = np.atleast_1d(np.asarray(position_gain_per_s, dtype=float))
    t = np.atleast_1d(np.asarray(time_constants_s, dtype=float))
    kinv = np.diag(1.0 / k)
    kt = np.diag(t / k)
    return np.block([[alpha_1 * kinv, alpha_1 * kt], [alpha_1 * kt, kt]])


def lyapunov_derivative_matrix(G, alpha_1, position_gain_per_s, time_constants_s):
    """Gamma_Vdot of eq. (17) for joint-space selections G (..., n, n); V_p' = -x^T Gamma_Vdot x."""
    G = np.asarray(G, dtype=float)
    k = np.atleast_1d(np.asarray(position_gain_per_s, dtype=float))
    t = np.atleast_1d(np.asarray(time_constants_s, dtype=float))
    n = k.size
    Gt = np.swapaxes(G, -1, -2)
    out = np.zeros(G.shape[:-2] + (2 * n, 2 * n))
    out[..., :n, :n] = alpha_1 * 0.5 * (G + Gt)
    out[..., :n, n:] = 0.5 * Gt
    out[..., n:, :n] = 0.5 * G
    out[..., n:, n:] = np.diag((1.0 - alpha_1 * t) / k)
    return out


def lyapunov_check(J, selection, position_gain_per_s, time_constants_s, alpha_1, *,
                   variant="modified", tolerance=1e-10):
    """Second method for (18)/(19): P > 0 and Gamma_Vdot >= 0 by eigenvalues at sampled postures.

    Returns a dict: ``positive_definite`` (bool), ``min_eig_P``,
    ``derivative_negative_semidefinite`` (bool, at every posture),
    ``min_eig_Gamma_Vdot`` (over postures), ``worst_posture_index``.
    """
    J, m, n = _check_stack(J)
    P = lyapunov_matrix(alpha_1, position_gain_per_s, time_constants_s)
    min_p = float(np.linalg.eigvalsh(P).min())
    G = joint_space_selection(J, selection, variant)
    gamma = lyapunov_derivative_matrix(G, alpha_1, position_gain_per_s, time_constants_s)
    mins = np.linalg.eigvalsh(gamma)[..., 0]
    flat = np.atleast_1d(mins)
    return {
        "positive_definite": bool(min_p > tolerance),
        "min_eig_P": min_p,
        "derivative_negative_semidefinite": bool(flat.min() >= -tolerance),
        "min_eig_Gamma_Vdot": float(flat.min()),
        "worst_posture_index": int(flat.argmin()),
    }


@functools.lru_cache(maxsize=1)
def _yumi_plant():
    plant = MultibodyPlant(0.0)
    add_yumi_right_arm(plant)
    plant.Finalize()
    return plant, plant.CreateDefaultContext()


def yumi_mass_matrix(q):
    """M(q) of the YuMi right arm from the Drake plant (reflected rotor inertia included).

    q of shape (..., 7); returns (..., 7, 7). The plant and its context are
    built once and cached (scratch, not state).
    """
    plant, context = _yumi_plant()
    q = np.asarray(q, dtype=float)
    if q.shape[-1] != plant.num_positions():
        raise DimensionError(f"q must have shape (..., {plant.num_positions()}); got {q.shape}")
    flat = q.reshape(-1, q.shape[-1])
    out = np.empty((flat.shape[0], flat.shape[1], flat.shape[1]))
    for i, qi in enumerate(flat):
        plant.SetPositions(context, qi)
        out[i] = plant.CalcMassMatrix(context)
    return out.reshape(q.shape + (q.shape[-1],))


def dynamically_consistent_inverses(J, M):
    """(J^{T#}, J^#): eq. (5) and its transpose, for stacks J (..., m, n), M (..., n, n)."""
    J, m, n = _check_stack(J)
    M = np.asarray(M, dtype=float)
    if M.shape[-2:] != (n, n):
        raise DimensionError(f"M must have shape (..., {n}, {n}); got {M.shape}")
    Minv_Jt = np.linalg.solve(M, np.swapaxes(J, -1, -2))          # M^-1 J^T, (..., n, m)
    Lambda_inv = J @ Minv_Jt                                       # J M^-1 J^T
    J_sharp = np.swapaxes(np.linalg.solve(Lambda_inv, np.swapaxes(Minv_Jt, -1, -2)), -1, -2)
    return np.swapaxes(J_sharp, -1, -2), J_sharp


@dataclass(frozen=True)
class Alpha2Result:
    """alpha_2 of eq. (25) and where the supremum is attained."""

    alpha_2: float
    sup_sigma_max: float
    worst_posture_rad: tuple
    # 1 / sup ||(S J)^+ D^-1 J^{T#}||_2, the tighter value for the selection in use
    # (the left side of eq. 24); None when no selection was given.
    alpha_2_selected: float = None
    postures: int = 0


def alpha_2_bound(J, M, damping, postures=None, *, selection=None):
    """Eq. (25): alpha_2 = 1 / sup_q sigma_max(J^# D^-1 J^{T#}) over the sampled postures.

    Parameters
    ----------
    J : (N, m, n) task Jacobians; M : (N, n, n) mass matrices at the same postures.
    damping : (m,) diagonal of D in the units of the task rows (N s/m, N m s/rad).
    postures : (N, n), optional, to report the worst posture.
    selection : (m,), optional diagonal of S for ``alpha_2_selected``.
    """
    J, m, n = _check_stack(J)
    d = _diag_vector(damping, m, "damping")
    J = J.reshape((-1, m, n))
    M = np.asarray(M, dtype=float).reshape((-1, n, n))
    JT_sharp, J_sharp = dynamically_consistent_inverses(J, M)
    mat = J_sharp @ (JT_sharp / d[:, None])
    sig = np.linalg.norm(mat, ord=2, axis=(-2, -1))
    i = int(sig.argmax())
    worst = tuple(np.asarray(postures, dtype=float).reshape(-1, n)[i]) if postures is not None else ()
    selected = None
    if selection is not None:
        s = np.asarray(selection, dtype=float)
        SJ = s[:, None] * J
        tight = np.linalg.norm(np.linalg.pinv(SJ) @ (JT_sharp / d[:, None]), ord=2, axis=(-2, -1))
        selected = float(1.0 / tight.max())
    return Alpha2Result(float(1.0 / sig[i]), float(sig[i]), worst, selected, int(sig.size))


@dataclass
class GainCheck:
    """Outcome of ``check_gains``: ok, and one line per violated (or noted) condition."""

    ok: bool
    reasons: list = field(default_factory=list)
    alpha_1_range: Alpha1Range = None
    alpha_2: float = None


def check_gains(*, position_gain_per_s, time_constants_s, damping=None, alpha_1=None,
                alpha_2=None, alpha_2_sup=None):
    """Whether a gain set satisfies the paper's conditions, with reasons.

    Checks: K_P > 0, T_VR > 0, D > 0 (eq. 25 needs D^-1 > 0); Sigma >= 0 and
    a non-empty range (19); a given alpha_1 inside it (then P > 0 by (16));
    a given alpha_2 with alpha_2 * sup sigma_max <= 1 (eq. 25), when the
    supremum ``alpha_2_sup`` (from ``alpha_2_bound``) is given.
    """
    reasons = []
    k = np.atleast_1d(np.asarray(position_gain_per_s, dtype=float))
    t = np.atleast_1d(np.asarray(time_constants_s, dtype=float))
    if np.any(k <= 0) or np.any(~np.isfinite(k)):
        reasons.append(f"K_P must be > 0 (got {k.tolist()})")
    if np.any(t <= 0) or np.any(~np.isfinite(t)):
        reasons.append(f"T_VR must be > 0 (got {t.tolist()})")
    if reasons:
        return GainCheck(False, reasons)
    rng = alpha_1_range(k, t)
    if rng.empty:
        reasons.append(f"no alpha_1 satisfies (19): {rng.reason}")
    elif alpha_1 is not None and not rng.contains(alpha_1):
        reasons.append(f"alpha_1 = {alpha_1:.6g} is outside the range (19) [{rng.lo:.6g}, {rng.hi:.6g}]")
    if alpha_1 is not None and np.any(alpha_1 >= 1.0 / t):
        reasons.append(f"alpha_1 = {alpha_1:.6g} >= 1/T_VR,i for some joint: V_p is not positive "
                       "definite (16)")
    if damping is not None:
        d = np.atleast_1d(np.asarray(damping, dtype=float))
        if np.any(d <= 0):
            reasons.append(f"D must be > 0 so that D^-1 is positive definite (got {d.tolist()})")
    if alpha_2 is not None:
        if alpha_2 <= 0:
            reasons.append(f"alpha_2 must be > 0 (got {alpha_2})")
        elif alpha_2_sup is not None and alpha_2 * alpha_2_sup > 1.0 + 1e-12:
            reasons.append(f"alpha_2 * sup sigma_max = {alpha_2 * alpha_2_sup:.6g} > 1 (25)")
    return GainCheck(not reasons, reasons, rng, alpha_2)
