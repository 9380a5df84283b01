"""Pseudo-inverse numerics of the control laws (pure NumPy and LAPACK).

What :mod:`hybrid_systems.control.laws` needs to apply (S J)^+, (S_perp J)^+
and J^+ to vectors fast and safely (docs/controller.md, "Pseudo-inverses"):

- :func:`damped_pinv_svd`: the damped least-squares inverse from one SVD,
  with Nakamura and Hanafusa's damping (:func:`nakamura_hanafusa_damping`)
  below a manipulability threshold; LAPACK's ``dgesvd`` is called directly
  (numpy's wrapper costs twice as much for a 6 x 7 matrix);
- the hot path's factors (:func:`_fast_factors`): an undamped,
  well-conditioned block of k >= 2 rows is inverted as ``A^T (A A^T)^-1``
  from a Cholesky factorization, guarded by LAPACK's condition estimate
  (:data:`_CHOLESKY_MIN_RCOND`); otherwise the SVD (:func:`_svd_factors`);
  :func:`_pinv_apply` applies either to a vector;
- :func:`selected_pinv`: (S J)^+ of a diagonal selection from the selected
  rows only;
- the row splits of a selection diagonal (:func:`_split_rows`, cached per
  pattern) and J^+ J zeta of a mixed selection from the position rows' SVD
  (:func:`_row_space_projection_from_split`).
"""

import functools
import math

import numpy as np

from hybrid_systems.errors import DimensionError


@functools.cache
def _lapack():
    # lazy: scipy.linalg costs a quarter second at start-up, and `validate` reads
    # the arm's limits through modules that import this one without factorizing.
    from scipy.linalg import lapack
    return lapack

__all__ = [
    "PseudoInverse",
    "nakamura_hanafusa_damping",
    "damped_pinv_svd",
    "damped_pinv",
    "selected_pinv",
]

_EPS = float(np.finfo(float).eps)


class PseudoInverse:
    """Result of :func:`damped_pinv_svd`.

    Attributes
    ----------
    pinv : (n, k) the (damped) pseudo-inverse A^+.
    singular_values : (r,) the singular values of A (r = min(k, n)).
    Vt : (r, n) the matching right singular vectors (rows).
    manipulability : w = prod(singular_values) = sqrt(det(A A^T)) for full rank.
    damping : the lambda actually applied (0 above the threshold).
    """

    __slots__ = ("pinv", "singular_values", "Vt", "manipulability", "damping")

    def __init__(self, pinv, singular_values, Vt, manipulability, damping):
        self.pinv = pinv
        self.singular_values = singular_values
        self.Vt = Vt
        self.manipulability = manipulability
        self.damping = damping


def nakamura_hanafusa_damping(manipulability, damping, manipulability_threshold):
    """Damping lambda applied at manipulability w (Nakamura and Hanafusa, 1986).

        lambda = damping * (1 - w / w_0)   if w < w_0,   else 0,

    so lambda^2 = damping^2 (1 - w/w_0)^2 ramps in continuously from 0 at the
    threshold w_0 to ``damping`` at a singularity (w = 0).
    """
    if manipulability_threshold <= 0.0 or manipulability >= manipulability_threshold:
        return 0.0
    return damping * (1.0 - manipulability / manipulability_threshold)


def damped_pinv_svd(A, damping=0.0, manipulability_threshold=0.0):
    """Damped least-squares inverse of A (k x n) from one SVD, with its factors.

    With ``A = U diag(sigma) V^T`` (thin SVD, r = min(k, n) values),

        A^+ = V diag(sigma_i / (sigma_i^2 + lambda^2)) U^T
            = (A^T A + lambda^2 I)^-1 A^T on the row space,

    where lambda is :func:`nakamura_hanafusa_damping` of the manipulability
    ``w = prod_i sigma_i`` (= sqrt(det(A A^T)) for k <= n). Above the
    threshold lambda = 0 and A^+ is the exact Moore-Penrose inverse. Below it
    every gain obeys ``sigma / (sigma^2 + lambda^2) <= 1 / (2 lambda)``, so
    ``||A^+||_2 <= 1 / (2 lambda)`` and the inverse stays bounded through a
    singularity. An empty or all-zero A gives a zero inverse.
    """
    A = np.asarray(A, dtype=float)
    if A.ndim != 2:
        raise DimensionError(f"A must be a matrix; got shape {A.shape}")
    U, gains, Vt, s, w, lam = _svd_factors(A, damping, manipulability_threshold)
    pinv = (Vt.T * gains) @ U.T
    return PseudoInverse(pinv, s, Vt, w, lam)


def _svd_factors(A, damping, manipulability_threshold):
    """(U, gains, Vt, sigma, w, lambda) with A^+ = Vt^T diag(gains) U^T (one SVD).

    The hot path applies A^+ to vectors with :func:`_pinv_apply` instead of
    forming the matrix.
    """
    k, n = A.shape
    if k == 0 or n == 0:
        return np.zeros((k, 0)), np.zeros(0), np.zeros((0, n)), np.zeros(0), 0.0, 0.0
    if k == 1:
        # One row a: A = [1] |a| (a^T / |a|) is its SVD; scalars, no LAPACK call.
        row = A[0]
        sigma = math.sqrt(float(row @ row))
        if sigma == 0.0:
            return _ONE_BY_ONE, np.zeros(1), np.zeros((1, n)), np.zeros(1), 0.0, 0.0
        lam = nakamura_hanafusa_damping(sigma, damping, manipulability_threshold)
        gain = sigma / (sigma * sigma + lam * lam) if lam > 0.0 else 1.0 / sigma
        return _ONE_BY_ONE, np.array([gain]), A / sigma, np.array([sigma]), sigma, lam
    U, s, Vt, info = _lapack().dgesvd(A, 1, 0)  # compute_uv = 1, full_matrices = 0
    if info != 0:
        raise np.linalg.LinAlgError(f"SVD did not converge (LAPACK dgesvd info = {info})")
    values = s.tolist()
    if not values or values[0] == 0.0:
        return U, np.zeros(len(values)), Vt, s, 0.0, 0.0
    w = math.prod(values)
    lam = nakamura_hanafusa_damping(w, damping, manipulability_threshold)
    if lam > 0.0:
        gains = s / (s * s + lam * lam)
    else:
        # Exact Moore-Penrose; values at round-off level count as zero.
        tol = max(k, n) * _EPS * values[0]
        if values[-1] > tol:
            gains = 1.0 / s
        else:
            gains = np.array([1.0 / v if v > tol else 0.0 for v in values])
    return U, gains, Vt, s, w, lam


class _CholeskyFactors:
    """A^+ = A^T (A A^T)^-1 of an undamped, well-conditioned A (k x n, k <= n):
    the lower Cholesky factor L of the Gram matrix A A^T (see :func:`_fast_factors`)."""

    __slots__ = ("A", "L")

    def __init__(self, A, L):
        self.A = A
        self.L = L


#: Smallest reciprocal condition estimate of A A^T for the Cholesky route:
#: its relative error is about cond(A A^T) eps = cond(A)^2 eps, so 1e-6
#: bounds it near 1e-10 (the YuMi's 5- and 6-row blocks have cond(A A^T)
#: of 3e2 to 2e4 over its workspace); worse blocks take the SVD.
_CHOLESKY_MIN_RCOND = 1e-6


def _fast_factors(A, damping, manipulability_threshold):
    """Factors of A^+ for :func:`_pinv_apply`, the cheapest exact route first.

    A full-row-rank block whose pseudo-inverse is undamped is the
    Moore-Penrose inverse ``A^T (A A^T)^-1``: one Cholesky factorization of
    the k x k Gram matrix (LAPACK dpotrf) replaces the SVD, and its diagonal
    gives the manipulability for the damping test, ``w = sqrt(det(A A^T)) =
    prod(diag L)``. The route is taken only when the Cholesky succeeds, w is
    at or above the damping threshold, and LAPACK's condition estimate
    (dpocon, with the upper bound sqrt(k) tr(A A^T) of the 1-norm, so the
    estimate is conservative) is at least :data:`_CHOLESKY_MIN_RCOND`;
    otherwise (damped, near singular, one row) :func:`_svd_factors`.
    """
    k = A.shape[0]
    if k <= 1 or k > A.shape[1]:
        return _svd_factors(A, damping, manipulability_threshold)
    G = A @ A.T
    # LAPACK wrappers called with positional arguments (lower = 1, clean = 1; uplo
    # "L"): the keyword parsing of the f2py wrappers cost more than the 5 x 5 work.
    lapack = _lapack()
    L, info = lapack.dpotrf(G, 1, 1)
    if info == 0:
        w = math.prod(L.diagonal().tolist())
        if nakamura_hanafusa_damping(w, damping, manipulability_threshold) == 0.0:
            # ||G||_1 <= sqrt(k) ||G||_2 <= sqrt(k) tr(G): a conservative 1-norm.
            rcond, info = lapack.dpocon(L, math.sqrt(k) * float(G.trace()), "L")
            if info == 0 and rcond >= _CHOLESKY_MIN_RCOND:
                return _CholeskyFactors(A, L)
    return _svd_factors(A, damping, manipulability_threshold)


def _pinv_apply(factors, y):
    """A^+ y from the factors of :func:`_svd_factors` or :func:`_fast_factors`."""
    if type(factors) is _CholeskyFactors:
        x, _ = _lapack().dpotrs(factors.L, y, 1)
        return factors.A.T @ x
    U, gains, Vt = factors[0], factors[1], factors[2]
    if U is _ONE_BY_ONE:
        return Vt[0] * (float(gains[0]) * float(y[0]))
    return Vt.T @ (gains * (U.T @ y))


# U of the one-row SVD (shared, read-only).
_ONE_BY_ONE = np.ones((1, 1))
_ONE_BY_ONE.flags.writeable = False


def damped_pinv(A, damping=0.0, manipulability_threshold=0.0):
    """A^+ of :func:`damped_pinv_svd` (the matrix only)."""
    return damped_pinv_svd(A, damping, manipulability_threshold).pinv


def selected_pinv(J, selection, damping=0.0, manipulability_threshold=0.0):
    """(S J)^+ (n x m) of eqs. (10), (12a), and (S_perp J)^+ of (12b).

    ``selection`` is the diagonal of S (0/1 vector of length m). S J is J
    with the unselected rows zeroed, so

        (S J)^+ = [ (J_sel)^+ placed in the selected columns, 0 elsewhere ],

    computed from the SVD of the k selected rows only (k = number of ones;
    the manipulability of the damping is that of J_sel).
    """
    J = _as_matrix(J, "J")
    m, n = J.shape
    sel = np.asarray(selection, dtype=float)
    if sel.shape != (m,):
        raise DimensionError(f"selection must have shape ({m},) (one per task row); got {sel.shape}")
    rows = np.flatnonzero(sel > 0.5)
    out = np.zeros((n, m))
    if rows.size:
        out[:, rows] = damped_pinv_svd(J[rows], damping, manipulability_threshold).pinv
    return out


def _row_space_projection_from_split(J, split, position_factors, zeta, damping,
                                     manipulability_threshold):
    """J^+ J zeta for a mixed selection from the SVD of the position rows, or None.

    With V_P the right singular vectors of J_P (the position rows) and
    R = J_F (I - V_P^T V_P) the part of the force rows J_F outside the row
    space of J_P, the row space of J is that of V_P plus that of R, so

        J^+ J = V_P^T V_P + V_R^T V_R   (exact Moore-Penrose J^+),

    V_R from the SVD of R (closed form for one force row). The manipulability
    of J factors the same way: det(J J^T) = det(J_P J_P^T) det(R R^T), i.e.
    w_J = w_P w_R (Schur complement), so the damping of J^+ is known without
    its SVD. Returns None (the caller then takes the SVD of J) when J^+ would
    be damped (w_J below the threshold) or when J_P or R is within sqrt(eps)
    of losing rank, where the two computations could differ beyond round-off.
    """
    _, _, V_P, s_P, w_P = position_factors[:5]
    if s_P.size != split.position_count:
        return None
    scale = float(s_P[0])
    guard = math.sqrt(_EPS) * scale
    if not s_P[-1] > guard:
        return None
    J_F = J[split.force_pick]
    R = J_F - (J_F @ V_P.T) @ V_P
    if split.force_count == 1:
        # One force row r: V_R = r / |r|, w_R = |r|.
        r = R[0]
        r_squared = float(r @ r)
        w_R = math.sqrt(r_squared)
        if not w_R > guard or nakamura_hanafusa_damping(
                w_P * w_R, damping, manipulability_threshold) > 0.0:
            return None
        return V_P.T @ (V_P @ zeta) + r * (float(r @ zeta) / r_squared)
    _, _, V_R, s_R, w_R, _ = _svd_factors(R, 0.0, 0.0)
    if s_R.size != split.force_count or not s_R[-1] > guard:
        return None
    if nakamura_hanafusa_damping(w_P * w_R, damping, manipulability_threshold) > 0.0:
        return None
    return V_P.T @ (V_P @ zeta) + V_R.T @ (V_R @ zeta)


# --------------------------------------------------------------------------
# Row splits of a selection diagonal


class _RowSplit:
    """Force-controlled (S = 1) and position-controlled rows of a selection.

    ``force`` / ``position``: read-only index arrays; ``force_pick`` /
    ``position_pick``: the same as a slice when the rows are contiguous (a
    view instead of a copy when picking rows), else the index array.
    """

    __slots__ = ("force", "position", "force_pick", "position_pick", "force_count",
                 "position_count")

    def __init__(self, force_mask):
        self.force = _index_array([i for i, f in enumerate(force_mask) if f])
        self.position = _index_array([i for i, f in enumerate(force_mask) if not f])
        self.force_pick = _picker(self.force)
        self.position_pick = _picker(self.position)
        self.force_count = int(self.force.size)
        self.position_count = int(self.position.size)


def _index_array(indices):
    out = np.array(indices, dtype=np.intp)
    out.flags.writeable = False
    return out


def _picker(indices):
    if indices.size and np.array_equal(indices, np.arange(indices[0], indices[-1] + 1)):
        return slice(int(indices[0]), int(indices[-1]) + 1)
    return indices


def _split_rows(selection):
    """The :class:`_RowSplit` of a selection diagonal (0/1 per task row)."""
    if type(selection) is np.ndarray and selection.dtype == np.float64:
        # The hot path: keyed by the bytes of the diagonal.
        key = selection.tobytes()
        split = _SPLITS_BY_BYTES.get(key)
        if split is None:
            split = _split_rows_of(tuple([v > 0.5 for v in selection.tolist()]))
            if len(_SPLITS_BY_BYTES) < 256:
                _SPLITS_BY_BYTES[key] = split
        return split
    values = selection.tolist() if isinstance(selection, np.ndarray) else list(selection)
    return _split_rows_of(tuple([float(v) > 0.5 for v in values]))


_SPLITS_BY_BYTES = {}


@functools.lru_cache(maxsize=256)
def _split_rows_of(force_mask):
    # Built once per selection pattern: the controller sees only a few.
    return _RowSplit(force_mask)


def _as_matrix(A, name):
    A = np.asarray(A, dtype=float)
    if A.ndim != 2:
        raise DimensionError(f"{name} must be a matrix; got shape {A.shape}")
    return A
