"""Free-motion linearization of the velocity-based hybrid scheme, eqs. (7), (8), (13).

With the velocity-controlled arm of eq. (6), ``T q'' + q' = q'_r``, a constant
desired posture and ``f_ext = 0``, the position part of the controller gives
the residual dynamics of ``e = q - q_d``::

    T e'' + e' + K_P G(q) e = 0,          state [e; e'],
    Gamma = [[0, I], [-T^-1 K_P G, -T^-1]]

with the joint-space selection matrix

    classical (eq. 8):  G = J^+ S_perp J          (oblique projector)
    modified (eq. 13):  G = (S_perp J)^+ (S_perp J)   (orthogonal projector)

Both G have the kernel ker(S_perp J) (J of full row rank), so Gamma always has
``n - m_p`` structural zero eigenvalues (m_p = number of position-controlled
rows): errors in force-controlled directions and in the null space are not
restored by the position loop. They say nothing about stability in the sense
of the paper (UAS on D_p x R^n). The *reduced* spectrum used for
``max_real_part`` is that of Gamma on the quotient space R^2n / (ker G x {0}):
with R an orthonormal basis of the row space of S_perp J (from its SVD)::

    Gamma_red = [[0, R^T], [-T^-1 K_P G R, -T^-1]]      (m_p + n states)

whose eigenvalues are exactly the other eigenvalues of Gamma.

Why the modified scheme is always stable: multiplying by K_P^-1,
``(K_P^-1 T) e'' + K_P^-1 e' + G e = 0`` is a mechanical system with a diagonal
positive mass and damping and, for the modified scheme, a symmetric positive
semidefinite stiffness G: no eigenvalue leaves the closed left half plane.
For the classical scheme G is an oblique projector (eigenvalues 0 and 1); with
K_P = k I and T_VR = t I the modes are t s^2 + s + k mu = 0, mu in {0, 1},
hence stable, but unequal gains can put an eigenvalue in the right half plane
(``hybrid_systems.analysis.instability``).

Every function works on stacks of Jacobians of shape (..., m, n).
"""

import numpy as np

from hybrid_systems.errors import ConfigError, DimensionError
import time

__all__ = [
    "VARIANTS",
    "selection_vector",
    "joint_space_selection",
    "free_motion_matrix",
    "reduced_free_motion_matrix",
    "free_motion_eigenvalues",
    "max_real_part",
    "scan_postures",
    "joint_grid_map",
    "lag_zoh_matrices",
    "sampled_free_motion_matrix",
    "sampled_spectral_radius",
]

VARIANTS = ("classical", "modified")
#: Every law the free-motion analysis knows. The decoupled law's position part
#: is the modified one's, so its G is eq. (13) (docs/decoupled_controller.md);
#: it is not in the default scan set VARIANTS, whose results would only repeat
#: the modified column.
KNOWN_VARIANTS = VARIANTS + ("decoupled",)


def _check_variant(variant):
    if variant not in KNOWN_VARIANTS:
        raise ConfigError("unknown controller variant", field="variant", value=variant,
                          allowed=list(KNOWN_VARIANTS))


def selection_vector(force_directions, task_directions):
    """Diagonal of S (1: force-controlled, 0: position-controlled) over the task rows."""
    unknown = [d for d in force_directions if d not in task_directions]
    if unknown:
        raise ConfigError(f"force direction(s) {unknown} are not task directions",
                          field="force_directions", allowed=list(task_directions))
    return np.array([1.0 if d in force_directions else 0.0 for d in task_directions])


def _check_stack(J):
    J = np.asarray(J, dtype=float)
    if J.ndim < 2:
        raise DimensionError(f"J must have shape (..., m, n); got shape {J.shape}")
    m, n = J.shape[-2:]
    if m > n:
        raise DimensionError(f"J must have m <= n (a redundant or square arm); got shape {J.shape}")
    return J, m, n


def _diag_vector(value, n, name):
    v = np.asarray(value, dtype=float)
    if v.ndim == 0:
        v = np.full(n, float(v))
    if v.shape != (n,):
        raise DimensionError(f"{name} must be a scalar or have shape ({n},); got shape {v.shape}")
    if np.any(~np.isfinite(v)) or np.any(v <= 0):
        raise ConfigError("must be finite and > 0", field=name, value=v.tolist())
    return v


def _selection(selection, m):
    s = np.asarray(selection, dtype=float)
    if s.shape != (m,):
        raise DimensionError(f"selection must have shape ({m},) (diagonal of S); got shape {s.shape}")
    if not np.all((s == 0.0) | (s == 1.0)):
        raise ConfigError("diagonal of S must hold 0 (position) or 1 (force)", field="selection",
                          value=s.tolist())
    return s


def _right_pinv(J):
    """Moore-Penrose inverse of a stack of full-row-rank matrices: J^T (J J^T)^-1."""
    gram = J @ np.swapaxes(J, -1, -2)
    try:
        return np.swapaxes(np.linalg.solve(gram, J), -1, -2)
    except np.linalg.LinAlgError:
        return np.linalg.pinv(J)


def _row_space_basis(A, rank):
    """Orthonormal bases (..., n, rank) of the row spaces and (..., n, n-rank) of the kernels."""
    _, _, Vt = np.linalg.svd(A, full_matrices=True)
    V = np.swapaxes(Vt, -1, -2)
    return V[..., :, :rank], V[..., :, rank:]


def joint_space_selection(J, selection, variant):
    """G of eq. (8) (classical, J^+ S_perp J) or eq. (13) (modified, (S_perp J)^+ (S_perp J)).

    Parameters
    ----------
    J : array_like, shape (..., m, n)
    selection : array_like, shape (m,)
        Diagonal of S (1 = force-controlled row).
    variant : {"classical", "modified", "decoupled"} (decoupled: as modified)
    """
    _check_variant(variant)
    J, m, n = _check_stack(J)
    s_perp = 1.0 - _selection(selection, m)
    if variant == "classical":
        return _right_pinv(J) @ (s_perp[:, None] * J)
    J_p = J[..., s_perp == 1.0, :]
    if J_p.shape[-2] == 0:
        return np.zeros(J.shape[:-2] + (n, n))
    return _right_pinv(J_p) @ J_p


def free_motion_matrix(J, selection, position_gain_per_s, time_constants_s, variant):
    """Gamma of eq. (8) / (13): the 2n x 2n system matrix of state [e; e'], shape (..., 2n, 2n)."""
    J, m, n = _check_stack(J)
    k = _diag_vector(position_gain_per_s, n, "position_gain_per_s")
    t = _diag_vector(time_constants_s, n, "time_constants_s")
    G = joint_space_selection(J, selection, variant)
    batch = J.shape[:-2]
    Gamma = np.zeros(batch + (2 * n, 2 * n))
    Gamma[..., :n, n:] = np.eye(n)
    Gamma[..., n:, :n] = -(k / t)[:, None] * G
    Gamma[..., n:, n:] = np.diag(-1.0 / t)
    return Gamma


def reduced_free_motion_matrix(J, selection, position_gain_per_s, time_constants_s, variant):
    """Gamma on the quotient by its structural kernel ker(G) x {0}, shape (..., m_p + n, m_p + n).

    Its eigenvalues are those of Gamma without the n - m_p structural zeros.
    """
    J, m, n = _check_stack(J)
    k = _diag_vector(position_gain_per_s, n, "position_gain_per_s")
    t = _diag_vector(time_constants_s, n, "time_constants_s")
    s = _selection(selection, m)
    G = joint_space_selection(J, s, variant)
    J_p = J[..., s == 0.0, :]
    m_p = J_p.shape[-2]
    batch = J.shape[:-2]
    R, _ = _row_space_basis(J_p, m_p) if m_p else (np.zeros(batch + (n, 0)), None)
    size = m_p + n
    Gr = np.zeros(batch + (size, size))
    Gr[..., :m_p, m_p:] = np.swapaxes(R, -1, -2)
    Gr[..., m_p:, :m_p] = -(k / t)[:, None] * (G @ R)
    Gr[..., m_p:, m_p:] = np.diag(-1.0 / t)
    return Gr


def free_motion_eigenvalues(J, selection, position_gain_per_s, time_constants_s, variant, *,
                            reduced=True):
    """Eigenvalues of Gamma (reduced: without the structural zeros), shape (..., size)."""
    build = reduced_free_motion_matrix if reduced else free_motion_matrix
    return np.linalg.eigvals(build(J, selection, position_gain_per_s, time_constants_s, variant))


def max_real_part(J, selection, position_gain_per_s, time_constants_s, variant):
    """Largest real part of the reduced spectrum per posture, shape (...).

    Negative: asymptotically stable on D_p x R^n; positive: an eigenvalue in
    the open right half plane, so (Lyapunov's indirect method) the
    equilibrium of the nonlinear loop is unstable.
    """
    eig = free_motion_eigenvalues(J, selection, position_gain_per_s, time_constants_s, variant)
    return eig.real.max(axis=-1)


def scan_postures(jacobian, postures, selection, position_gain_per_s, time_constants_s, *,
                  variants=VARIANTS):
    """Largest real part of each posture for each variant, fully vectorized.

    Parameters
    ----------
    jacobian : callable
        ``jacobian(q)`` for q of shape (N, n) returns the task Jacobians (N, m, n)
        (e.g. ``lambda q: tcp_jacobian(q)`` or a row selection of it).
    postures : array_like, shape (N, n)

    Returns
    -------
    dict with one array of shape (N,) per variant, plus ``"elapsed_s"``, the
    wall time of the whole scan (kinematics included).
    """

    start = time.perf_counter()
    J = jacobian(np.asarray(postures, dtype=float))
    result = {v: max_real_part(J, selection, position_gain_per_s, time_constants_s, v)
              for v in variants}
    result["elapsed_s"] = time.perf_counter() - start
    return result


def joint_grid_map(jacobian, base_posture, joints, ranges_rad, selection, position_gain_per_s,
                   time_constants_s, *, points=81, variants=VARIANTS):
    """Largest real part over a grid of two joints, the others held at ``base_posture``.

    Parameters
    ----------
    joints : (int, int)
        Indices of the two joints swept.
    ranges_rad : ((lo, hi), (lo, hi))
        Sweep ranges of those joints.

    Returns
    -------
    dict with ``"q_a"``, ``"q_b"`` (1-D grids) and one (points, points) array
    per variant, indexed ``[index of q_b, index of q_a]`` (image convention).
    """
    base = np.asarray(base_posture, dtype=float)
    ja, jb = joints
    qa = np.linspace(*ranges_rad[0], points)
    qb = np.linspace(*ranges_rad[1], points)
    A, B = np.meshgrid(qa, qb)
    q = np.broadcast_to(base, A.shape + base.shape).copy()
    q[..., ja] = A
    q[..., jb] = B
    J = jacobian(q.reshape(-1, base.size))
    maps = {v: max_real_part(J, selection, position_gain_per_s, time_constants_s, v).reshape(A.shape)
            for v in variants}
    return {"q_a": qa, "q_b": qb, "joints": tuple(joints), **maps}


def lag_zoh_matrices(time_constants_s, period_s):
    """Exact zero-order-hold discretization of T q'' + q' = u per joint (eq. 6).

    With E = diag(exp(-Ts / T_i)), state [q; q'] and u held over a period::

        q(k+1)  = q + T (I - E) q' + (Ts I - T (I - E)) u
        q'(k+1) = E q' + (I - E) u

    Returns (Phi, Gamma_u), shapes (2n, 2n) and (2n, n).
    """
    t = _diag_vector(time_constants_s, np.size(time_constants_s), "time_constants_s")
    if not (np.isfinite(period_s) and period_s > 0):
        raise ConfigError("must be finite and > 0", field="period_s", value=period_s)
    n = t.size
    e = np.exp(-period_s / t)
    Phi = np.zeros((2 * n, 2 * n))
    Phi[:n, :n] = np.eye(n)
    Phi[:n, n:] = np.diag(t * (1.0 - e))
    Phi[n:, n:] = np.diag(e)
    Gam = np.vstack([np.diag(period_s - t * (1.0 - e)), np.diag(1.0 - e)])
    return Phi, Gam


def sampled_free_motion_matrix(J, selection, position_gain_per_s, time_constants_s, variant,
                               period_s, *, reduced=True):
    """Closed loop of the position part sampled at Ts, command held (ZOH), shape (..., s, s).

    u_k = -K_P G e_k held over [k Ts, (k+1) Ts) on the exactly discretized lag
    (``lag_zoh_matrices``): x(k+1) = (Phi - Gamma_u [K_P G, 0]) x(k). With
    ``reduced`` the structural eigenvalues 1 (ker G, as the zeros of the
    continuous Gamma) are removed by the same quotient as
    ``reduced_free_motion_matrix``.
    """
    J, m, n = _check_stack(J)
    k = _diag_vector(position_gain_per_s, n, "position_gain_per_s")
    s = _selection(selection, m)
    Phi, Gam = lag_zoh_matrices(time_constants_s, period_s)
    G = joint_space_selection(J, s, variant)
    KG = k[:, None] * G
    if not reduced:
        closed = np.broadcast_to(Phi, J.shape[:-2] + Phi.shape).copy()
        closed[..., :, :n] -= Gam @ KG
        return closed
    J_p = J[..., s == 0.0, :]
    m_p = J_p.shape[-2]
    batch = J.shape[:-2]
    R, _ = _row_space_basis(J_p, m_p) if m_p else (np.zeros(batch + (n, 0)), None)
    Rt = np.swapaxes(R, -1, -2)
    g_pos, g_vel = Gam[:n], Gam[n:]
    size = m_p + n
    closed = np.zeros(batch + (size, size))
    closed[..., :m_p, :m_p] = np.eye(m_p) - Rt @ (g_pos @ (KG @ R))
    closed[..., :m_p, m_p:] = Rt @ Phi[:n, n:]
    closed[..., m_p:, :m_p] = -(g_vel @ (KG @ R))
    closed[..., m_p:, m_p:] = Phi[n:, n:]
    return closed


def sampled_spectral_radius(J, selection, position_gain_per_s, time_constants_s, variant, period_s):
    """Largest |z| of the reduced sampled free-motion loop per posture (> 1: unstable)."""
    A = sampled_free_motion_matrix(J, selection, position_gain_per_s, time_constants_s, variant,
                                   period_s)
    return np.abs(np.linalg.eigvals(A)).max(axis=-1)
