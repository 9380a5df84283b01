"""The whole sampled contact loop at a posture: every pole, the coupling c, and a design of D.

The 1-D rule of ``hybrid_systems.analysis.design`` reduces the contact loop to
the force coordinates and promises a double pole at the target damping ratio.
On a redundant arm under the modified scheme the force row and the position
rows are coupled: the joint motion ``(S J)^+ v`` that the force loop commands
moves the position-controlled rows, and the position loop's
``K_P (S_perp J)^+ x_e`` moves the force row. Its measure is

    c = J_f J_p^+ J_p J_f^+          (m_f x m_f; a scalar for one force row)

(J_f the force-controlled rows of J, J_p the position-controlled rows). For
one force row, c = cos^2 of the angle between J_f^T and the row space of J_p.
docs/full_loop_design.md derives what follows; the model here is

    joints:      T q'' + q' = q'_r                               (eq. 6, T = diag T_VR)
    contact:     f = K_e J_f dq  (wrench the tool exerts: the environment pushes
                 back with -K_e times the displacement along the force rows)
    modified:    q'_r = -K_P J_p^+ J_p dq - J_f^+ (D^-1 K_e J_f dq + P J_f q')
    classical:   q'_r = -K_P J^+ S_perp J dq - J^+ S D^-1 K_e J_f dq
    decoupled:   q'_r = -K_P J_p^+ J_p dq - (J_f N_p)^+ (D^-1 K_e J_f dq + P J_f q')
                 (N_p = I - J_p^+ J_p; docs/decoupled_controller.md)
    i.e.         q'_r = -L [dq; q'],   L = [L_q, L_v]  (n x 2n)

linearized at the contact posture (x_e = -J_p dq with a reference that holds,
f_d = 0; the J' q' terms vanish at the equilibrium). Continuous:
``x' = A x`` with ``A = [[0, I], [-T^-1 L_q, -T^-1 (I + L_v)]]``. Sampled as
in docs/gain_design.md section 4: the controller reads [dq; q'] (and the
force, which is a function of dq) at t_k, holds q'_r over [t_k, t_k + Ts),
and the lags are discretized exactly (``lag_zoh_matrices``):
``x(k+1) = (Phi - Gamma_u L) x(k)``.

L_q vanishes on ker J, so n - m poles are structural (s = 0, z = 1: the
self-motion, which nothing restores). They are removed exactly by the
quotient: with R an orthonormal basis of the row space of J, state
``[R^T dq; q']`` (m + n states), as ``linearization.reduced_free_motion_matrix``
does for free motion.
"""

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize_scalar

from hybrid_systems.config import DIRECTION_NAMES
from hybrid_systems.control.laws import direction_indices
from hybrid_systems.analysis.design import (
    _force_and_position_rows, _per_direction, _stiffness_matrix, design_force_damping,
)
from hybrid_systems.analysis.linearization import lag_zoh_matrices
from hybrid_systems.errors import ConfigError, DimensionError

__all__ = [
    "VARIANTS",
    "coupling",
    "FullLoop",
    "full_loop",
    "slow_pole_closed_form",
    "slow_pole_bound",
    "FullLoopDesign",
    "design_full_loop_damping",
    "one_d_promise",
    "CouplingMap",
    "coupling_map",
    "analyze_sampling",
    "tool_down_postures",
]

VARIANTS = ("classical", "modified", "decoupled")


# --------------------------------------------------------------------------
# Helpers


def _pinv_rows(A):
    """Moore-Penrose inverse of a stack of full-row-rank matrices, A^T (A A^T)^-1."""
    At = np.swapaxes(A, -1, -2)
    return At @ np.linalg.inv(A @ At)


def _rows(task_directions, force_directions):
    # Spatial order (rx ry rz x y z), as the design module.
    task = [DIRECTION_NAMES[i] for i in sorted(
        direction_indices(task_directions, parameter="task_directions").tolist())]
    idx_f, idx_p = _force_and_position_rows(task, force_directions)
    return task, idx_f, idx_p


def _task_matrix(J, task):
    J = np.asarray(J, dtype=float)
    if J.ndim < 2:
        raise DimensionError(f"J must have shape (..., m, n); got {J.shape}")
    if J.shape[-2] == 6 and len(task) != 6:
        J = J[..., [DIRECTION_NAMES.index(d) for d in task], :]
    if J.shape[-2] != len(task):
        raise DimensionError(f"J must have 6 rows or one per task direction ({len(task)}); "
                             f"got shape {J.shape}")
    if J.shape[-2] > J.shape[-1]:
        raise DimensionError(f"J must have m <= n; got shape {J.shape}")
    return J


def _loop_gains(time_constants_s, position_gain_per_s, damping, velocity_feedback,
                stiffness_N_per_m, n, m_f):
    """(T, K_P, D, P, K) of the loop, checked: n per joint, m_f per force direction."""
    return (_per_direction(time_constants_s, n, "time_constants_s", per="joint"),
            _per_direction(position_gain_per_s, n, "position_gain_per_s", per="joint"),
            _per_direction(damping, m_f, "damping"),
            _per_direction(velocity_feedback, m_f, "velocity_feedback", allow_zero=True),
            _stiffness_matrix(stiffness_N_per_m, m_f))


def _zeta_of(s):
    """Damping ratio of a continuous pole (1 for a real pole; NaN at 0)."""
    s = complex(s)
    mag = abs(s)
    return float("nan") if mag == 0 else -s.real / mag


def _discrete_to_s(z, period_s):
    return np.log(np.asarray(z, dtype=complex)) / period_s


def coupling(J, *, force_directions, task_directions):
    """c = J_f J_p^+ J_p J_f^+ for a stack of Jacobians, shape (..., m_f, m_f).

    J : (..., 6, n) or (..., m, n) with the task rows. For one force row the
    result is (..., 1, 1) and equals cos^2 of the angle between J_f^T and the
    row space of J_p. Its eigenvalues lie in [0, 1).
    """
    task, idx_f, idx_p = _rows(task_directions, force_directions)
    J = _task_matrix(J, task)
    J_f, J_p = J[..., idx_f, :], J[..., idx_p, :]
    if not idx_p:
        return np.zeros(J.shape[:-2] + (len(idx_f), len(idx_f)))
    return J_f @ (_pinv_rows(J_p) @ (J_p @ _pinv_rows(J_f)))


# --------------------------------------------------------------------------
# The model


@dataclass
class FullLoop:
    """The linear contact loop at one posture (module docstring), with its poles.

    ``continuous`` / ``discrete``: the 2n-state matrices; ``*_reduced``: the
    quotient without the n - m structural poles; ``*_poles``: eigenvalues of
    the reduced matrices (1/s; z). ``slow_pole`` / ``slow_pole_z``: the
    non-structural pole with the largest real part / modulus;
    ``decay_rate_per_s`` = -Re(slow_pole), ``discrete_decay_rate_per_s`` =
    -ln|slow_pole_z| / Ts. ``coupling`` is c (m_f x m_f).
    """

    variant: str
    task_directions: list
    force_directions: list
    period_s: float
    feedback: np.ndarray
    continuous: np.ndarray
    continuous_reduced: np.ndarray
    continuous_poles: np.ndarray
    discrete: np.ndarray = None
    discrete_reduced: np.ndarray = None
    discrete_poles: np.ndarray = None
    coupling: np.ndarray = None
    structural_poles: int = 0
    extra: dict = field(default_factory=dict)

    @property
    def slow_pole(self):
        return complex(self.continuous_poles[np.argmax(self.continuous_poles.real)])

    @property
    def decay_rate_per_s(self):
        return -self.slow_pole.real

    @property
    def slow_pole_z(self):
        if self.discrete_poles is None:
            return None
        return complex(self.discrete_poles[np.argmax(np.abs(self.discrete_poles))])

    @property
    def spectral_radius(self):
        return None if self.discrete_poles is None else float(np.abs(self.discrete_poles).max())

    @property
    def discrete_decay_rate_per_s(self):
        rho = self.spectral_radius
        return None if rho is None else -float(np.log(rho)) / self.period_s

    def damping_ratios(self, domain="discrete"):
        """Damping ratio of every non-structural pole (discrete: of s = ln z / Ts)."""
        if domain == "discrete":
            if self.discrete_poles is None:
                raise ConfigError("no sampled model (period_s None)", field="domain", value=domain)
            s = _discrete_to_s(self.discrete_poles, self.period_s)
            # A real negative z has no equivalent continuous pole: zeta 0 by convention.
            neg = (np.abs(self.discrete_poles.imag) < 1e-12) & (self.discrete_poles.real <= 0)
            out = np.array([_zeta_of(v) for v in s])
            out[neg] = 0.0
            return out
        return np.array([_zeta_of(v) for v in self.continuous_poles])

    def min_damping_ratio(self, domain="discrete"):
        return float(np.nanmin(self.damping_ratios(domain)))

    def to_dict(self):
        pairs = lambda v: None if v is None else [[float(x.real), float(x.imag)] for x in v]
        out = {
            "variant": self.variant, "task_directions": list(self.task_directions),
            "force_directions": list(self.force_directions), "period_s": self.period_s,
            "coupling": np.asarray(self.coupling).tolist(),
            "structural_poles": self.structural_poles,
            "continuous_poles": pairs(self.continuous_poles),
            "slow_pole_per_s": [self.slow_pole.real, self.slow_pole.imag],
            "min_damping_ratio_continuous": self.min_damping_ratio("continuous"),
        }
        if self.discrete_poles is not None:
            z = self.slow_pole_z
            out.update(discrete_poles=pairs(self.discrete_poles), slow_pole_z=[z.real, z.imag],
                       spectral_radius=self.spectral_radius,
                       discrete_decay_rate_per_s=self.discrete_decay_rate_per_s,
                       min_damping_ratio_discrete=self.min_damping_ratio("discrete"))
        out.update(self.extra)
        return out


def _feedback(J, idx_f, idx_p, t, k_p, d, K, P, variant):
    """L = [L_q, L_v] (..., n, 2n) of q'_r = -L [dq; q']."""
    n = J.shape[-1]
    J_f, J_p = J[..., idx_f, :], J[..., idx_p, :]
    Kd = K / d[:, None]                       # D^-1 K_e (m_f x m_f)
    if variant in ("modified", "decoupled"):
        if variant == "modified" or not idx_p:
            Jf_pinv = _pinv_rows(J_f)
        else:
            # (J_f N_p)^+ with N_p = I - J_p^+ J_p (exact, full row rank).
            N_p = np.eye(n) - _pinv_rows(J_p) @ J_p
            Jf_pinv = _pinv_rows(J_f @ N_p)
        G_p = _pinv_rows(J_p) @ J_p if idx_p else np.zeros(J.shape[:-2] + (n, n))
        L_q = k_p[:, None] * G_p + Jf_pinv @ (Kd @ J_f)
        L_v = Jf_pinv @ (P[:, None] * J_f)
    elif variant == "classical":
        if np.any(P != 0):
            raise ConfigError("the classical scheme has no velocity feedback P",
                              field="velocity_feedback", value=P.tolist(), allowed="0")
        J_pinv = _pinv_rows(J)
        G_p = J_pinv[..., :, idx_p] @ J_p
        L_q = k_p[:, None] * G_p + J_pinv[..., :, idx_f] @ (Kd @ J_f)
        L_v = np.zeros(J.shape[:-2] + (n, n))
    else:
        raise ConfigError("unknown controller variant", field="variant", value=variant,
                          allowed=list(VARIANTS))
    return np.concatenate([L_q, L_v], axis=-1)


def _row_basis(J):
    """Orthonormal bases of the row spaces of a stack J (..., m, n): (..., n, m)."""
    _, _, Vt = np.linalg.svd(J, full_matrices=False)
    return np.swapaxes(Vt, -1, -2)


def _matrices(J, L, t, period_s):
    """Full and reduced continuous / discrete matrices for stacks."""
    n = J.shape[-1]
    m = J.shape[-2]
    batch = J.shape[:-2]
    L_q, L_v = L[..., :n], L[..., n:]
    A = np.zeros(batch + (2 * n, 2 * n))
    A[..., :n, n:] = np.eye(n)
    A[..., n:, :n] = -L_q / t[:, None]
    A[..., n:, n:] = -(np.eye(n) + L_v) / t[:, None]
    R = _row_basis(J)
    Rt = np.swapaxes(R, -1, -2)
    Ar = np.zeros(batch + (m + n, m + n))
    Ar[..., :m, m:] = Rt
    Ar[..., m:, :m] = -(L_q @ R) / t[:, None]
    Ar[..., m:, m:] = A[..., n:, n:]
    out = {"continuous": A, "continuous_reduced": Ar}
    if period_s is not None:
        Phi, Gam = lag_zoh_matrices(t, period_s)
        Ad = Phi - Gam @ L
        g_q, g_v = Gam[:n], Gam[n:]
        Adr = np.zeros(batch + (m + n, m + n))
        Adr[..., :m, :m] = np.eye(m) - Rt @ (g_q @ (L_q @ R))
        Adr[..., :m, m:] = Rt @ (Phi[:n, n:] - g_q @ L_v)
        Adr[..., m:, :m] = -(g_v @ (L_q @ R))
        Adr[..., m:, m:] = Phi[n:, n:] - g_v @ L_v
        out.update(discrete=Ad, discrete_reduced=Adr)
    return out


def full_loop(J, *, time_constants_s, force_directions, task_directions, damping,
              stiffness_N_per_m, position_gain_per_s, velocity_feedback=0.0, variant="modified",
              period_s=None):
    """The linear contact loop of the module docstring at one posture.

    Parameters
    ----------
    J : (6, n) or (m, n) spatial Jacobian of the TCP at the contact posture.
    time_constants_s : (n,) T_VR per joint, s.
    force_directions, task_directions : names from ("rx", "ry", "rz", "x", "y", "z").
    damping : scalar or (m_f,) D on the force rows, N s/m (N m s/rad for rotations).
    stiffness_N_per_m : scalar, (m_f,) or (m_f, m_f) SPD K_e on the force rows.
    position_gain_per_s : scalar or (n,) K_P, 1/s.
    velocity_feedback : scalar or (m_f,) P (modified scheme only), >= 0.
    variant : "modified" (default), "classical" or "decoupled".
    period_s : Ts, s; None: continuous only.

    Returns
    -------
    FullLoop
    """
    task, idx_f, idx_p = _rows(task_directions, force_directions)
    J = _task_matrix(J, task)
    if J.ndim != 2:
        raise DimensionError(f"full_loop takes one posture, J (m, n); got {J.shape} "
                             "(coupling_map handles stacks)")
    m, n = J.shape
    m_f = len(idx_f)
    t, k_p, d, P, K = _loop_gains(time_constants_s, position_gain_per_s, damping,
                                  velocity_feedback, stiffness_N_per_m, n, m_f)
    if period_s is not None and not (np.isfinite(period_s) and period_s > 0):
        raise ConfigError("must be > 0 or None", field="period_s", value=period_s)
    if np.linalg.matrix_rank(J) < m:
        raise ConfigError("J is singular at this posture (rank < m)", field="J")
    L = _feedback(J, idx_f, idx_p, t, k_p, d, K, P, variant)
    mats = _matrices(J, L, t, period_s)
    loop = FullLoop(variant=variant, task_directions=task,
                    force_directions=[task[i] for i in idx_f], period_s=period_s, feedback=L,
                    continuous=mats["continuous"], continuous_reduced=mats["continuous_reduced"],
                    continuous_poles=np.linalg.eigvals(mats["continuous_reduced"]),
                    coupling=coupling(J, force_directions=force_directions,
                                      task_directions=task),
                    structural_poles=n - m)
    if period_s is not None:
        loop.discrete = mats["discrete"]
        loop.discrete_reduced = mats["discrete_reduced"]
        loop.discrete_poles = np.linalg.eigvals(mats["discrete_reduced"])
    return loop


# --------------------------------------------------------------------------
# Closed forms (equal T_VR, scalar K_P, P = 0, one force row, modified scheme)


def _sampled_pair_roots(lam, time_constant, period_s):
    """Roots of z^2 - (alpha - b lam) z + (beta + c lam) (gain_design.md, section 4, P = 0)."""
    e = np.exp(-period_s / time_constant)
    b = period_s - time_constant * (1.0 - e)
    alpha, beta = 1.0 + e, e
    cc = time_constant * (1.0 - e) ** 2 - b * e
    return np.roots([1.0, -(alpha - b * lam), beta + cc * lam])


def slow_pole_closed_form(c, *, position_gain_per_s, stiffness_N_per_m, damping,
                          time_constant_s, period_s=None):
    """The slow pole of the modified loop in closed form (docs/full_loop_design.md, section 2).

    With equal T, K_P = k I, P = 0 and one force row, L_q = k P_p + kappa P_f
    (P_p, P_f the orthogonal projectors on the row spaces of J_p and J_f,
    kappa = K_e / D) is symmetric; its eigenvalues on the plane of J_f^T and
    its projection on row(J_p) are the roots of

        lam^2 - (k + kappa) lam + k kappa (1 - c) = 0,

    and every eigenvalue lam of L_q gives the joint pair T s^2 + s + lam = 0
    (continuous) or the sampled pair of gain_design.md section 4 with
    K_e / D replaced by lam. Returns a dict: ``lam_slow`` (the smaller
    root), ``lam_fast``, ``s_slow`` = (-1 + sqrt(1 - 4 T lam_slow)) / (2 T),
    and with ``period_s`` ``z_slow`` (the larger root of the sampled pair of
    lam_slow) and ``s_slow_sampled`` = ln(z_slow) / Ts.
    """
    k, kappa, T = float(position_gain_per_s), float(stiffness_N_per_m) / float(damping), \
        float(time_constant_s)
    c = float(c)
    disc = (k + kappa) ** 2 - 4.0 * k * kappa * (1.0 - c)
    root = np.sqrt(disc)
    lam_slow = 2.0 * k * kappa * (1.0 - c) / ((k + kappa) + root)     # no cancellation
    lam_fast = 0.5 * ((k + kappa) + root)
    out = {"lam_slow": lam_slow, "lam_fast": lam_fast,
           "s_slow": (-1.0 + np.sqrt(complex(1.0 - 4.0 * T * lam_slow))) / (2.0 * T)}
    out["s_slow"] = out["s_slow"].real if abs(out["s_slow"].imag) < 1e-15 else out["s_slow"]
    if period_s is not None:
        z = _sampled_pair_roots(lam_slow, T, period_s)
        z_slow = z[np.argmax(np.abs(z))]
        out["z_slow"] = complex(z_slow)
        out["s_slow_sampled"] = complex(np.log(complex(z_slow)) / period_s)
    return out


def _double_pole_gain(time_constant, period_s):
    """lam of the sampled pair's double real pole (gain_design.md section 4, P = 0)."""
    e = np.exp(-period_s / time_constant)
    b = period_s - time_constant * (1.0 - e)
    alpha, beta = 1.0 + e, e
    cc = time_constant * (1.0 - e) ** 2 - b * e
    qa, qb, qc = b * b, -(2.0 * alpha * b + 4.0 * cc), alpha * alpha - 4.0 * beta
    return (-qb - np.sqrt(qb * qb - 4.0 * qa * qc)) / (2.0 * qa)


def slow_pole_bound(c, *, position_gain_per_s, time_constant_s, period_s=None):
    """The rate no D can give the slow pole (docs/full_loop_design.md, section 3).

    lam_slow < k (1 - c) for every kappa = K_e / D > 0 and tends to it as
    D -> 0. The slow pole's rate r(lam) is increasing in lam up to the
    pair's double-pole gain (continuous: 1 / (4 T); sampled: the smaller
    root of gain_design.md's discriminant, 6.06 1/s at T = 0.03 s,
    Ts = 0.04 s) and constant (continuous) or decreasing (sampled) beyond, so

        continuous:  rate < (1 - sqrt(1 - 4 T min(k (1 - c), 1/(4T)))) / (2 T)   (>= k (1 - c))
        sampled:     rate < -ln z_slow(min(k (1 - c), lam_double)) / Ts

    Returns a dict ``lam_bound`` = k (1 - c), ``rate_bound_continuous_per_s``,
    and with ``period_s`` ``rate_bound_sampled_per_s`` and ``lam_double``.
    (The suprema are approached only as D -> 0, where the sampled loop is
    unstable: ``design_full_loop_damping`` finds the best stable D.)
    """
    k, T = float(position_gain_per_s), float(time_constant_s)
    lam = k * (1.0 - float(c))
    lam_c = min(lam, 1.0 / (4.0 * T))
    out = {"lam_bound": lam,
           "rate_bound_continuous_per_s": float((1.0 - np.sqrt(1.0 - 4.0 * T * lam_c))
                                                / (2.0 * T))}
    if period_s is not None:
        lam_double = float(_double_pole_gain(T, period_s))
        z = _sampled_pair_roots(min(lam, lam_double), T, period_s)
        out["rate_bound_sampled_per_s"] = float(-np.log(np.abs(z).max()) / period_s)
        out["lam_double"] = lam_double
    return out


# --------------------------------------------------------------------------
# Design of D on the full loop


@dataclass
class FullLoopDesign:
    """Outcome of :func:`design_full_loop_damping`.

    ``D_N_s_per_m``: the chosen D per force row; ``loop``: the FullLoop with
    it; ``objective``, ``target_damping_ratio``; ``target_met``: every pole
    that moves with D has at least the target damping ratio;
    ``decay_rate_per_s``: the whole loop's (sampled when ``domain`` is
    "discrete"); ``min_damping_ratio``: the smallest of the poles that move
    with D; ``scan``: (D grid, decay rate, min damping ratio) of the search;
    ``note``: what limited the design.
    """

    D_N_s_per_m: list
    loop: FullLoop
    objective: str
    domain: str
    target_damping_ratio: float
    target_met: bool
    decay_rate_per_s: float
    min_damping_ratio: float
    scan: dict
    note: str = ""

    def to_dict(self):
        return {"D_N_s_per_m": [float(v) for v in self.D_N_s_per_m], "objective": self.objective,
                "domain": self.domain, "target_damping_ratio": self.target_damping_ratio,
                "target_met": bool(self.target_met), "decay_rate_per_s": self.decay_rate_per_s,
                "min_damping_ratio": self.min_damping_ratio, "note": self.note,
                "loop": self.loop.to_dict()}


def _poles(loop, domain):
    return loop.discrete_poles if domain == "discrete" else loop.continuous_poles


def _zetas(poles, domain, period_s):
    if domain == "discrete":
        s = _discrete_to_s(poles, period_s)
        out = np.array([_zeta_of(v) for v in s])
        out[(np.abs(poles.imag) < 1e-12) & (poles.real <= 0)] = 0.0
        return out
    return np.array([_zeta_of(v) for v in poles])


def _rate_and_zeta(loop, domain, loop_perturbed=None):
    """(decay rate of the whole loop, smallest damping ratio of the poles that move with D).

    The poles that do not move when D changes by 1 % (the position loop's own
    modes) are excluded from the damping ratio: no D can change them.
    """
    poles = _poles(loop, domain)
    if domain == "discrete":
        rate = -np.log(np.abs(poles).max()) / loop.period_s
    else:
        rate = -poles.real.max()
    zetas = _zetas(poles, domain, loop.period_s)
    if loop_perturbed is not None:
        other = _poles(loop_perturbed, domain)
        moved = np.array([np.min(np.abs(other - p)) > 1e-7 * max(1.0, abs(p)) for p in poles])
        if moved.any():
            zetas = zetas[moved]
    return float(rate), float(np.nanmin(zetas))


def design_full_loop_damping(J, *, time_constants_s, force_directions, task_directions,
                             stiffness_N_per_m, position_gain_per_s, velocity_feedback=0.0,
                             variant="modified", period_s=None, target_damping_ratio=None,
                             D_range=(1.0, 1e4), points=241):
    """D (one common value on every force row) that is best for the WHOLE loop.

    objective (fixed by ``target_damping_ratio``):

    * None: maximize the decay rate of the whole loop, i.e. minimize the
      spectral radius of the sampled reduced loop (``period_s`` given) or
      maximize -max Re s (continuous). On a coupled loop this balances the
      slow coupled pole against the fast pair and leaves the pair lightly damped.
    * a ratio delta: the fastest D whose poles that move with D (the force
      loop's and the coupled ones; the position loop's own modes are fixed by
      K_P and T_VR) all have at least damping ratio delta (sampled: of
      s = ln z / Ts). If no D in ``D_range`` reaches delta, ``target_met`` is
      False and the design is the fastest D that reaches the best ratio found
      on the grid less 0.05 (said in ``note``).

    Searched on a log grid of ``points`` values over ``D_range`` (N s/m), then
    refined by a bounded scalar search between the grid neighbours.
    """
    domain = "discrete" if period_s is not None else "continuous"
    m_f = len(force_directions)

    def loop_of(D):
        return full_loop(J, time_constants_s=time_constants_s, force_directions=force_directions,
                         task_directions=task_directions, damping=np.full(m_f, D),
                         stiffness_N_per_m=stiffness_N_per_m,
                         position_gain_per_s=position_gain_per_s,
                         velocity_feedback=velocity_feedback, variant=variant, period_s=period_s)

    def evaluate(D):
        return _rate_and_zeta(loop_of(D), domain, loop_of(D * 1.01))

    grid = np.geomspace(D_range[0], D_range[1], points)
    rates, zetas = np.array([evaluate(D) for D in grid]).T
    note = ""
    if target_damping_ratio is None:
        objective, delta = "decay_rate", None
        note = "fastest whole-loop decay"
    else:
        objective, delta = "decay_rate_at_damping_ratio", float(target_damping_ratio)
        if not np.any(zetas >= delta - 1e-9):
            reachable = float(zetas.max())
            note = (f"no D in {list(D_range)} gives damping ratio {delta:g} (best on the grid "
                    f"{reachable:.3f}); designed for {reachable - 0.05:.3f}")
            delta = reachable - 0.05
        else:
            note = f"fastest D with damping ratio >= {delta:g} on every pole that moves with D"

    def score(D):
        rate, zeta = evaluate(D)
        return -rate if delta is None else -rate + 1e3 * max(0.0, delta - zeta)

    values = -rates if delta is None else -rates + 1e3 * np.maximum(0.0, delta - zetas)
    i = int(np.argmin(values))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, points - 1)]
    res = minimize_scalar(lambda u: score(np.exp(u)), bounds=(np.log(lo), np.log(hi)),
                          method="bounded", options={"xatol": 1e-10})
    D_best = float(np.exp(res.x)) if res.fun <= values[i] else float(grid[i])
    loop = loop_of(D_best)
    rate, zeta = evaluate(D_best)
    met = target_damping_ratio is not None and zeta >= float(target_damping_ratio) - 1e-6
    return FullLoopDesign(D_N_s_per_m=[D_best] * m_f, loop=loop, objective=objective,
                          domain=domain, target_damping_ratio=target_damping_ratio,
                          target_met=bool(met), decay_rate_per_s=rate, min_damping_ratio=zeta,
                          scan={"D": grid, "decay_rate_per_s": rates, "min_damping_ratio": zetas},
                          note=note)


def one_d_promise(J, *, time_constants_s, force_directions, task_directions, stiffness_N_per_m,
                  position_gain_per_s, damping_ratio=1.0, velocity_feedback=0.0,
                  variant="modified", period_s=None, rate_tolerance=0.1):
    """What the 1-D rule promises and what the full loop delivers with its D.

    The 1-D rule (``design.design_force_damping``) promises, per force row,
    the pole pair of the reduced loop at ``damping_ratio`` (delta = 1: a
    double pole). Delivered: the full loop's poles with that D. The promise
    is kept when the full loop's slowest non-structural pole decays at least
    ``(1 - rate_tolerance)`` times as fast as the promised pair's slower pole
    AND every pole that moves with D has at least ``damping_ratio - 0.05``
    (sampled: of ln z / Ts; the position loop's own modes are not the
    rule's business). Returns a dict with both, ``promise_kept`` and a sentence.
    """

    m_f = len(force_directions)
    result = design_force_damping(J=J, time_constants_s=time_constants_s,
                                  stiffness_N_per_m=stiffness_N_per_m,
                                  damping_ratio=damping_ratio,
                                  velocity_feedback=velocity_feedback,
                                  force_directions=force_directions,
                                  task_directions=task_directions, period_s=period_s)
    D = np.asarray(result.D_N_s_per_m, dtype=float)

    def loop_of(D):
        return full_loop(J, time_constants_s=time_constants_s, force_directions=force_directions,
                         task_directions=task_directions, damping=D,
                         stiffness_N_per_m=stiffness_N_per_m,
                         position_gain_per_s=position_gain_per_s,
                         velocity_feedback=velocity_feedback, variant=variant, period_s=period_s)

    loop = loop_of(D)
    domain = "discrete" if period_s is not None else "continuous"
    if domain == "discrete":
        promised = np.asarray(result.discrete_poles)
        promised_rate = float(-np.log(np.abs(promised).max()) / period_s)
    else:
        promised = np.asarray(result.continuous_poles)
        promised_rate = float(-promised.real.max())
    delivered_rate, delivered_zeta = _rate_and_zeta(loop, domain, loop_of(D * 1.01))
    target = float(np.min(np.atleast_1d(damping_ratio)))
    kept = bool(delivered_rate >= (1.0 - rate_tolerance) * promised_rate
                and delivered_zeta >= target - 0.05)
    slow = loop.slow_pole_z if domain == "discrete" else loop.slow_pole
    sentence = (f"1-D rule: D = {', '.join(f'{v:.4g}' for v in D)}, promised slowest rate "
                f"{promised_rate:.3g} 1/s at damping ratio {target:g}; full loop: slowest rate "
                f"{delivered_rate:.3g} 1/s (pole {slow:.4g}), smallest damping ratio "
                f"{delivered_zeta:.3f}, coupling c = "
                f"{np.array2string(np.linalg.eigvals(loop.coupling).real, precision=3)}: "
                + ("promise kept" if kept else "promise NOT kept"))
    return {"D_N_s_per_m": D.tolist(), "domain": domain, "promised_poles": promised,
            "promised_rate_per_s": promised_rate, "delivered_rate_per_s": delivered_rate,
            "delivered_min_damping_ratio": delivered_zeta, "loop": loop, "promise_kept": kept,
            "summary": sentence}


# --------------------------------------------------------------------------
# Over postures


@dataclass
class CouplingMap:
    """c and the slow pole of the full loop over a set of postures of one arm."""

    arm: str
    postures: np.ndarray
    coupling: np.ndarray            # (N,) largest eigenvalue of c
    slow_pole_per_s: np.ndarray     # (N,) continuous slow pole (complex)
    slow_pole_z: np.ndarray         # (N,) sampled slow pole (complex) or None
    smallest_singular_value: np.ndarray
    settings: dict

    def summary(self):
        c = self.coupling
        out = {"arm": self.arm, "postures": int(c.size),
               "coupling_min": float(c.min()), "coupling_median": float(np.median(c)),
               "coupling_max": float(c.max()),
               "slow_rate_median_per_s": float(np.median(-self.slow_pole_per_s.real))}
        if self.slow_pole_z is not None:
            rate = -np.log(np.abs(self.slow_pole_z)) / self.settings["period_s"]
            out["sampled_slow_rate_median_per_s"] = float(np.median(rate))
            out["sampled_slow_rate_min_per_s"] = float(rate.min())
        return out


def coupling_map(jacobian, postures, *, arm, time_constants_s, force_directions, task_directions,
                 damping, stiffness_N_per_m, position_gain_per_s, velocity_feedback=0.0,
                 variant="modified", period_s=None, min_singular_value=0.03):
    """c and the slow pole over postures, vectorized (batched pinv, SVD and eigvals).

    ``jacobian(q)`` for q (N, n) returns (N, 6, n) (e.g. ``PlantKinematics.tcp_jacobian``).
    Postures whose task Jacobian has a singular value below
    ``min_singular_value`` are dropped (as ``analyze`` does).
    """
    task, idx_f, idx_p = _rows(task_directions, force_directions)
    postures = np.asarray(postures, dtype=float)
    J = _task_matrix(jacobian(postures), task)
    sv = np.linalg.svd(J, compute_uv=False)[:, -1]
    keep = sv >= min_singular_value
    J, postures, sv = J[keep], postures[keep], sv[keep]
    n = J.shape[-1]
    m_f = len(idx_f)
    t, k_p, d, P, K = _loop_gains(time_constants_s, position_gain_per_s, damping,
                                  velocity_feedback, stiffness_N_per_m, n, m_f)
    c = coupling(J, force_directions=force_directions, task_directions=task)
    c_max = np.linalg.eigvals(c).real.max(axis=-1)
    L = _feedback(J, idx_f, idx_p, t, k_p, d, K, P, variant)
    mats = _matrices(J, L, t, period_s)
    s = np.linalg.eigvals(mats["continuous_reduced"])
    slow_s = s[np.arange(s.shape[0]), np.argmax(s.real, axis=-1)]
    slow_z = None
    if period_s is not None:
        z = np.linalg.eigvals(mats["discrete_reduced"])
        slow_z = z[np.arange(z.shape[0]), np.argmax(np.abs(z), axis=-1)]
    settings = {"time_constants_s": t.tolist(), "position_gain_per_s": k_p.tolist(),
                "damping": d.tolist(), "stiffness_N_per_m": np.diag(K).tolist(),
                "variant": variant, "period_s": period_s, "force_directions": list(force_directions),
                "task_directions": task, "min_singular_value": min_singular_value}
    return CouplingMap(arm=arm, postures=postures, coupling=c_max, slow_pole_per_s=slow_s,
                       slow_pole_z=slow_z, smallest_singular_value=sv, settings=settings)


def analyze_sampling(kinematics, q0, *, samples=200, seed=0, margin_rad=0.3):
    """The postures ``hybrid-sim analyze`` samples: q0, then ``samples`` uniform ones inside
    the limits less ``margin_rad`` (``numpy.random.default_rng(seed)``), shape (samples + 1, n)."""
    return np.vstack([np.asarray(q0, dtype=float),
                      kinematics.random_postures(samples, margin_rad=margin_rad, seed=seed)])


def tool_down_postures(kinematics, count, *, seed=0, margin_rad=0.3, iterations=40,
                       tolerance_rad=1e-8):
    """Random postures with the tool pointing straight down (-z of W), inside the limits.

    Uniform samples inside the limits (less ``margin_rad``) are pulled onto
    ``z_tool = -e_z`` by batched damped Gauss-Newton steps on the two
    tilt components (the rotation about the vertical stays free); samples
    that do not converge or leave the limits are dropped. Returns (N', n).
    """
    q = kinematics.random_postures(count, margin_rad=margin_rad, seed=seed)
    target = np.array([0.0, 0.0, -1.0])
    for _ in range(iterations):
        X = kinematics.tcp_pose(q)
        z = X[:, :3, 2]
        err = np.cross(z, target)                 # rotation vector (small angle) z -> target
        Jw = kinematics.tcp_jacobian(q)[:, :3, :]
        JJt = Jw @ np.swapaxes(Jw, 1, 2) + 1e-6 * np.eye(3)
        q = q + (np.swapaxes(Jw, 1, 2) @ np.linalg.solve(JJt, err[:, :, None]))[:, :, 0]
    z = kinematics.tcp_pose(q)[:, :3, 2]
    ok = np.linalg.norm(z - target, axis=1) < tolerance_rad
    ok &= np.all((q > kinematics.position_lower_rad + 0.05)
                 & (q < kinematics.position_upper_rad - 0.05), axis=1)
    return q[ok]
