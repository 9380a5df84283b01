/*
 * dense_pinv.c - see dense_pinv.h.  C99, libc only.
 */
#include "dense_pinv.h"

#include <float.h>
#include <math.h>

#define HS_JACOBI_MAX_SWEEPS 60

double hs_nakamura_hanafusa_damping(double w, double damping, double threshold) {
    if (threshold <= 0.0 || w >= threshold) {
        return 0.0;
    }
    return damping * (1.0 - w / threshold);
}

/* One-sided Jacobi on p vectors (rows of vec, length len): rotates pairs until
 * they are mutually orthogonal, accumulating the rotations in G (p x p,
 * G[i][j]), vec_out = G^T vec_in.  A vector whose norm is below eps times the
 * Frobenius norm of the whole set is round-off of a lost rank: it is not
 * rotated (its singular value is below the cut-off of hs_pinv_factor, so its
 * gain is 0 whatever its direction), else rotations of noise against noise
 * would never meet the orthogonality test.  Returns the sweeps, or -1. */
static int hs_jacobi(int p, int len, double vec[][HS_PINV_MAX_COLS],
                     double G[][HS_PINV_MAX_RANK]) {
    int sweep, i, j, t;
    double frobenius = 0.0, negligible;
    for (i = 0; i < p; i++) {
        for (j = 0; j < p; j++) {
            G[i][j] = (i == j) ? 1.0 : 0.0;
        }
        for (t = 0; t < len; t++) {
            frobenius += vec[i][t] * vec[i][t];
        }
    }
    negligible = DBL_EPSILON * DBL_EPSILON * frobenius; /* (eps |A|_F)^2 */
    for (sweep = 1; sweep <= HS_JACOBI_MAX_SWEEPS; sweep++) {
        int rotated = 0;
        for (i = 0; i < p - 1; i++) {
            for (j = i + 1; j < p; j++) {
                double alpha = 0.0, beta = 0.0, gamma = 0.0, zeta, tan_, c, s;
                for (t = 0; t < len; t++) {
                    alpha += vec[i][t] * vec[i][t];
                    beta += vec[j][t] * vec[j][t];
                    gamma += vec[i][t] * vec[j][t];
                }
                if (gamma == 0.0 || fabs(gamma) <= DBL_EPSILON * sqrt(alpha * beta) ||
                    alpha <= negligible || beta <= negligible) {
                    continue;
                }
                rotated = 1;
                zeta = (beta - alpha) / (2.0 * gamma);
                tan_ = (zeta >= 0.0 ? 1.0 : -1.0) / (fabs(zeta) + sqrt(1.0 + zeta * zeta));
                c = 1.0 / sqrt(1.0 + tan_ * tan_);
                s = c * tan_;
                for (t = 0; t < len; t++) {
                    double x = vec[i][t], y = vec[j][t];
                    vec[i][t] = c * x - s * y;
                    vec[j][t] = s * x + c * y;
                }
                for (t = 0; t < p; t++) {
                    double x = G[t][i], y = G[t][j];
                    G[t][i] = c * x - s * y;
                    G[t][j] = s * x + c * y;
                }
            }
        }
        if (!rotated) {
            return sweep;
        }
    }
    return -1;
}

int hs_pinv_factor(int k, int n, const double A[], double damping, double threshold,
                   HsPinv *p) {
    double vec[HS_PINV_MAX_COLS][HS_PINV_MAX_COLS];
    double G[HS_PINV_MAX_RANK][HS_PINV_MAX_RANK];
    int rows_side = (k <= n);  /* rotate the rows of A (k <= n) or its columns */
    int count = rows_side ? k : n, len = rows_side ? n : k;
    int i, j, sweeps;
    double smax = 0.0, w = 1.0, lam, tol;
    if (k < 1 || n < 1 || k > HS_PINV_MAX_ROWS || n > HS_PINV_MAX_COLS) {
        return 1;
    }
    p->k = k;
    p->n = n;
    p->r = count;
    for (i = 0; i < count; i++) {
        for (j = 0; j < len; j++) {
            vec[i][j] = rows_side ? A[i * n + j] : A[j * n + i];
        }
    }
    sweeps = hs_jacobi(count, len, vec, G);
    if (sweeps < 0) {
        return 1;
    }
    p->sweeps = sweeps;
    for (i = 0; i < count; i++) {
        double norm = 0.0;
        for (j = 0; j < len; j++) {
            norm += vec[i][j] * vec[i][j];
        }
        norm = sqrt(norm);
        p->sigma[i] = norm;
        smax = norm > smax ? norm : smax;
        w *= norm;
        /* A = sum_i sigma_i g_i u_i^T with u_i = vec_i / sigma_i and g_i = G[:, i]
         * (rows side: l_i = g_i, r_i = u_i; columns side: l_i = u_i, r_i = g_i) */
        for (j = 0; j < len; j++) {
            double u = norm > 0.0 ? vec[i][j] / norm : 0.0;
            if (rows_side) {
                p->right[i][j] = u;
            } else {
                p->left[i][j] = u;
            }
        }
        for (j = 0; j < count; j++) {
            if (rows_side) {
                p->left[i][j] = G[j][i];
            } else {
                p->right[i][j] = G[j][i];
            }
        }
    }
    if (smax == 0.0) {
        p->manipulability = 0.0;
        p->damping = 0.0;
        for (i = 0; i < count; i++) {
            p->gain[i] = 0.0;
        }
        return 0;
    }
    p->manipulability = w;
    lam = hs_nakamura_hanafusa_damping(w, damping, threshold);
    p->damping = lam;
    tol = (double)(k > n ? k : n) * DBL_EPSILON * smax;
    for (i = 0; i < count; i++) {
        double s = p->sigma[i];
        if (lam > 0.0) {
            p->gain[i] = s / (s * s + lam * lam);
        } else {
            p->gain[i] = s > tol ? 1.0 / s : 0.0;
        }
    }
    return 0;
}

void hs_pinv_apply(const HsPinv *p, const double y[], double x[]) {
    int i, j;
    for (j = 0; j < p->n; j++) {
        x[j] = 0.0;
    }
    for (i = 0; i < p->r; i++) {
        double c = 0.0;
        if (p->gain[i] == 0.0) {
            continue;
        }
        for (j = 0; j < p->k; j++) {
            c += p->left[i][j] * y[j];
        }
        c *= p->gain[i];
        for (j = 0; j < p->n; j++) {
            x[j] += c * p->right[i][j];
        }
    }
}
