/*
 * cartesian_approach.c - the experiment's Cartesian reference as an FMU
 * (shared by the FMI 2.0 and FMI 3.0 builds): the TCP pose and twist the
 * controller FMU tracks, a pure function of time.
 *
 * The same law as hybrid_systems.control.switch_reference.straight_approach
 * (the Drake diagram's CartesianApproachReference):
 *
 *     s(t) = speed * clip(t - start_delay, 0, distance / speed)
 *     p_d(t) = start + s(t) u,   u = direction / |direction|
 *     v_d(t) = speed u on [start_delay, start_delay + distance / speed], else 0
 *
 * with the orientation held at the given quaternion.  The outputs are the
 * values at the end of each step, t + h (at the start time after
 * initialization), so that a master that passes outputs on at the
 * communication points gives the controller p_d(t_k) at its sample t_k.
 */
#include "model.h"
#include "CartesianApproach_vars.h"

#include <math.h>
#include <stdio.h>

const char HS_MODEL_IDENTIFIER[] = "CartesianApproach";
const char HS_MODEL_TOKEN[] = HS_GENERATED_TOKEN;
const size_t HS_MODEL_NUM_VARS = HS_GENERATED_NUM_VARS;
const HsVarInfo HS_MODEL_VARS[] = HS_GENERATED_VAR_TABLE;
#ifdef HS_TEST_HOOKS
const unsigned HS_MODEL_FAIL_AT_TIME_VR = VR_fail_at_time;
const unsigned HS_MODEL_ABORT_AT_TIME_VR = VR_abort_at_time;
#endif

static void update_outputs(HsModelData *d, double t) {
    const double dx = d->v[VR_direction_x], dy = d->v[VR_direction_y], dz = d->v[VR_direction_z];
    const double norm = sqrt(dx * dx + dy * dy + dz * dz);
    const double speed = d->v[VR_speed], distance = d->v[VR_distance];
    const double u[3] = {dx / norm, dy / norm, dz / norm};
    const double start[3] = {d->v[VR_start_x], d->v[VR_start_y], d->v[VR_start_z]};
    const unsigned pose_vr[3] = {VR_pose_desired_x, VR_pose_desired_y, VR_pose_desired_z};
    const unsigned twist_vr[3] = {VR_twist_desired_vx, VR_twist_desired_vy, VR_twist_desired_vz};
    double s = 0.0, rate = 0.0;
    int k;
    if (speed > 0.0 && distance > 0.0) {
        const double duration = distance / speed;
        const double tau = t - d->v[VR_start_delay];
        if (tau > duration) {
            s = distance;
        } else if (tau >= 0.0) {
            s = speed * tau;
            rate = speed;
        }
    }
    for (k = 0; k < 3; k++) {
        d->v[pose_vr[k]] = start[k] + s * u[k];
        d->v[twist_vr[k]] = rate * u[k];
    }
    d->v[VR_pose_desired_qw] = d->v[VR_orientation_qw];
    d->v[VR_pose_desired_qx] = d->v[VR_orientation_qx];
    d->v[VR_pose_desired_qy] = d->v[VR_orientation_qy];
    d->v[VR_pose_desired_qz] = d->v[VR_orientation_qz];
    d->v[VR_twist_desired_wx] = 0.0;
    d->v[VR_twist_desired_wy] = 0.0;
    d->v[VR_twist_desired_wz] = 0.0;
}

int hs_model_check_parameters(const HsModelData *d, char *msg, size_t msg_len) {
    const double dx = d->v[VR_direction_x], dy = d->v[VR_direction_y], dz = d->v[VR_direction_z];
    const double qw = d->v[VR_orientation_qw], qx = d->v[VR_orientation_qx];
    const double qy = d->v[VR_orientation_qy], qz = d->v[VR_orientation_qz];
    if (!(sqrt(dx * dx + dy * dy + dz * dz) > 1e-12)) {
        snprintf(msg, msg_len, "direction must be a non-zero vector");
        return 1;
    }
    if (!(fabs(qw * qw + qx * qx + qy * qy + qz * qz - 1.0) < 1e-9)) {
        snprintf(msg, msg_len, "orientation must be a unit quaternion (|q|^2 = %.17g)",
                 qw * qw + qx * qx + qy * qy + qz * qz);
        return 1;
    }
    return 0;
}

void hs_model_initialize(HsModelData *d) { update_outputs(d, d->time); }

int hs_model_step(HsModelData *d, double h, char *msg, size_t msg_len) {
    (void)msg;
    (void)msg_len;
    update_outputs(d, d->time + h);
    return 0;
}
