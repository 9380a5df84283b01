/*
 * serial_chain.c - see serial_chain.h.  C99, libc only.
 */
#include "serial_chain.h"

#include <math.h>
#include <stddef.h>

void hs_transform_compose(const HsTransform *a, const HsTransform *b, HsTransform *out) {
    int r, c;
    for (r = 0; r < 3; r++) {
        for (c = 0; c < 3; c++) {
            out->R[3 * r + c] = a->R[3 * r] * b->R[c] + a->R[3 * r + 1] * b->R[3 + c] +
                                a->R[3 * r + 2] * b->R[6 + c];
        }
        out->p[r] = a->R[3 * r] * b->p[0] + a->R[3 * r + 1] * b->p[1] +
                    a->R[3 * r + 2] * b->p[2] + a->p[r];
    }
}

void hs_axis_rotation(const double axis[3], double angle, double R[9]) {
    /* Rodrigues: R = c I + s [a]x + (1 - c) a a^T */
    const double x = axis[0], y = axis[1], z = axis[2];
    const double c = cos(angle), s = sin(angle), t = 1.0 - c;
    R[0] = c + t * x * x;
    R[1] = t * x * y - s * z;
    R[2] = t * x * z + s * y;
    R[3] = t * x * y + s * z;
    R[4] = c + t * y * y;
    R[5] = t * y * z - s * x;
    R[6] = t * x * z - s * y;
    R[7] = t * y * z + s * x;
    R[8] = c + t * z * z;
}

int hs_chain_kinematics(int n, const HsTransform fixed[], const double axes[], const double q[],
                        HsTransform *X_WT, double J[]) {
    double axis_W[HS_CHAIN_MAX_JOINTS][3];
    double origin_W[HS_CHAIN_MAX_JOINTS][3];
    HsTransform X = fixed[0], tmp, rot;
    int i, r;
    if (n < 1 || n > HS_CHAIN_MAX_JOINTS) {
        return 1;
    }
    for (i = 0; i < n; i++) {
        double a[3];
        double norm = sqrt(axes[3 * i] * axes[3 * i] + axes[3 * i + 1] * axes[3 * i + 1] +
                           axes[3 * i + 2] * axes[3 * i + 2]);
        if (!(norm > 0.0)) {
            return 1;
        }
        a[0] = axes[3 * i] / norm;
        a[1] = axes[3 * i + 1] / norm;
        a[2] = axes[3 * i + 2] / norm;
        /* X is the frame of joint i in W: its axis and origin */
        for (r = 0; r < 3; r++) {
            axis_W[i][r] = X.R[3 * r] * a[0] + X.R[3 * r + 1] * a[1] + X.R[3 * r + 2] * a[2];
            origin_W[i][r] = X.p[r];
        }
        hs_axis_rotation(a, q[i], rot.R);
        rot.p[0] = rot.p[1] = rot.p[2] = 0.0;
        hs_transform_compose(&X, &rot, &tmp);
        hs_transform_compose(&tmp, &fixed[i + 1], &X);
    }
    *X_WT = X;
    if (J == NULL) {
        return 0;
    }
    for (i = 0; i < n; i++) {
        const double *a = axis_W[i];
        double d[3];
        d[0] = X.p[0] - origin_W[i][0];
        d[1] = X.p[1] - origin_W[i][1];
        d[2] = X.p[2] - origin_W[i][2];
        J[0 * n + i] = a[0];
        J[1 * n + i] = a[1];
        J[2 * n + i] = a[2];
        J[3 * n + i] = a[1] * d[2] - a[2] * d[1];
        J[4 * n + i] = a[2] * d[0] - a[0] * d[2];
        J[5 * n + i] = a[0] * d[1] - a[1] * d[0];
    }
    return 0;
}

void hs_quaternion_from_matrix(const double R[9], double quat[4]) {
    const double r00 = R[0], r11 = R[4], r22 = R[8];
    const double trace = r00 + r11 + r22;
    double m = r00 > r11 ? r00 : r11;
    m = m > r22 ? m : r22;
    if (trace >= m) {
        double w4 = 2.0 * sqrt(fmax(1.0 + trace, 0.0));
        quat[0] = 0.25 * w4;
        quat[1] = (R[7] - R[5]) / w4;
        quat[2] = (R[2] - R[6]) / w4;
        quat[3] = (R[3] - R[1]) / w4;
    } else if (r00 >= r11 && r00 >= r22) {
        double x4 = 2.0 * sqrt(fmax(1.0 + r00 - r11 - r22, 0.0));
        quat[0] = (R[7] - R[5]) / x4;
        quat[1] = 0.25 * x4;
        quat[2] = (R[1] + R[3]) / x4;
        quat[3] = (R[2] + R[6]) / x4;
    } else if (r11 >= r22) {
        double y4 = 2.0 * sqrt(fmax(1.0 - r00 + r11 - r22, 0.0));
        quat[0] = (R[2] - R[6]) / y4;
        quat[1] = (R[1] + R[3]) / y4;
        quat[2] = 0.25 * y4;
        quat[3] = (R[5] + R[7]) / y4;
    } else {
        double z4 = 2.0 * sqrt(fmax(1.0 - r00 - r11 + r22, 0.0));
        quat[0] = (R[3] - R[1]) / z4;
        quat[1] = (R[2] + R[6]) / z4;
        quat[2] = (R[5] + R[7]) / z4;
        quat[3] = 0.25 * z4;
    }
}
