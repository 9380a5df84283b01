/*
 * serial_chain.h - kinematics of a serial chain of fixed transforms and
 * revolute axes: forward kinematics and the geometric Jacobian.
 *
 * A chain of n revolute joints is described by, for each joint i:
 *   origin[i] : the pose of joint i's frame J_i in the moving frame of joint
 *               i-1 (for i = 0: in the world frame W), the fixed transform
 *               X_{M(i-1) J_i};
 *   axis[i]   : the joint's unit rotation axis, expressed in J_i (= in M_i).
 * Joint i's moving frame is M_i = J_i rotated by q_i about axis[i]:
 *   X_W,M(i) = X_W,M(i-1) * origin[i] * Rot(axis[i], q_i).
 * Frames after the last joint (sensor, tool centre point) are fixed
 * transforms from M(n-1), composed with hs_pose_compose.
 *
 * This is what a URDF chain is (origin xyz/rpy, axis); Drake's revolute
 * joints with a child frame offset fold that offset into the next origin.
 *
 * Part of the hybrid_systems project.  C99, libc (math.h) only.
 */
#ifndef HS_SERIAL_CHAIN_H
#define HS_SERIAL_CHAIN_H

#include <stddef.h>

/* A rigid transform: p_AB and R_AB (row-major 3x3), x_A = R x_B + p. */
typedef struct {
    double R[9];
    double p[3];
} HsPose;

void hs_pose_identity(HsPose *X);

/* URDF/Drake fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll). */
void hs_pose_from_xyz_rpy(const double xyz[3], const double rpy[3], HsPose *X);

/* X_AC = X_AB * X_BC (out may alias neither input). */
void hs_pose_compose(const HsPose *X_AB, const HsPose *X_BC, HsPose *X_AC);

/* Rotation of angle (rad) about the unit axis (Rodrigues), row-major. */
void hs_rotation_axis_angle(const double axis[3], double angle, double R[9]);

/* Unit quaternion (w, x, y, z) of a rotation matrix, w >= 0. */
void hs_rotation_to_quaternion(const double R[9], double quaternion[4]);

/* Forward kinematics: the pose of the last moving frame M(n-1) in W and,
 * if not NULL, each joint's origin (W, origins_W[3*i..]) and unit axis
 * (W, axes_W[3*i..]).  origin and axis have n entries; the axes must be
 * unit vectors. */
void hs_serial_chain_fk(size_t n, const HsPose origin[], const double axis[][3],
                        const double q[], HsPose *X_W_last, double origins_W[],
                        double axes_W[]);

/* Geometric Jacobian of a point P fixed to the last moving frame, w.r.t.
 * the joint rates: J (6 x n, row-major) maps q' to the spatial velocity
 * [w_W; v_WP] (angular rows first, as Drake's kV Jacobian of revolute
 * joints): column i = [a_i; a_i x (p_WP - o_i)]. */
void hs_serial_chain_jacobian(size_t n, const double origins_W[], const double axes_W[],
                              const double p_WP[3], double J[]);

#endif /* HS_SERIAL_CHAIN_H */
