/*
 * serial_chain.h - forward kinematics and the spatial TCP Jacobian of a serial
 * chain of revolute joints (C99, libc only), shared by the project's robot-side
 * FMUs (the hybrid controller; the velocity-controlled arm).
 *
 * The chain is given as n + 1 fixed rigid transforms and n joint axes:
 *
 *     X_WT(q) = A_0 Rot(a_1, q_1) A_1 Rot(a_2, q_2) ... Rot(a_n, q_n) A_n,
 *
 * A_0 from the world W to the frame of joint 1, A_i from joint i's frame
 * (after its rotation) to joint i+1's frame, A_n from joint n's frame to the
 * TCP frame T; a_i the unit axis of joint i in its own frame (normalized
 * here), Rot(a, q) the rotation by q about a (Rodrigues).  This is the form
 * hybrid_systems/analysis/plant_kinematics.py reads from a Drake plant (with
 * every a_i = z there).
 *
 * The Jacobian is Drake's CalcJacobianSpatialVelocity(kV, T, [0,0,0], W, W):
 * rows [w; v] = [rx ry rz x y z] about the TCP origin, expressed in W;
 * column i = [a_i^W; a_i^W x (p_WT - o_i^W)], o_i the origin of joint i.
 */
#ifndef HS_SERIAL_CHAIN_H
#define HS_SERIAL_CHAIN_H

#define HS_CHAIN_MAX_JOINTS 16

/* A rigid transform: rotation R (row-major 3 x 3) and translation p. */
typedef struct {
    double R[9];
    double p[3];
} HsTransform;

/* Composition out = a * b (out may alias neither a nor b). */
void hs_transform_compose(const HsTransform *a, const HsTransform *b, HsTransform *out);

/* Rotation by angle about the unit axis (row-major 3 x 3). */
void hs_axis_rotation(const double axis[3], double angle, double R[9]);

/* X_WT and the 6 x n spatial Jacobian J (row-major, J[r * n + i]) at q.
 * fixed: n + 1 transforms; axes: 3 n numbers (need not be unit).
 * J may be NULL (pose only).  Returns 0, or 1 when n is out of range or an
 * axis is zero. */
int hs_chain_kinematics(int n, const HsTransform fixed[], const double axes[], const double q[],
                        HsTransform *X_WT, double J[]);

/* Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's branch choice,
 * the one hybrid_systems.control.laws._quaternion_from_matrix uses). */
void hs_quaternion_from_matrix(const double R[9], double quat[4]);

#endif /* HS_SERIAL_CHAIN_H */
