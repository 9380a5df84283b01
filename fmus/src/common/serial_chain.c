/*
 * serial_chain.c - forward kinematics and geometric Jacobian of a serial
 * chain of fixed transforms and revolute axes (see serial_chain.h).
 *
 * Part of the hybrid_systems project.  C99, libc only.
 */
#include "serial_chain.h"

#include <math.h>

void hs_pose_identity(HsPose *X) {
    int i;
    for (i = 0; i < 9; i++) {
        X->R[i] = (i % 4 == 0) ? 1.0 : 0.0;
    }
    X->p[0] = X->p[1] = X->p[2] = 0.0;
}

void hs_pose_from_xyz_rpy(const double xyz[3], const double rpy[3], HsPose *X) {
    const double cr = cos(rpy[0]), sr = sin(rpy[0]);
    const double cp = cos(rpy[1]), sp = sin(rpy[1]);
    const double cy = cos(rpy[2]), sy = sin(rpy[2]);
    /* Rz(y) Ry(p) Rx(r) */
    X->R[0] = cy * cp;
    X->R[1] = cy * sp * sr - sy * cr;
    X->R[2] = cy * sp * cr + sy * sr;
    X->R[3] = sy * cp;
    X->R[4] = sy * sp * sr + cy * cr;
    X->R[5] = sy * sp * cr - cy * sr;
    X->R[6] = -sp;
    X->R[7] = cp * sr;
    X->R[8] = cp * cr;
    X->p[0] = xyz[0];
    X->p[1] = xyz[1];
    X->p[2] = xyz[2];
}

void hs_pose_compose(const HsPose *A, const HsPose *B, HsPose *C) {
    int r, c;
    for (r = 0; r < 3; r++) {
        for (c = 0; c < 3; c++) {
            C->R[3 * r + c] = A->R[3 * r] * B->R[c] + A->R[3 * r + 1] * B->R[3 + c] +
                              A->R[3 * r + 2] * B->R[6 + c];
        }
        C->p[r] = A->R[3 * r] * B->p[0] + A->R[3 * r + 1] * B->p[1] + A->R[3 * r + 2] * B->p[2] +
                  A->p[r];
    }
}

void hs_rotation_axis_angle(const double a[3], double angle, double R[9]) {
    const double c = cos(angle), s = sin(angle), v = 1.0 - c;
    R[0] = c + a[0] * a[0] * v;
    R[1] = a[0] * a[1] * v - a[2] * s;
    R[2] = a[0] * a[2] * v + a[1] * s;
    R[3] = a[1] * a[0] * v + a[2] * s;
    R[4] = c + a[1] * a[1] * v;
    R[5] = a[1] * a[2] * v - a[0] * s;
    R[6] = a[2] * a[0] * v - a[1] * s;
    R[7] = a[2] * a[1] * v + a[0] * s;
    R[8] = c + a[2] * a[2] * v;
}

void hs_rotation_to_quaternion(const double R[9], double q[4]) {
    /* Shepperd's method: divide by the largest of the four candidates. */
    const double tr = R[0] + R[4] + R[8];
    double w, x, y, z, s;
    if (tr >= R[0] && tr >= R[4] && tr >= R[8]) {
        s = 2.0 * sqrt(1.0 + tr);
        w = 0.25 * s;
        x = (R[7] - R[5]) / s;
        y = (R[2] - R[6]) / s;
        z = (R[3] - R[1]) / s;
    } else if (R[0] >= R[4] && R[0] >= R[8]) {
        s = 2.0 * sqrt(1.0 + R[0] - R[4] - R[8]);
        w = (R[7] - R[5]) / s;
        x = 0.25 * s;
        y = (R[1] + R[3]) / s;
        z = (R[2] + R[6]) / s;
    } else if (R[4] >= R[8]) {
        s = 2.0 * sqrt(1.0 + R[4] - R[0] - R[8]);
        w = (R[2] - R[6]) / s;
        x = (R[1] + R[3]) / s;
        y = 0.25 * s;
        z = (R[5] + R[7]) / s;
    } else {
        s = 2.0 * sqrt(1.0 + R[8] - R[0] - R[4]);
        w = (R[3] - R[1]) / s;
        x = (R[2] + R[6]) / s;
        y = (R[5] + R[7]) / s;
        z = 0.25 * s;
    }
    if (w < 0.0) {
        w = -w;
        x = -x;
        y = -y;
        z = -z;
    }
    s = sqrt(w * w + x * x + y * y + z * z);
    q[0] = w / s;
    q[1] = x / s;
    q[2] = y / s;
    q[3] = z / s;
}

void hs_serial_chain_fk(size_t n, const HsPose origin[], const double axis[][3],
                        const double q[], HsPose *X_W_last, double origins_W[],
                        double axes_W[]) {
    HsPose X, X_joint, rotation;
    size_t i;
    int r;
    hs_pose_identity(&X);
    rotation.p[0] = rotation.p[1] = rotation.p[2] = 0.0;
    for (i = 0; i < n; i++) {
        hs_pose_compose(&X, &origin[i], &X_joint); /* X_W,J(i) */
        if (origins_W != NULL) {
            for (r = 0; r < 3; r++) {
                origins_W[3 * i + r] = X_joint.p[r];
            }
        }
        if (axes_W != NULL) {
            for (r = 0; r < 3; r++) {
                axes_W[3 * i + r] = X_joint.R[3 * r] * axis[i][0] +
                                    X_joint.R[3 * r + 1] * axis[i][1] +
                                    X_joint.R[3 * r + 2] * axis[i][2];
            }
        }
        hs_rotation_axis_angle(axis[i], q[i], rotation.R);
        hs_pose_compose(&X_joint, &rotation, &X); /* X_W,M(i) */
    }
    *X_W_last = X;
}

void hs_serial_chain_jacobian(size_t n, const double origins_W[], const double axes_W[],
                              const double p[3], double J[]) {
    size_t i;
    for (i = 0; i < n; i++) {
        const double *a = &axes_W[3 * i];
        const double dx = p[0] - origins_W[3 * i];
        const double dy = p[1] - origins_W[3 * i + 1];
        const double dz = p[2] - origins_W[3 * i + 2];
        J[0 * n + i] = a[0];
        J[1 * n + i] = a[1];
        J[2 * n + i] = a[2];
        J[3 * n + i] = a[1] * dz - a[2] * dy;
        J[4 * n + i] = a[2] * dx - a[0] * dz;
        J[5 * n + i] = a[0] * dy - a[1] * dx;
    }
}
