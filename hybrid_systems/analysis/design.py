"""Design of the force-control damping D from a target damping ratio (docs/gain_design.md).

Contact model (modified scheme, Fig. 1), linearized at a posture q:

    x' = J q',  f_ext = K_e (x_f - x_c)   on the force-controlled rows f,
    q'_r = K_P (S_perp J)^+ x_e + (S J)^+ (D^-1 (f_d - f_ext) - P J q'),
    T q'' + q' = q'_r                                               (6)

Reduced to the force coordinates x_f = J_f q (J_f = rows f of J, so that
(S J)^+ y = J_f^+ y_f) and assuming q' stays in the range of J_f^+:

    A x_f'' + (I + P) x_f' + D^-1 K_e x_f = D^-1 (f_d + K_e x_c),
    A = J_f T J_f^+                                  ("mass" of the design)

For one direction, A = a = sum_i T_i J_fi^2 / |J_f|^2 (a weighted mean of the
joint time constants) and the loop is a x'' + (1 + P) x' + (K_e / D) x = 0,
so zeta = (1 + P) / 2 sqrt(D / (K_e a)) and

    D = 4 delta^2 K_e a / (1 + P)^2      (delta = 1: D_crit = 4 K_e a / (1 + P)^2).

Several directions: D (diagonal) is chosen so that the modal damping ratio of
every mode of the generalized eigenproblem D^-1 K_e phi = omega^2 A phi,
zeta_j = psi_j^T (I + P) phi_j / (2 omega_j psi_j^T A phi_j) (psi_j the left
eigenvectors), equals the target of the direction the mode lives in; the
one-direction formula is the decoupled case and the starting point.

Sampled loop (period Ts, command held): per force direction, the lag of time
constant a sampled exactly (``hybrid_systems.analysis.linearization.lag_zoh_matrices``)
with the controller u_k = -(K_e / D) x_k - P v_k gives the 2 x 2 closed loop

    Phi_cl = [[1 - b k, a (1 - e) - b P], [-(1 - e) k, e - (1 - e) P]],
    e = exp(-Ts / a), b = Ts - a (1 - e), k = K_e / D,

with characteristic polynomial z^2 - (alpha - b k) z + (beta + c k),
alpha = 1 + e - (1 - e) P, beta = e - (1 - e) P, c = a (1 - e)^2 - b e.
Its equivalent damping ratio follows from s = ln(z) / Ts of the pair:
zeta = -(s1 + s2) / (2 sqrt(s1 s2)). delta = 1 is the double real pole, the
smaller root k of b^2 k^2 - (2 alpha b + 4 c) k + alpha^2 - 4 beta = 0.
"""

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from hybrid_systems.config import DIRECTION_NAMES
from hybrid_systems.control.laws import direction_indices
from hybrid_systems.analysis.linearization import _right_pinv, lag_zoh_matrices
from hybrid_systems.errors import ConfigError, DimensionError
from pydrake.multibody.tree import JacobianWrtVariable
from hybrid_systems.control.decoupled import decoupled_force_inverse

__all__ = [
    "DesignResult",
    "design_force_damping",
    "design_force_damping_at",
    "reduced_force_model",
    "continuous_force_poles",
    "critical_damping_1d",
    "damping_for_ratio_1d",
    "sampled_force_loop_1d",
    "sampled_force_poles_1d",
    "pair_damping_ratio",
    "discrete_pair_damping_ratio",
    "discrete_damping_for_ratio_1d",
    "contact_closed_loop",
    "compare_designs",
]


# --------------------------------------------------------------------------
# Small helpers


def _per_direction(value, m_f, name, *, positive=True, allow_zero=False, per="force direction"):
    """``value`` (scalar or m_f values, one ``per`` item) as an (m_f,) array, checked."""
    v = np.asarray(value, dtype=float)
    if v.ndim == 0:
        v = np.full(m_f, float(v))
    if v.shape != (m_f,):
        raise DimensionError(f"{name} must be a scalar or have one value per {per} "
                             f"({m_f}); got shape {v.shape}")
    bad = ~np.isfinite(v) | ((v < 0) if allow_zero else (v <= 0)) if positive else ~np.isfinite(v)
    if np.any(bad):
        raise ConfigError("must be finite and " + (">= 0" if allow_zero else "> 0"), field=name,
                          value=v.tolist())
    return v


def _stiffness_matrix(stiffness, m_f):
    K = np.asarray(stiffness, dtype=float)
    if K.ndim <= 1:
        return np.diag(_per_direction(K, m_f, "stiffness_N_per_m"))
    if K.shape != (m_f, m_f):
        raise DimensionError(f"stiffness_N_per_m as a matrix must have shape ({m_f}, {m_f}); "
                             f"got {K.shape}")
    if not np.allclose(K, K.T) or np.linalg.eigvalsh(K).min() <= 0:
        raise ConfigError("stiffness matrix must be symmetric positive definite",
                          field="stiffness_N_per_m", value=K.tolist())
    return K


def _as_pair_list(values):
    return [[float(np.real(v)), float(np.imag(v))] for v in np.asarray(values).ravel()]


def pair_damping_ratio(s1, s2):
    """zeta of a pole pair of s^2 + 2 zeta w s + w^2: -(s1 + s2) / (2 sqrt(s1 s2)).

    Holds for complex-conjugate pairs (zeta < 1) and for real pairs (zeta >= 1).
    """
    prod = np.real(s1 * s2)
    if prod <= 0:
        return float("nan")
    return float(-np.real(s1 + s2) / (2.0 * np.sqrt(prod)))


def discrete_pair_damping_ratio(z1, z2, period_s):
    """Equivalent zeta of a discrete pole pair through s = ln(z) / Ts (NaN for z <= 0 real)."""
    if (abs(np.imag(z1)) < 1e-12 and np.real(z1) <= 0) or (abs(np.imag(z2)) < 1e-12 and np.real(z2) <= 0):
        return float("nan")
    return pair_damping_ratio(np.log(complex(z1)) / period_s, np.log(complex(z2)) / period_s)


# --------------------------------------------------------------------------
# Continuous design


def reduced_force_model(J_force, time_constants_s, J_position=None):
    """A = J_f T F (m_f x m_f), the 'mass' of the reduced force loop.

    F is the map of the force correction: J_f^+ (modified scheme, ``J_position``
    None) or (J_f N_p)^+ (the decoupled law, N_p = I - J_p^+ J_p from
    ``J_position``; docs/decoupled_controller.md section 3). Both give A = T I
    when every T_VR is T (J_f F = I).
    """
    J_force = np.asarray(J_force, dtype=float)
    t = np.asarray(time_constants_s, dtype=float)
    if J_force.ndim != 2 or J_force.shape[1] != t.size:
        raise DimensionError(f"J_force must have shape (m_f, {t.size}); got {J_force.shape}")
    if J_position is None:
        return (J_force * t) @ _right_pinv(J_force)
    return (J_force * t) @ decoupled_force_inverse(J_force, J_position)[0]


def critical_damping_1d(stiffness, time_constant, velocity_feedback=0.0):
    """Eq. of the hand case: D_crit = 4 K_e T / (1 + P)^2 (delta = 1, continuous)."""
    return damping_for_ratio_1d(stiffness, time_constant, 1.0, velocity_feedback)


def damping_for_ratio_1d(stiffness, time_constant, damping_ratio, velocity_feedback=0.0):
    """D = 4 delta^2 K_e T / (1 + P)^2 for T x'' + (1 + P) x' + (K_e / D) x = 0."""
    return 4.0 * damping_ratio ** 2 * stiffness * time_constant / (1.0 + velocity_feedback) ** 2


def continuous_force_poles(A, velocity_feedback, stiffness_matrix, damping):
    """Poles of A x'' + (I + P) x' + D^-1 K_e x = 0 (2 m_f of them)."""
    A = np.atleast_2d(A)
    m_f = A.shape[0]
    C = np.eye(m_f) + np.diag(velocity_feedback)
    Kd = stiffness_matrix / np.asarray(damping, dtype=float)[:, None]
    Ainv = np.linalg.inv(A)
    comp = np.block([[np.zeros((m_f, m_f)), np.eye(m_f)], [-Ainv @ Kd, -Ainv @ C]])
    return np.linalg.eigvals(comp)


def _modal_damping(A, C, Kd):
    """(zeta_j, omega_j, dominant direction j) of the modes of Kd phi = omega^2 A phi."""
    w2, phi = np.linalg.eig(np.linalg.solve(A, Kd))
    w2_l, psi = np.linalg.eig(np.linalg.solve(A.T, Kd.T))
    order_r, order_l = np.argsort(np.real(w2)), np.argsort(np.real(w2_l))
    w2, phi, psi = np.real(w2[order_r]), np.real(phi[:, order_r]), np.real(psi[:, order_l])
    omega = np.sqrt(np.maximum(w2, 0.0))
    zeta = np.array([psi[:, j] @ C @ phi[:, j] / (2.0 * omega[j] * (psi[:, j] @ A @ phi[:, j]))
                     for j in range(len(w2))])
    dominant = np.argmax(np.abs(phi), axis=0)
    return zeta, omega, dominant


def _continuous_design(A, P, K, delta, *, iterations=200, tol=1e-12):
    m_f = A.shape[0]
    C = np.eye(m_f) + np.diag(P)
    D = np.array([damping_for_ratio_1d(K[j, j], A[j, j], delta[j], P[j]) for j in range(m_f)])
    if m_f == 1:
        return D
    uniform, scaled = bool(np.all(delta == delta[0])), False
    for _ in range(iterations):
        zeta, _, dominant = _modal_damping(A, C, K / D[:, None])
        if len(set(dominant.tolist())) == m_f and not scaled:
            target = np.empty(m_f)
            target[dominant] = zeta
            update = (delta / target) ** 2        # zeta grows like sqrt(D)
        elif uniform:
            # Modes that no direction dominates (a nearly isotropic A): with one ratio
            # for all, scale every D so that the least-damped mode has it.
            update = np.full(m_f, (delta[0] / zeta.min()) ** 2)
            scaled = True
        else:
            raise ConfigError("the modes of the force loop cannot be told apart by direction; "
                              "give one damping ratio for all directions", field="damping_ratio",
                              value=list(delta))
        D = D * update
        if np.max(np.abs(update - 1.0)) < tol:
            break
    return D


# --------------------------------------------------------------------------
# Sampled loop, one direction


def sampled_force_loop_1d(stiffness, time_constant, damping, velocity_feedback, period_s):
    """The 2 x 2 closed loop Phi_cl of the sampled force loop (module docstring)."""
    Phi, Gam = lag_zoh_matrices([time_constant], period_s)
    k = stiffness / damping
    L = np.array([[k, velocity_feedback]])
    return Phi - Gam @ L


def sampled_force_poles_1d(stiffness, time_constant, damping, velocity_feedback, period_s):
    return np.linalg.eigvals(sampled_force_loop_1d(stiffness, time_constant, damping,
                                                   velocity_feedback, period_s))


def _char_coefficients(time_constant, velocity_feedback, period_s):
    e = np.exp(-period_s / time_constant)
    b = period_s - time_constant * (1.0 - e)
    alpha = 1.0 + e - (1.0 - e) * velocity_feedback
    beta = e - (1.0 - e) * velocity_feedback
    c = time_constant * (1.0 - e) ** 2 - b * e
    return alpha, beta, b, c


def discrete_damping_for_ratio_1d(stiffness, time_constant, damping_ratio, velocity_feedback,
                                  period_s):
    """D whose sampled pole pair has the equivalent damping ratio delta (root search on D).

    delta = 1: the double real positive pole, closed form (the smaller root k
    of the discriminant); otherwise brentq on zeta_d(D) - delta between the
    stability boundary (|z| = 1) and the double pole, or above the double pole.
    """
    alpha, beta, b, c = _char_coefficients(time_constant, velocity_feedback, period_s)
    qa, qb, qc = b * b, -(2.0 * alpha * b + 4.0 * c), alpha * alpha - 4.0 * beta
    disc = qb * qb - 4.0 * qa * qc
    if disc < 0:
        raise ConfigError("the sampled force loop has no double real pole for these values",
                          field="velocity_feedback", value=velocity_feedback)
    k_double = (-qb - np.sqrt(disc)) / (2.0 * qa)
    if k_double <= 0 or alpha - b * k_double <= 0:
        raise ConfigError("no positive double pole: the sampled loop cannot be critically damped",
                          field="damping_ratio", value=damping_ratio)
    D_crit = stiffness / k_double
    if damping_ratio == 1.0:
        return D_crit

    def zeta_of(D):
        z = sampled_force_poles_1d(stiffness, time_constant, D, velocity_feedback, period_s)
        return discrete_pair_damping_ratio(z[0], z[1], period_s)

    if damping_ratio < 1.0:
        # |z|^2 = det = 1 bounds the complex branch from below.
        k_edge = (1.0 - beta) / c
        D_lo = stiffness / k_edge * (1.0 + 1e-9) if k_edge > k_double else D_crit * 1e-3
        return brentq(lambda D: zeta_of(D) - damping_ratio, D_lo, D_crit * (1.0 - 1e-12),
                      xtol=1e-12 * D_crit)
    D_hi = D_crit
    while zeta_of(D_hi) < damping_ratio:
        D_hi *= 2.0
        if D_hi > 1e12 * D_crit:
            raise ConfigError("damping ratio not reachable", field="damping_ratio",
                              value=damping_ratio)
    return brentq(lambda D: zeta_of(D) - damping_ratio, D_crit * (1.0 + 1e-12), D_hi,
                  xtol=1e-12 * D_crit)


# --------------------------------------------------------------------------
# Full 2n-state loop (the second way of checking)


def contact_closed_loop(*, J, time_constants_s, force_directions, task_directions, damping,
                        stiffness_N_per_m, velocity_feedback=0.0, position_gain_per_s=None,
                        variant="modified", period_s=None):
    """The full linear loop in contact, state [dq; q'] (2n states), and its poles.

    u = -K_P G_p dq - F (D^-1 K_e J_f dq + P J_f q') with, modified:
    G_p = (S_perp J)^+ (S_perp J), F = J_f^+; classical: G_p = J^+ S_perp J,
    F = columns f of J^+ (P is then still applied if given). No position loop
    when ``position_gain_per_s`` is None.

    Returns dict: ``continuous`` (2n x 2n), ``continuous_poles``, and with
    ``period_s`` ``discrete`` (ZOH, controller sampling [dq; q'] at k Ts) and
    ``discrete_poles``.
    """
    J, idx_f, idx_p = _task_rows(J, task_directions, force_directions)
    n = J.shape[1]
    t = np.asarray(time_constants_s, dtype=float)
    m_f = len(idx_f)
    d = _per_direction(damping, m_f, "damping")
    P = _per_direction(velocity_feedback, m_f, "velocity_feedback", allow_zero=True)
    K = _stiffness_matrix(stiffness_N_per_m, m_f)
    J_f, J_p = J[idx_f], J[idx_p]
    if variant == "modified":
        F = _right_pinv(J_f)
        G_p = _right_pinv(J_p) @ J_p if len(idx_p) else np.zeros((n, n))
    elif variant == "classical":
        J_plus = _right_pinv(J)
        F = J_plus[:, idx_f]
        G_p = J_plus[:, idx_p] @ J_p
    else:
        raise ConfigError("unknown controller variant", field="variant", value=variant,
                          allowed=["classical", "modified"])
    k_p = np.zeros(n) if position_gain_per_s is None else np.asarray(position_gain_per_s, float)
    L = np.hstack([k_p[:, None] * G_p + F @ (K / d[:, None]) @ J_f, F @ (P[:, None] * J_f)])
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, n:] = np.diag(-1.0 / t)
    A[n:] -= L / t[:, None]
    out = {"continuous": A, "continuous_poles": np.linalg.eigvals(A)}
    if period_s is not None:
        Phi, Gam = lag_zoh_matrices(t, period_s)
        out["discrete"] = Phi - Gam @ L
        out["discrete_poles"] = np.linalg.eigvals(out["discrete"])
    return out


def _task_rows(J, task_directions, force_directions):
    J = np.asarray(J, dtype=float)
    # The design works in spatial order; its inputs per force direction are
    # positional in that order (DesignResult.force_directions names it).
    task_idx = sorted(direction_indices(task_directions, parameter="task_directions").tolist())
    if J.ndim != 2:
        raise DimensionError(f"J must be a matrix (m, n); got shape {J.shape}")
    if J.shape[0] == len(DIRECTION_NAMES) and len(task_idx) != len(DIRECTION_NAMES):
        J = J[task_idx]
    if J.shape[0] != len(task_idx):
        raise DimensionError(f"J must have 6 rows or one row per task direction "
                             f"({len(task_idx)}); got shape {J.shape}")
    idx_f, idx_p = _force_and_position_rows([DIRECTION_NAMES[i] for i in task_idx],
                                            force_directions)
    return J, idx_f, idx_p


def _force_and_position_rows(tasks, force_directions):
    """Indices in ``tasks`` of the force directions and of the others (checked)."""
    missing = [f for f in force_directions if f not in tasks]
    if missing or not force_directions:
        raise ConfigError("force directions must be a non-empty subset of the task directions",
                          field="force_directions", value=list(force_directions), allowed=tasks)
    idx_f = [i for i, d in enumerate(tasks) if d in force_directions]
    idx_p = [i for i, d in enumerate(tasks) if d not in force_directions]
    return idx_f, idx_p


# --------------------------------------------------------------------------
# The API


@dataclass
class DesignResult:
    """Outcome of ``design_force_damping``; ``to_dict`` is its JSON form (docs/gain_design.md)."""

    force_directions: list
    damping_ratio: list
    stiffness_N_per_m: list
    velocity_feedback: list
    # Diagonal of A = J_f T J_f^+: the equivalent time constant per force direction, s.
    equivalent_time_constants_s: list
    period_s: float
    continuous_D_N_s_per_m: list
    discrete_D_N_s_per_m: list = None
    # Per design ("continuous", "discrete"): poles of both loops with that D.
    designs: dict = field(default_factory=dict)

    @property
    def D_N_s_per_m(self):
        """The recommended D: the discrete design when a period is given, else the continuous one."""
        return self.discrete_D_N_s_per_m if self.discrete_D_N_s_per_m is not None \
            else self.continuous_D_N_s_per_m

    @property
    def domain(self):
        return "discrete" if self.discrete_D_N_s_per_m is not None else "continuous"

    @property
    def continuous_poles(self):
        return self.designs[self.domain]["continuous_poles"]

    @property
    def discrete_poles(self):
        return self.designs[self.domain]["discrete_poles"]

    def to_dict(self):
        def design(entry):
            if entry is None:
                return None
            return {
                "D_N_s_per_m": [float(v) for v in entry["D_N_s_per_m"]],
                "continuous_poles": _as_pair_list(entry["continuous_poles"]),
                "continuous_damping_ratio": [float(v) for v in entry["continuous_damping_ratio"]],
                "discrete_poles": None if entry["discrete_poles"] is None
                else _as_pair_list(entry["discrete_poles"]),
                "discrete_damping_ratio": None if entry["discrete_damping_ratio"] is None
                else [float(v) for v in entry["discrete_damping_ratio"]],
                "max_abs_discrete_pole": entry["max_abs_discrete_pole"],
            }

        return {
            "force_directions": list(self.force_directions),
            "domain": self.domain,
            "period_s": self.period_s,
            "damping_ratio": [float(v) for v in self.damping_ratio],
            "stiffness_N_per_m": [float(v) for v in self.stiffness_N_per_m],
            "velocity_feedback": [float(v) for v in self.velocity_feedback],
            "equivalent_time_constants_s": [float(v) for v in self.equivalent_time_constants_s],
            "D_N_s_per_m": [float(v) for v in self.D_N_s_per_m],
            "continuous_poles": _as_pair_list(self.continuous_poles),
            "discrete_poles": None if self.discrete_poles is None
            else _as_pair_list(self.discrete_poles),
            "continuous_design": design(self.designs.get("continuous")),
            "discrete_design": design(self.designs.get("discrete")),
        }


def _evaluate(A, P, K, D, period_s):
    """Poles and damping ratios of the reduced loop with D, continuous and sampled."""
    m_f = A.shape[0]
    C = np.eye(m_f) + np.diag(P)
    poles = continuous_force_poles(A, P, K, D)
    if m_f == 1:
        zeta_c = [pair_damping_ratio(poles[0], poles[1])]
    else:
        zeta, _, dominant = _modal_damping(A, C, K / D[:, None])
        zeta_c = np.empty(m_f)
        zeta_c[dominant] = zeta
    entry = {"D_N_s_per_m": np.asarray(D, dtype=float), "continuous_poles": poles,
             "continuous_damping_ratio": list(zeta_c), "discrete_poles": None,
             "discrete_damping_ratio": None, "max_abs_discrete_pole": None}
    if period_s is not None:
        zs, zetas = [], []
        for j in range(m_f):
            z = sampled_force_poles_1d(K[j, j], A[j, j], D[j], P[j], period_s)
            zs.extend(z)
            zetas.append(discrete_pair_damping_ratio(z[0], z[1], period_s))
        entry["discrete_poles"] = np.array(zs)
        entry["discrete_damping_ratio"] = zetas
        entry["max_abs_discrete_pole"] = float(np.abs(zs).max())
    return entry


def design_force_damping(*, J: "ArrayLike", time_constants_s: "ArrayLike",
                         stiffness_N_per_m: "ArrayLike", damping_ratio: "ArrayLike",
                         velocity_feedback: "ArrayLike", force_directions: "Sequence[str]",
                         task_directions: "Sequence[str]",
                         period_s: "Optional[float]" = None,
                         force_map: "str" = "modified") -> "DesignResult":
    """D per force-controlled direction for a target damping ratio (generalized eigenvalues).

    Parameters
    ----------
    J : (6, n) or (m, n) array
        Spatial Jacobian of the TCP at the posture (all six rows, or the
        ``task_directions`` rows in Drake's order).
    time_constants_s : (n,) T_VR, s.
    stiffness_N_per_m : scalar, (m_f,) or (m_f, m_f) SPD
        Environment stiffness estimate K_e on the force-controlled rows.
    damping_ratio : scalar or (m_f,) target delta (> 0).
    velocity_feedback : scalar or (m_f,) P (>= 0).
    force_directions, task_directions : names from ("rx", "ry", "rz", "x", "y", "z").
    period_s : controller period Ts, s; None for the continuous design only.
    force_map : "modified" (the force correction through J_f^+, also used for
        the classical scheme) or "decoupled" (through (J_f N_p)^+): which map
        the reduced model's A = J_f T F takes.

    Returns
    -------
    DesignResult
        ``D_N_s_per_m`` (discrete design when ``period_s``), both designs,
        ``continuous_poles`` and ``discrete_poles`` of the recommended one.
    """
    J, idx_f, idx_p = _task_rows(J, task_directions, force_directions)
    m_f = len(idx_f)
    if force_map not in ("modified", "decoupled"):
        raise ConfigError("unknown force map", field="force_map", value=force_map,
                          allowed=["modified", "decoupled"])
    t = np.asarray(time_constants_s, dtype=float)
    if t.shape != (J.shape[1],) or np.any(t <= 0):
        raise ConfigError(f"need {J.shape[1]} time constants > 0", field="time_constants_s",
                          value=np.asarray(time_constants_s).tolist())
    delta = _per_direction(damping_ratio, m_f, "damping_ratio")
    P = _per_direction(velocity_feedback, m_f, "velocity_feedback", allow_zero=True)
    K = _stiffness_matrix(stiffness_N_per_m, m_f)
    if period_s is not None and not (np.isfinite(period_s) and period_s > 0):
        raise ConfigError("must be > 0 or None", field="period_s", value=period_s)
    A = reduced_force_model(J[idx_f], t, J[idx_p] if force_map == "decoupled" else None)
    D_cont = _continuous_design(A, P, K, delta)
    designs = {"continuous": _evaluate(A, P, K, D_cont, period_s)}
    D_disc = None
    if period_s is not None:
        D_disc = np.array([discrete_damping_for_ratio_1d(K[j, j], A[j, j], delta[j], P[j], period_s)
                           for j in range(m_f)])
        designs["discrete"] = _evaluate(A, P, K, D_disc, period_s)
    names = [d for d in DIRECTION_NAMES if d in force_directions]
    return DesignResult(
        force_directions=names, damping_ratio=list(delta), stiffness_N_per_m=list(np.diag(K)),
        velocity_feedback=list(P), equivalent_time_constants_s=list(np.diag(A)),
        period_s=period_s, continuous_D_N_s_per_m=list(D_cont),
        discrete_D_N_s_per_m=None if D_disc is None else list(D_disc), designs=designs)


def design_force_damping_at(plant: "MultibodyPlant", context: "Context", *,
                            model_instance: "ModelInstanceIndex", tcp_frame: "str" = "tcp",
                            time_constants_s: "ArrayLike", stiffness_N_per_m: "ArrayLike",
                            damping_ratio: "ArrayLike", velocity_feedback: "ArrayLike" = 0.0,
                            force_directions: "Sequence[str]" = ("z", ),
                            task_directions: "Sequence[str]" = DIRECTION_NAMES,
                            period_s: "Optional[float]" = None,
                            force_map: "str" = "modified") -> "DesignResult":
    """:func:`design_force_damping` at the posture of a plant's context.

    The Jacobian is Drake's: the spatial velocity Jacobian of the origin of
    ``tcp_frame`` (of ``model_instance``) with respect to the arm's joint
    velocities, expressed in the world frame, in Drake's [angular; linear]
    order, columns in the instance's joint order. Works for any arm in any
    plant (finalized), before or after the station is built.
    """

    if not plant.is_finalized():
        raise ConfigError("the plant must be finalized before a gain design",
                          field="plant", value="not finalized")
    if not plant.HasFrameNamed(tcp_frame, model_instance):
        raise ConfigError("no such frame in the arm's model", field="tcp_frame", value=tcp_frame)
    frame = plant.GetFrameByName(tcp_frame, model_instance)
    world = plant.world_frame()
    J_all = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, frame,
                                              np.zeros(3), world, world)
    columns = plant.GetVelocitiesFromArray(
        model_instance, np.arange(plant.num_velocities(), dtype=float)).astype(int)
    return design_force_damping(
        J=J_all[:, columns], time_constants_s=time_constants_s,
        stiffness_N_per_m=stiffness_N_per_m, damping_ratio=damping_ratio,
        velocity_feedback=velocity_feedback, force_directions=force_directions,
        task_directions=task_directions, period_s=period_s, force_map=force_map)


def compare_designs(result, extra_damping=()):
    """A text table: for each design (and each extra D), the continuous and sampled poles.

    ``extra_damping``: further D values (one per force direction, or scalars)
    to tabulate with the same model, e.g. the paper's D = 5 and D = 40.
    """
    if not result.designs:
        raise ConfigError("empty design result", field="result")
    rows = [(name, entry) for name, entry in result.designs.items()]
    if extra_damping:
        A = np.diag(result.equivalent_time_constants_s)
        K = np.diag(result.stiffness_N_per_m)
        P = np.asarray(result.velocity_feedback)
        for D in extra_damping:
            Dv = np.broadcast_to(np.asarray(D, dtype=float), P.shape).copy()
            rows.append((f"D={np.array2string(Dv, precision=4)}",
                         _evaluate(A, P, K, Dv, result.period_s)))
    lines = [f"{'design':<14} {'D':>18} {'continuous poles (1/s)':>34} {'zeta_c':>7} "
             f"{'discrete poles':>30} {'|z|max':>7} {'zeta_d':>7}"]
    for name, e in rows:
        cp = " ".join(f"{p.real:.3g}{p.imag:+.3g}j" for p in e["continuous_poles"])
        dp = "-" if e["discrete_poles"] is None else \
            " ".join(f"{p.real:.3f}{p.imag:+.3f}j" for p in e["discrete_poles"])
        zc = " ".join(f"{z:.3f}" for z in e["continuous_damping_ratio"])
        zd = "-" if e["discrete_damping_ratio"] is None else \
            " ".join(f"{z:.3f}" for z in e["discrete_damping_ratio"])
        mz = "-" if e["max_abs_discrete_pole"] is None else f"{e['max_abs_discrete_pole']:.3f}"
        D = " ".join(f"{v:.4g}" for v in e["D_N_s_per_m"])
        lines.append(f"{name:<14} {D:>18} {cp:>34} {zc:>7} {dp:>30} {mz:>7} {zd:>7}")
    return "\n".join(lines)
