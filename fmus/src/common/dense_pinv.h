/*
 * dense_pinv.h - the damped least-squares pseudo-inverse of a small dense
 * matrix (k x n, k <= 6 task rows, n <= HS_PINV_MAX_COLS joints) from a
 * one-sided Jacobi SVD.  C99, libc only.
 *
 * The numerics are those of hybrid_systems/control/pinv.py (the reference):
 *
 *   A = sum_j sigma_j l_j r_j^T          (thin SVD, r = min(k, n) terms)
 *   A^+ = sum_j g_j r_j l_j^T,
 *   g_j = sigma_j / (sigma_j^2 + lambda^2)          if lambda > 0,
 *   g_j = 1 / sigma_j if sigma_j > max(k, n) eps sigma_max, else 0   (lambda = 0),
 *   lambda = damping (1 - w / w_0) if w < w_0 (else 0),  w = prod_j sigma_j
 *   (Nakamura and Hanafusa; w_0 = manipulability_threshold <= 0: never damped).
 *
 * The one-sided (Hestenes) Jacobi method rotates pairs of the shorter side's
 * vectors (the rows of A when k <= n) until every pair is orthogonal to
 * working precision; the singular values are then their norms.  It is
 * accurate to a few ulps relative to sigma_max (for a 6 x 7 matrix a
 * handful of sweeps), which is all the comparison with LAPACK's dgesvd needs.
 */
#ifndef HS_DENSE_PINV_H
#define HS_DENSE_PINV_H

#define HS_PINV_MAX_ROWS 6
#define HS_PINV_MAX_COLS 16
#define HS_PINV_MAX_RANK 6

typedef struct {
    int k, n, r;                               /* A is k x n; r = min(k, n) */
    double sigma[HS_PINV_MAX_RANK];           /* singular values (unsorted) */
    double gain[HS_PINV_MAX_RANK];            /* g_j of A^+ */
    double left[HS_PINV_MAX_RANK][HS_PINV_MAX_ROWS];  /* l_j (length k) */
    double right[HS_PINV_MAX_RANK][HS_PINV_MAX_COLS]; /* r_j (length n) */
    double manipulability;                     /* w = prod sigma_j */
    double damping;                            /* lambda applied */
    int sweeps;                                /* Jacobi sweeps used */
} HsPinv;

/* Nakamura-Hanafusa damping lambda at manipulability w. */
double hs_nakamura_hanafusa_damping(double w, double damping, double threshold);

/* Factor A (k x n, row-major with row stride n) into p.  Returns 0, or 1 when
 * the sizes are out of range or the Jacobi sweeps did not converge. */
int hs_pinv_factor(int k, int n, const double A[], double damping, double threshold,
                   HsPinv *p);

/* x = A^+ y (y of length k, x of length n). */
void hs_pinv_apply(const HsPinv *p, const double y[], double x[]);

#endif /* HS_DENSE_PINV_H */
