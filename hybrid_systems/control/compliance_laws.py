"""Admittance and impedance control at the velocity interface (pure NumPy).

Both laws output a joint velocity reference q'_r for the velocity-controlled
arm of eq. (6), ``T_VR q'' + q' = q'_r``, like the hybrid laws of
:mod:`hybrid_systems.control.laws`, and take the same inputs. Derivations and
design rules: docs/compliance_controllers.md. Conventions as everywhere
(docs/conventions.md): task rows in Drake's spatial order ``[rx ry rz x y z]``;
``f_ext``, ``f_d`` are the wrench the TOOL EXERTS ON THE ENVIRONMENT, so the
force that drives the compliant frame is ``f_e = f_d - f_ext`` (pressing down,
f_ext_z < 0, drives the tool up).

Admittance (the paper's Remark 3: ``(S_perp J)^+ -> J^+``)
----------------------------------------------------------
Per task row i a virtual mass-damper-spring, state ``(e_i, w_i)`` = offset of
the compliant frame from the reference and its rate::

    M e'' + B e' + K e = f_e                      compliant rows
    M w'  + B w        = f_e,  e := x - x_d       force rows (selection = 1)
    e = w = 0                                     position rows

integrated exactly over Ts with f_e held (zero-order hold), and the command

    q'_r = K_P J^+ c + J^+ v + (I - J^+ J) zeta,
    c = x_e + e (compliant), 0 (force), x_e (position);   x_e = x_d - x
    v = w (compliant, force), 0 (position)   [+ x'_d in non-force rows with feed-forward]

(e, w after the update: the force sampled at t_k acts at once). Since
``J J^+ = I``, with equal K_P and T_VR every Cartesian row is decoupled:
``T x'' + x' = k c + v``. In free space the compliant frame x_c = x_d + e
moves with exactly the virtual dynamics and the arm follows it through the
position loop.

Impedance
---------
Target per row: ``M (x'' - x_d'') + B (x' - x_d') + K (x - x_d) = f_e`` (K = 0
in force rows). With the Cartesian lag ``x'' = Lambda (u - x')``,
``Lambda = J T^-1 J^+`` (exactly ``T^-1 I`` for equal time constants), the
command that makes the closed loop the target (x_d'' = 0) is

    u = x' + Lambda^-1 M^-1 (f_e + B (x_d' - x') + K x_e),   q'_r = J^+ u + (I - J^+ J) zeta.

With ``M = T B / (1 + P)`` it is the paper's force law ``u = -P x' + D^-1
f_e (+ K/D x_e)`` with ``D = B / (1 + P)``.
"""

import math

import numpy as np
from scipy.linalg import expm
from scipy.optimize import brentq, minimize_scalar

from hybrid_systems.control import pinv
from hybrid_systems.control.defaults import default_position_gain_per_s
from hybrid_systems.errors import ConfigError, DimensionError

__all__ = [
    "ROW_POSITION",
    "ROW_COMPLIANT",
    "ROW_FORCE",
    "row_modes",
    "mass_damper_spring_zoh",
    "mass_damper_zoh",
    "AdmittanceDiscretization",
    "admittance_discretization",
    "admittance_update",
    "admittance_velocity_command",
    "impedance_velocity_command",
    "cartesian_lag_matrix",
    "lag_zoh",
    "least_damping_ratio",
    "admittance_force_row_loop",
    "admittance_compliant_row_loop",
    "impedance_row_loop",
    "ideal_admittance_damping",
    "impedance_damping_continuous",
    "design_admittance_damping",
    "design_impedance_damping",
]

#: Row kinds of the admittance law.
ROW_POSITION, ROW_COMPLIANT, ROW_FORCE = 0, 1, 2


def row_modes(compliant_mask, selection):
    """Kind of each task row: force where ``selection`` is 1, else compliant
    where ``compliant_mask`` is true, else position."""
    sel = np.asarray(selection, dtype=float) > 0.5
    comp = np.asarray(compliant_mask, dtype=bool)
    if sel.shape != comp.shape:
        raise DimensionError(f"selection {sel.shape} and compliant mask {comp.shape} differ")
    return np.where(sel, ROW_FORCE, np.where(comp, ROW_COMPLIANT, ROW_POSITION))


# --------------------------------------------------------------------------
# Exact discretization of the virtual dynamics


def mass_damper_spring_zoh(mass, damping, stiffness, period_s):
    """Exact ZOH discretization of ``M e'' + B e' + K e = f`` over ``period_s``.

    Returns ``(Phi, Gamma)``, (2, 2) and (2,), with
    ``[e; w](k+1) = Phi [e; w](k) + Gamma f(k)`` (f held over the period),
    from the matrix exponential of the augmented system ``[[A, b], [0, 0]] Ts``,
    ``A = [[0, 1], [-K/M, -B/M]]``, ``b = [0, 1/M]``.
    """
    if not (mass > 0 and damping >= 0 and stiffness >= 0 and period_s > 0):
        raise ConfigError("need mass > 0, damping >= 0, stiffness >= 0, period > 0",
                          field="admittance", value=(mass, damping, stiffness, period_s))
    aug = np.zeros((3, 3))
    aug[0, 1] = 1.0
    aug[1, 0] = -stiffness / mass
    aug[1, 1] = -damping / mass
    aug[1, 2] = 1.0 / mass
    E = expm(aug * period_s)
    return E[:2, :2].copy(), E[:2, 2].copy()


def mass_damper_zoh(mass, damping, period_s):
    """Exact ZOH of ``M w' + B w = f``: ``w(k+1) = a w(k) + g f(k)``.

    ``a = exp(-B Ts / M)``, ``g = (1 - a) / B`` (``Ts / M`` for B = 0).
    """
    if not (mass > 0 and damping >= 0 and period_s > 0):
        raise ConfigError("need mass > 0, damping >= 0, period > 0", field="admittance",
                          value=(mass, damping, period_s))
    if damping == 0.0:
        return 1.0, period_s / mass
    a = math.exp(-damping * period_s / mass)
    return a, (1.0 - a) / damping


class AdmittanceDiscretization:
    """Per-row ZOH matrices of the admittance at one period (see :func:`admittance_discretization`).

    Attributes: ``Phi`` (m, 2, 2) and ``Gamma`` (m, 2) of the compliant rows'
    mass-damper-spring; ``a``, ``g`` (m,) of the force rows' mass-damper.
    """

    __slots__ = ("Phi", "Gamma", "a", "g", "entries")

    def __init__(self, Phi, Gamma, a, g):
        self.Phi, self.Gamma, self.a, self.g = Phi, Gamma, a, g
        # The per-row entries the update multiplies (views, taken once, not per sample):
        # Phi[..., 0, 0], Phi[..., 0, 1], Gamma[..., 0], Phi[..., 1, 0], Phi[..., 1, 1],
        # Gamma[..., 1].
        self.entries = (Phi[..., 0, 0], Phi[..., 0, 1], Gamma[..., 0],
                        Phi[..., 1, 0], Phi[..., 1, 1], Gamma[..., 1])


def admittance_discretization(mass, damping, stiffness, period_s):
    """ZOH matrices for every task row (vectors of length m; see the two ZOH functions)."""
    mass = np.asarray(mass, float)
    damping = np.asarray(damping, float)
    stiffness = np.asarray(stiffness, float)
    m = mass.size
    if damping.shape != (m,) or stiffness.shape != (m,):
        raise DimensionError(f"mass, damping, stiffness must have the same shape ({m},); got "
                             f"{mass.shape}, {damping.shape}, {stiffness.shape}")
    Phi = np.zeros((m, 2, 2))
    Gamma = np.zeros((m, 2))
    a = np.zeros(m)
    g = np.zeros(m)
    for i in range(m):
        Phi[i], Gamma[i] = mass_damper_spring_zoh(mass[i], damping[i], stiffness[i], period_s)
        a[i], g[i] = mass_damper_zoh(mass[i], damping[i], period_s)
    return AdmittanceDiscretization(Phi, Gamma, a, g)


def admittance_update(offset, rate, pose_error, force_error, modes, discretization):
    """One sample of the virtual dynamics; returns the new ``(offset, rate)`` (m,) each.

    compliant rows: ``[e; w] <- Phi [e; w] + Gamma f_e``;
    force rows: ``w <- a w + g f_e`` and ``e <- -x_e = x - x_d`` (so a return to
    compliance starts at the current pose: bumpless);
    position rows: ``e = w = 0``.

    Elementwise over rows, so it also steps a batch: arrays of shape (N, m)
    with a discretization whose ``Phi`` is (N, m, 2, 2) and ``Gamma``, ``a``,
    ``g`` (N, m) (the reduced model, analysis.reduced_model, steps every point
    of a sweep with this one function).
    """
    e = np.asarray(offset, float)
    w = np.asarray(rate, float)
    x_e = np.asarray(pose_error, float)
    f_e = np.asarray(force_error, float)
    d = discretization
    if e.ndim == 1 and np.ndim(modes) == 1 and d.a.ndim == 1:
        return _admittance_update_rows(e, w, x_e, f_e, _row_kinds(modes), d)
    # Every row's compliant and force update (a few 6-vector operations), then the
    # one its kind asks for: cheaper than masking the (m, 2, 2) matrices.
    p00, p01, g0, p10, p11, g1 = d.entries
    e_comp = p00 * e + p01 * w + g0 * f_e
    w_comp = p10 * e + p11 * w + g1 * f_e
    w_force = d.a * w + d.g * f_e
    comp = modes == ROW_COMPLIANT
    force = modes == ROW_FORCE
    e_new = np.where(comp, e_comp, np.where(force, -x_e, 0.0))
    w_new = np.where(comp, w_comp, np.where(force, w_force, 0.0))
    return e_new, w_new


class _RowKinds:
    """The rows of each kind of one :func:`row_modes` pattern (m,), as pickers (a
    slice when contiguous, else a read-only index array) and counts; built once
    per pattern (:func:`_row_kinds`)."""

    __slots__ = ("compliant", "force", "position", "compliant_count", "force_count",
                 "position_count")

    def __init__(self, modes):
        for name, kind in (("compliant", ROW_COMPLIANT), ("force", ROW_FORCE),
                           ("position", ROW_POSITION)):
            rows = pinv._index_array([i for i, mode in enumerate(modes) if mode == kind])
            setattr(self, name, pinv._picker(rows))
            setattr(self, f"{name}_count", int(rows.size))


_ROW_KINDS = {}


def _row_kinds(modes):
    """The :class:`_RowKinds` of a 1-D modes array (cached by its values)."""
    key = tuple(np.asarray(modes).tolist())
    kinds = _ROW_KINDS.get(key)
    if kinds is None:
        kinds = _RowKinds(key)
        if len(_ROW_KINDS) < 256:
            _ROW_KINDS[key] = kinds
    return kinds


def _admittance_update_rows(e, w, x_e, f_e, kinds, d):
    """:func:`admittance_update` of one sample (1-D rows): each row's update of its
    own kind only, on the rows of that kind (the same operations on the same
    values as the element-wise form, without computing and discarding the others)."""
    m = e.shape[0]
    e_new = np.zeros(m)
    w_new = np.zeros(m)
    if kinds.compliant_count:
        rows = kinds.compliant
        p00, p01, g0, p10, p11, g1 = d.entries
        e_c, w_c, f_c = e[rows], w[rows], f_e[rows]
        e_new[rows] = p00[rows] * e_c + p01[rows] * w_c + g0[rows] * f_c
        w_new[rows] = p10[rows] * e_c + p11[rows] * w_c + g1[rows] * f_c
    if kinds.force_count:
        rows = kinds.force
        e_new[rows] = -x_e[rows]
        w_new[rows] = d.a[rows] * w[rows] + d.g[rows] * f_e[rows]
    return e_new, w_new


def _pinv_factors(J, pinv_damping, manipulability_threshold):
    # The hot-path factorization of the hybrid laws (Cholesky when exact and safe, else SVD).
    return pinv._fast_factors(J, pinv_damping, manipulability_threshold)


def _null_space_term(J, factors, zeta):
    zeta = np.asarray(zeta, float)
    if zeta.shape != (J.shape[1],):
        raise DimensionError(f"null_space_vector must have shape ({J.shape[1]},); got {zeta.shape}")
    return zeta - pinv._pinv_apply(factors, J @ zeta)


def admittance_velocity_command(*, jacobian, pose_error, offset, rate, modes, position_gain,
                                null_space_vector=None, reference_velocity=None,
                                pinv_damping=0.0, manipulability_threshold=0.0,
                                validate=True):
    """q'_r of the admittance law (module docstring), from the UPDATED virtual state.

    Parameters
    ----------
    jacobian : (m, n) J in the task frame.
    pose_error : (m,) x_e = x_d - x.
    offset, rate : (m,) e, w after :func:`admittance_update`.
    modes : (m,) :func:`row_modes`.
    position_gain : (n,) K_P, 1/s.
    null_space_vector : (n,) zeta or None.
    reference_velocity : (m,) x'_d fed forward in the non-force rows, or None.
    validate : check the shapes (the controller system passes False: its
        arrays have them by construction).

    Returns q'_r (n,).
    """
    J = np.asarray(jacobian, float)
    m, n = J.shape
    x_e = np.asarray(pose_error, float)
    if validate:
        for name, arr in (("pose_error", x_e), ("offset", offset), ("rate", rate),
                          ("modes", modes)):
            if np.shape(arr) != (m,):
                raise DimensionError(f"{name} must have shape ({m},); got {np.shape(arr)}")
    kp = np.asarray(position_gain, float)
    if validate and kp.shape != (n,):
        raise DimensionError(f"position_gain must have shape ({n},); got {kp.shape}")
    c, v = _admittance_targets(x_e, np.asarray(offset, float), np.asarray(rate, float),
                               _row_kinds(modes))
    if reference_velocity is not None:
        ff = np.array(reference_velocity, dtype=float)
        ff[_row_kinds(modes).force] = 0.0
        v = v + ff
    factors = _pinv_factors(J, pinv_damping, manipulability_threshold)
    q_r = kp * pinv._pinv_apply(factors, c) + pinv._pinv_apply(factors, v)
    if null_space_vector is not None:
        q_r = q_r + _null_space_term(J, factors, null_space_vector)
    return q_r


def _admittance_targets(x_e, offset, rate, kinds):
    """(c, v) of :func:`admittance_velocity_command`: c = x_e + e (compliant rows),
    0 (force rows), x_e (position rows); v = w, 0 in the position rows. Each row
    takes the value of its kind (what selecting among all three would give)."""
    c = x_e.copy()
    if kinds.force_count:
        c[kinds.force] = 0.0
    if kinds.compliant_count:
        rows = kinds.compliant
        c[rows] = x_e[rows] + offset[rows]
    v = rate.copy()
    if kinds.position_count:
        v[kinds.position] = 0.0
    return c, v


def cartesian_lag_matrix(J, time_constants_s):
    """Lambda = J T^-1 J^+ (m x m): the Cartesian lag ``x'' = Lambda (u - x')``.

    Exact for equal time constants (``T^-1 I``); otherwise valid for joint
    motion in the row space of J.
    """
    J = np.asarray(J, float)
    T = np.asarray(time_constants_s, float)
    if T.shape != (J.shape[1],):
        raise DimensionError(f"time_constants_s must have shape ({J.shape[1]},); got {T.shape}")
    return J @ (np.linalg.pinv(J) / T[:, None])


def impedance_velocity_command(*, jacobian, pose_error, force_measured, force_desired,
                               joint_velocity, selection, mass, damping, stiffness,
                               time_constants_s, null_space_vector=None, reference_velocity=None,
                               pinv_damping=0.0, manipulability_threshold=0.0):
    """q'_r of the impedance law (module docstring).

    ``u = x' + Lambda^-1 M^-1 (f_e + B (x'_d - x') + K_s x_e)``, ``q'_r = J^+ u + N zeta``,
    with x' = J q', K_s = K with zeros in the force rows (selection 1), x'_d = 0
    unless given. ``mass``, ``damping``, ``stiffness`` are (m,) diagonals (kg,
    N s/m, N/m; rotational rows kg m^2, N m s/rad, N m/rad).
    """
    J = np.asarray(jacobian, float)
    m, n = J.shape
    arrays = {}
    for name, value, size in (("pose_error", pose_error, m), ("force_measured", force_measured, m),
                              ("force_desired", force_desired, m),
                              ("joint_velocity", joint_velocity, n), ("selection", selection, m),
                              ("mass", mass, m), ("damping", damping, m),
                              ("stiffness", stiffness, m)):
        arr = np.asarray(value, float)
        if arr.shape != (size,):
            raise DimensionError(f"{name} must have shape ({size},); got {arr.shape}")
        arrays[name] = arr
    if np.any(arrays["mass"] <= 0):
        raise ConfigError("impedance mass must be > 0", field="mass", value=arrays["mass"].tolist())
    xdot = J @ arrays["joint_velocity"]
    K = np.where(arrays["selection"] > 0.5, 0.0, arrays["stiffness"])
    f_e = arrays["force_desired"] - arrays["force_measured"]
    rel = -xdot if reference_velocity is None else (np.asarray(reference_velocity, float) - xdot)
    accel = (f_e + arrays["damping"] * rel + K * arrays["pose_error"]) / arrays["mass"]
    T = np.asarray(time_constants_s, float)
    if T.shape != (n,):
        raise DimensionError(f"time_constants_s must have shape ({n},); got {T.shape}")
    factors = _pinv_factors(J, pinv_damping, manipulability_threshold)
    if np.all(T == T[0]):
        u = xdot + T[0] * accel
    else:
        u = xdot + np.linalg.solve(cartesian_lag_matrix(J, T), accel)
    q_r = pinv._pinv_apply(factors, u)
    if null_space_vector is not None:
        q_r = q_r + _null_space_term(J, factors, null_space_vector)
    return q_r


# --------------------------------------------------------------------------
# One-direction closed loops (design models)


def lag_zoh(time_constant_s, period_s):
    """ZOH of the lag ``a v' + v = u``, ``x' = v``: ``[x; v]+ = Ad [x; v] + Bd u``."""
    a = float(time_constant_s)
    e = math.exp(-period_s / a)
    Ad = np.array([[1.0, a * (1.0 - e)], [0.0, e]])
    Bd = np.array([period_s - a * (1.0 - e), 1.0 - e])
    return Ad, Bd


def least_damping_ratio(poles, period_s=None):
    """Smallest damping ratio ``-Re s / |s|`` over the poles (1 for a stable real pole).

    Discrete poles (``period_s`` given) are mapped by ``s = ln z / Ts`` (a
    negative real z maps to an oscillation at the Nyquist frequency). A pole at
    s = 0 (z = 1) is a free integrator: ratio 0. Unstable poles give < 0.
    """
    p = np.asarray(poles, dtype=complex)
    if period_s is not None:
        # z = 0 (a deadbeat pole, e.g. a virtual mass -> 0) is infinitely fast
        # and well damped: drop it.
        p = p[np.abs(p) > 1e-300]
        if p.size == 0:
            return 1.0
        p = np.log(p) / period_s
    mag = np.abs(p)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(mag > 0, -p.real / np.where(mag > 0, mag, 1.0), 0.0)
    ratio = np.where(np.isfinite(ratio), ratio, -1.0)
    return float(ratio.min())


def admittance_force_row_loop(*, mass_kg, damping_N_s_per_m, env_stiffness_N_per_m,
                              time_constant_s, period_s=None):
    """Closed loop of one force row of the admittance against a spring K_e.

    States ``[x, v, w]`` (tool penetration, its rate, virtual velocity)::

        x' = v,  T v' + v = u,  u = w,  M w' + B w = -K_e x          (continuous)

    characteristic polynomial ``M T s^3 + (M + B T) s^2 + B s + K_e``. Sampled:
    ``w(k+1) = a w(k) - g K_e x(k)``, ``u_k = w(k+1)``, the lag by ZOH.

    Returns ``(A, Phi)``: continuous (3, 3) matrix and discrete (3, 3) matrix
    (None without ``period_s``).
    """
    M, B, Ke, T = (float(mass_kg), float(damping_N_s_per_m), float(env_stiffness_N_per_m),
                   float(time_constant_s))
    A = np.array([[0.0, 1.0, 0.0], [0.0, -1.0 / T, 1.0 / T], [-Ke / M, 0.0, -B / M]])
    if period_s is None:
        return A, None
    a, g = mass_damper_zoh(M, B, period_s)
    w_row = np.array([-g * Ke, 0.0, a])
    Ad, Bd = lag_zoh(T, period_s)
    Phi = np.zeros((3, 3))
    Phi[:2, :2] = Ad
    Phi[:2] += np.outer(Bd, w_row)
    Phi[2] = w_row
    return A, Phi


def admittance_compliant_row_loop(*, mass_kg, damping_N_s_per_m, stiffness_N_per_m,
                                  env_stiffness_N_per_m, time_constant_s, position_gain_per_s,
                                  period_s=None):
    """Closed loop of one compliant row: states ``[x, v, e, w]``, x_d = 0::

        x' = v,  T v' + v = u,  u = w + k (e - x),  M e'' + B e' + K e = -K_e x,

    characteristic polynomial ``(M s^2 + B s + K)(T s^2 + s + k) + K_e (s + k)``
    (K_e = 0: the virtual poles and the position loop's, separately). Sampled:
    ``[e; w](k+1) = Phi_a [e; w](k) - Gamma_a K_e x(k)``,
    ``u_k = w(k+1) + k (e(k+1) - x(k))``, the lag by ZOH. Returns ``(A, Phi)``.
    """
    M, B, K, Ke, T, k = (float(mass_kg), float(damping_N_s_per_m), float(stiffness_N_per_m),
                         float(env_stiffness_N_per_m), float(time_constant_s),
                         float(position_gain_per_s))
    A = np.array([[0.0, 1.0, 0.0, 0.0],
                  [-k / T, -1.0 / T, k / T, 1.0 / T],
                  [0.0, 0.0, 0.0, 1.0],
                  [-Ke / M, 0.0, -K / M, -B / M]])
    if period_s is None:
        return A, None
    Phi_a, Gamma_a = mass_damper_spring_zoh(M, B, K, period_s)
    # Rows of the virtual state update in terms of [x, v, e, w].
    ew = np.zeros((2, 4))
    ew[:, 2:] = Phi_a
    ew[:, 0] = -Gamma_a * Ke
    u_row = ew[1] + k * ew[0] - k * np.array([1.0, 0.0, 0.0, 0.0])
    Ad, Bd = lag_zoh(T, period_s)
    Phi = np.zeros((4, 4))
    Phi[:2, :2] = Ad
    Phi[:2] += np.outer(Bd, u_row)
    Phi[2:] = ew
    return A, Phi


def impedance_row_loop(*, mass_kg, damping_N_s_per_m, stiffness_N_per_m, env_stiffness_N_per_m,
                       time_constant_s, period_s=None):
    """Closed loop of one impedance row, states ``[x, v]``, x_d = 0::

        u = v + (T / M) (-(K + K_e) x - B v)       (K_e: the environment, f_ext = K_e x)

    continuous: exactly ``M x'' + B x' + (K + K_e) x = 0``. Sampled (x, v
    sampled, u held, lag by ZOH): ``u_k = alpha v_k - beta x_k``,
    ``alpha = 1 - T B / M``, ``beta = T (K + K_e) / M``. Returns ``(A, Phi)``.
    """
    M, B, K, Ke, T = (float(mass_kg), float(damping_N_s_per_m), float(stiffness_N_per_m),
                      float(env_stiffness_N_per_m), float(time_constant_s))
    A = np.array([[0.0, 1.0], [-(K + Ke) / M, -B / M]])
    if period_s is None:
        return A, None
    alpha = 1.0 - T * B / M
    beta = T * (K + Ke) / M
    Ad, Bd = lag_zoh(T, period_s)
    Phi = Ad + np.outer(Bd, [-beta, alpha])
    return A, Phi


# --------------------------------------------------------------------------
# Design rules


def ideal_admittance_damping(mass_kg, stiffness_N_per_m, env_stiffness_N_per_m, damping_ratio):
    """B for ratio delta when the arm tracks the compliant frame perfectly (T -> 0):
    ``B = 2 delta sqrt(M (K + K_e))``."""
    return 2.0 * damping_ratio * math.sqrt(mass_kg * (stiffness_N_per_m + env_stiffness_N_per_m))


def impedance_damping_continuous(mass_kg, stiffness_N_per_m, env_stiffness_N_per_m,
                                 damping_ratio):
    """Continuous design of the impedance law (exact under eq. (6)):
    ``B = 2 delta sqrt(M (K + K_e))``."""
    return ideal_admittance_damping(mass_kg, stiffness_N_per_m, env_stiffness_N_per_m,
                                    damping_ratio)


def _ratio_of(loop, period_s):
    A, Phi = loop
    if period_s is None:
        return least_damping_ratio(np.linalg.eigvals(A))
    return least_damping_ratio(np.linalg.eigvals(Phi), period_s)


def _refine_peaks(ratio_of_B, grid, values, target):
    """Smallest B at which a grid-local peak of the ratio, maximized between its
    neighbours, reaches ``target``: (lower bracket, B) or None.

    A window of B where the ratio reaches the target can be narrower than the
    grid's step (impedance, M = 1 kg, K_e = 1000 N/m, Ts = 0.04 s: every pole
    real and positive only for B in [60.784, 60.947] N s/m, 0.27 %, between
    two grid points 2.4 % apart). Each local maximum of the sampled ratio is
    therefore refined by a bounded scalar maximization (Brent) between its
    neighbours before the ratio is declared out of reach.
    """

    peaks = [i for i in range(len(grid))
             if (i == 0 or values[i] >= values[i - 1])
             and (i == len(grid) - 1 or values[i] >= values[i + 1])]
    for i in peaks:
        lo_B, hi_B = float(grid[max(i - 1, 0)]), float(grid[min(i + 1, len(grid) - 1)])
        if hi_B <= lo_B:
            continue
        best = minimize_scalar(lambda B: -ratio_of_B(B), bounds=(lo_B, hi_B), method="bounded",
                               options={"xatol": 1e-10 * hi_B, "maxiter": 500})
        if -best.fun >= target:
            return lo_B, float(best.x)
    return None


def _solve_for_damping(ratio_of_B, target, lo, hi, what):
    """Smallest B in [lo, hi] with ratio_of_B(B) = target: bracketed, then root-found.

    A log grid of 400 values brackets the first B at which the ratio reaches
    the target; when no grid point does, every local peak of the grid is
    refined (:func:`_refine_peaks`) so that a narrow window is not stepped
    over. Within the bracket: brentq on ratio - target (target < 1), or
    bisection of the predicate "ratio >= 1" (target 1: the ratio reaches 1
    with an infinite slope where the last complex pair becomes real).
    """
    grid = np.geomspace(lo, hi, 400)
    values = np.array([ratio_of_B(B) for B in grid])
    above = np.flatnonzero(values >= target)
    if above.size and int(above[0]) == 0:
        return float(grid[0])  # already reached at the bottom of the range
    if above.size:
        i = int(above[0])
        if values[i] == target and target < 1.0:
            return float(grid[i])
        lo_B, hi_B = float(grid[i - 1]), float(grid[i])
        # A narrower window below the first grid point that reaches the target?
        earlier = _refine_peaks(ratio_of_B, grid[:i], values[:i], target)
        if earlier is not None:
            lo_B, hi_B = earlier
    else:
        bracket = _refine_peaks(ratio_of_B, grid, values, target)
        if bracket is None:
            raise ConfigError(f"{what}: damping ratio {target} is not reachable for B in "
                              f"[{lo:.3g}, {hi:.3g}] N s/m; the largest reached is "
                              f"{values.max():.4f} at B = {grid[values.argmax()]:.4g}",
                              field="damping_ratio", value=target)
        lo_B, hi_B = bracket
    if target >= 1.0:
        for _ in range(200):
            mid = 0.5 * (lo_B + hi_B)
            if ratio_of_B(mid) >= 1.0 - 1e-12:
                hi_B = mid
            else:
                lo_B = mid
            if hi_B - lo_B <= 1e-13 * hi_B:
                break
        return hi_B
    return float(brentq(lambda B: ratio_of_B(B) - target, lo_B, hi_B, xtol=1e-12, rtol=1e-12))


def design_admittance_damping(*, mass_kg, env_stiffness_N_per_m, time_constant_s, damping_ratio,
                              row="force", stiffness_N_per_m=0.0, position_gain_per_s=None,
                              period_s=None, search_range_N_s_per_m=(1e-2, 1e5)):
    """Virtual damping B of one admittance row for a target damping ratio delta.

    The smallest B at which the least-damped pole of the row's closed loop
    (:func:`admittance_force_row_loop` or :func:`admittance_compliant_row_loop`,
    continuous, or sampled at ``period_s`` with ``s = ln z / Ts``) has ratio
    delta (1 for "all poles real"). ``position_gain_per_s`` (compliant rows)
    defaults to ``1 / (4 T)``. Raises ConfigError when delta is not reached
    (it says the largest ratio reached: the compliant row's double pole of
    the critically damped position loop is split by any K_e > 0, so delta = 1
    is out of reach there).
    """
    if row not in ("force", "compliant"):
        raise ConfigError("unknown row kind", field="row", value=row,
                          allowed=["force", "compliant"])
    if not damping_ratio > 0:
        raise ConfigError("must be > 0", field="damping_ratio", value=damping_ratio)
    k = (float(default_position_gain_per_s(time_constant_s)) if position_gain_per_s is None
         else position_gain_per_s)

    def ratio_of_B(B):
        if row == "force":
            loop = admittance_force_row_loop(mass_kg=mass_kg, damping_N_s_per_m=B,
                                             env_stiffness_N_per_m=env_stiffness_N_per_m,
                                             time_constant_s=time_constant_s, period_s=period_s)
        else:
            loop = admittance_compliant_row_loop(
                mass_kg=mass_kg, damping_N_s_per_m=B, stiffness_N_per_m=stiffness_N_per_m,
                env_stiffness_N_per_m=env_stiffness_N_per_m, time_constant_s=time_constant_s,
                position_gain_per_s=k, period_s=period_s)
        return min(_ratio_of(loop, period_s), 1.0)

    return _solve_for_damping(ratio_of_B, min(damping_ratio, 1.0), *search_range_N_s_per_m,
                              what=f"admittance {row} row")


def design_impedance_damping(*, mass_kg, env_stiffness_N_per_m, time_constant_s, damping_ratio,
                             stiffness_N_per_m=0.0, period_s=None,
                             search_range_N_s_per_m=(1e-2, 1e5)):
    """Target damping B of one impedance row for a damping ratio delta against K_e.

    Continuous: the closed form :func:`impedance_damping_continuous` (the law
    cancels the lag exactly). Sampled: the smallest B whose sampled loop
    (:func:`impedance_row_loop`) has least damping ratio delta.
    """
    if not damping_ratio > 0:
        raise ConfigError("must be > 0", field="damping_ratio", value=damping_ratio)
    if period_s is None:
        return impedance_damping_continuous(mass_kg, stiffness_N_per_m, env_stiffness_N_per_m,
                                            damping_ratio)

    def ratio_of_B(B):
        loop = impedance_row_loop(mass_kg=mass_kg, damping_N_s_per_m=B,
                                  stiffness_N_per_m=stiffness_N_per_m,
                                  env_stiffness_N_per_m=env_stiffness_N_per_m,
                                  time_constant_s=time_constant_s, period_s=period_s)
        return min(_ratio_of(loop, period_s), 1.0)

    return _solve_for_damping(ratio_of_B, min(damping_ratio, 1.0), *search_range_N_s_per_m,
                              what="impedance row")
