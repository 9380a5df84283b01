/*
 * velocity_controlled_arm.c - the velocity-controlled arm of eq. (6) as an
 * FMU (shared by the FMI 2.0 and FMI 3.0 builds).
 *
 * Each joint i follows its velocity command q'_r,i through the first-order
 * lag of the paper's eq. (6),
 *
 *     T_VR,i q''_i + q'_i = q'_r,i,
 *
 * integrated at the fixed internal step dt (`internal_step`) exactly as the
 * project's Drake plant does with its IdealVelocityLoop:
 *
 *     a = exp(-dt / T_VR,i)
 *     q'[k+1] = a q'[k] + (1 - a) q'_r       (exact zero-order hold of the lag)
 *     q[k+1]  = q[k] + dt q'[k+1]            (the discrete plant's position update)
 *
 * The command is held over the communication step h, which is split into
 * N = ceil(h/dt) sub-steps, the last one shortened so that they add up to h.
 *
 * Kinematics (serial_chain.c): the chain's fixed transforms and revolute
 * axes are parameters; the outputs at the end of each step are the joint
 * state, the TCP pose (position, unit quaternion w >= 0) and spatial velocity
 * [w; v] = J q' in the world frame W, and the tool position and velocity
 * along the environment axis a: tool_position = a . p_WT - offset,
 * tool_velocity = a . v_WT.
 *
 * The environment's force F = `contact_force` (>= 0 when the environment
 * pushes back) acts on the tool at the TCP along -a.  The tool is massless
 * (no gravity, no inertia), so the wrist sensor reads that force alone:
 * the wrench the tool exerts on the environment, +F a at the TCP, is output
 *   - about the TCP in W (tcp_wrench_*: the Python controller's
 *     F_TCP_W_measured), and
 *   - about the sensor frame's origin in the sensor frame S (sensor_wrench_*:
 *     f_S = R_SW F a, tau_S = p_ST_S x f_S).
 * The wrench outputs use the force input held over the step.  The force does
 * not move the arm: eq. (6) is the ideal velocity loop, stiff against the
 * environment.
 */
#include "model.h"
#include "serial_chain.h"
#include "VelocityControlledArm_vars.h"

#include <math.h>
#include <stdio.h>

const char HS_MODEL_IDENTIFIER[] = "VelocityControlledArm";
const char HS_MODEL_TOKEN[] = HS_GENERATED_TOKEN;
const size_t HS_MODEL_NUM_VARS = HS_GENERATED_NUM_VARS;
const HsVarInfo HS_MODEL_VARS[] = HS_GENERATED_VAR_TABLE;
#ifdef HS_TEST_HOOKS
const unsigned HS_MODEL_FAIL_AT_TIME_VR = VR_fail_at_time;
const unsigned HS_MODEL_ABORT_AT_TIME_VR = VR_abort_at_time;
#endif

#define NJ HS_ARM_NUM_JOINTS
#if 2 * NJ > HS_MAX_STATES
#error "HS_MAX_STATES is too small for the arm's joint states"
#endif

#define MAX_SUBSTEPS_PER_STEP 100000000L

static const unsigned JOINT_ORIGIN_VR[NJ][6] = HS_ARM_JOINT_ORIGIN_VRS;
static const unsigned JOINT_AXIS_VR[NJ][3] = HS_ARM_JOINT_AXIS_VRS;
static const unsigned TIME_CONSTANT_VR[NJ] = HS_ARM_TIME_CONSTANT_VRS;
static const unsigned INITIAL_POSITION_VR[NJ] = HS_ARM_INITIAL_POSITION_VRS;
static const unsigned COMMAND_VR[NJ] = HS_ARM_VELOCITY_COMMAND_VRS;
static const unsigned POSITION_VR[NJ] = HS_ARM_POSITION_VRS;
static const unsigned VELOCITY_VR[NJ] = HS_ARM_VELOCITY_VRS;
static const unsigned SENSOR_ORIGIN_VR[6] = HS_ARM_SENSOR_ORIGIN_VRS;
static const unsigned TCP_ORIGIN_VR[6] = HS_ARM_TCP_ORIGIN_VRS;
static const unsigned ENVIRONMENT_AXIS_VR[3] = HS_ARM_ENVIRONMENT_AXIS_VRS;

static void pose_parameter(const HsModelData *d, const unsigned vr[6], HsPose *X) {
    const double xyz[3] = {d->v[vr[0]], d->v[vr[1]], d->v[vr[2]]};
    const double rpy[3] = {d->v[vr[3]], d->v[vr[4]], d->v[vr[5]]};
    hs_pose_from_xyz_rpy(xyz, rpy, X);
}

static double norm3(const double a[3]) { return sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }

/* A parameter vector as a unit vector (its norm is checked > 0 beforehand). */
static void unit_parameter(const HsModelData *d, const unsigned vr[3], double u[3]) {
    const double a[3] = {d->v[vr[0]], d->v[vr[1]], d->v[vr[2]]};
    const double n = norm3(a);
    u[0] = a[0] / n;
    u[1] = a[1] / n;
    u[2] = a[2] / n;
}

/* All outputs from the joint state and the (held) force input. */
static void update_outputs(HsModelData *d) {
    HsPose origin[NJ], X_WM, X_MS, X_ST, X_WS, X_WT;
    double axis[NJ][3], origins_W[3 * NJ], axes_W[3 * NJ], q[NJ], J[6 * NJ];
    double V[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0}, quat[4], a_W[3], f_W[3], f_S[3], p_ST_S[3];
    const double force = d->v[VR_contact_force];
    size_t i;
    int r, c;
    for (i = 0; i < NJ; i++) {
        pose_parameter(d, JOINT_ORIGIN_VR[i], &origin[i]);
        unit_parameter(d, JOINT_AXIS_VR[i], axis[i]);
        q[i] = d->x[i];
        d->v[POSITION_VR[i]] = d->x[i];
        d->v[VELOCITY_VR[i]] = d->x[NJ + i];
    }
    pose_parameter(d, SENSOR_ORIGIN_VR, &X_MS);
    pose_parameter(d, TCP_ORIGIN_VR, &X_ST);
    hs_serial_chain_fk(NJ, origin, (const double(*)[3])axis, q, &X_WM, origins_W, axes_W);
    hs_pose_compose(&X_WM, &X_MS, &X_WS);
    hs_pose_compose(&X_WS, &X_ST, &X_WT);
    hs_serial_chain_jacobian(NJ, origins_W, axes_W, X_WT.p, J);
    for (r = 0; r < 6; r++) {
        for (i = 0; i < NJ; i++) {
            V[r] += J[r * NJ + i] * d->x[NJ + i];
        }
    }
    hs_rotation_to_quaternion(X_WT.R, quat);
    d->v[VR_tcp_position_x] = X_WT.p[0];
    d->v[VR_tcp_position_y] = X_WT.p[1];
    d->v[VR_tcp_position_z] = X_WT.p[2];
    d->v[VR_tcp_orientation_w] = quat[0];
    d->v[VR_tcp_orientation_x] = quat[1];
    d->v[VR_tcp_orientation_y] = quat[2];
    d->v[VR_tcp_orientation_z] = quat[3];
    d->v[VR_tcp_angular_velocity_x] = V[0];
    d->v[VR_tcp_angular_velocity_y] = V[1];
    d->v[VR_tcp_angular_velocity_z] = V[2];
    d->v[VR_tcp_linear_velocity_x] = V[3];
    d->v[VR_tcp_linear_velocity_y] = V[4];
    d->v[VR_tcp_linear_velocity_z] = V[5];

    unit_parameter(d, ENVIRONMENT_AXIS_VR, a_W);
    d->v[VR_tool_position] =
        a_W[0] * X_WT.p[0] + a_W[1] * X_WT.p[1] + a_W[2] * X_WT.p[2] - d->v[VR_environment_offset];
    d->v[VR_tool_velocity] = a_W[0] * V[3] + a_W[1] * V[4] + a_W[2] * V[5];

    /* The wrench of the tool on the environment: force +F a at the TCP. */
    for (r = 0; r < 3; r++) {
        f_W[r] = force * a_W[r];
    }
    d->v[VR_tcp_wrench_torque_x] = 0.0;
    d->v[VR_tcp_wrench_torque_y] = 0.0;
    d->v[VR_tcp_wrench_torque_z] = 0.0;
    d->v[VR_tcp_wrench_force_x] = f_W[0];
    d->v[VR_tcp_wrench_force_y] = f_W[1];
    d->v[VR_tcp_wrench_force_z] = f_W[2];
    /* In S: f_S = R_WS^T f_W; about S's origin: tau_S = p_ST_S x f_S. */
    for (r = 0; r < 3; r++) {
        f_S[r] = 0.0;
        for (c = 0; c < 3; c++) {
            f_S[r] += X_WS.R[3 * c + r] * f_W[c];
        }
        p_ST_S[r] = X_ST.p[r];
    }
    d->v[VR_sensor_wrench_torque_x] = p_ST_S[1] * f_S[2] - p_ST_S[2] * f_S[1];
    d->v[VR_sensor_wrench_torque_y] = p_ST_S[2] * f_S[0] - p_ST_S[0] * f_S[2];
    d->v[VR_sensor_wrench_torque_z] = p_ST_S[0] * f_S[1] - p_ST_S[1] * f_S[0];
    d->v[VR_sensor_wrench_force_x] = f_S[0];
    d->v[VR_sensor_wrench_force_y] = f_S[1];
    d->v[VR_sensor_wrench_force_z] = f_S[2];
}

static int check_axis(const HsModelData *d, const unsigned vr[3], const char *what, char *msg,
                      size_t msg_len) {
    const double a[3] = {d->v[vr[0]], d->v[vr[1]], d->v[vr[2]]};
    if (!(norm3(a) > 1e-9)) {
        snprintf(msg, msg_len, "%s must be a non-zero vector (got %g %g %g)", what, a[0], a[1],
                 a[2]);
        return 1;
    }
    return 0;
}

int hs_model_check_parameters(const HsModelData *d, char *msg, size_t msg_len) {
    char what[64];
    size_t i;
    for (i = 0; i < NJ; i++) {
        snprintf(what, sizeof what, "the axis of joint %lu", (unsigned long)(i + 1));
        if (check_axis(d, JOINT_AXIS_VR[i], what, msg, msg_len)) {
            return 1;
        }
        if (!(d->v[TIME_CONSTANT_VR[i]] > 0.0)) {
            snprintf(msg, msg_len, "joint_%lu_time_constant must be > 0", (unsigned long)(i + 1));
            return 1;
        }
    }
    if (check_axis(d, ENVIRONMENT_AXIS_VR, "environment_axis", msg, msg_len)) {
        return 1;
    }
    if (!(d->v[VR_internal_step] > 0.0)) {
        snprintf(msg, msg_len, "internal_step must be > 0");
        return 1;
    }
    return 0;
}

void hs_model_initialize(HsModelData *d) {
    size_t i;
    /* The arm starts at rest at its initial posture. */
    for (i = 0; i < NJ; i++) {
        d->x[i] = d->v[INITIAL_POSITION_VR[i]];
        d->x[NJ + i] = 0.0;
    }
    update_outputs(d);
}

int hs_model_step(HsModelData *d, double h, char *msg, size_t msg_len) {
    const double dt = d->v[VR_internal_step];
    double ratio = h / dt;
    double decay_full[NJ], command[NJ];
    long n, k;
    size_t i;

    if (ratio > (double)MAX_SUBSTEPS_PER_STEP) {
        snprintf(msg, msg_len, "communication step %g needs more than %ld internal steps", h,
                 MAX_SUBSTEPS_PER_STEP);
        return 1;
    }
    /* N = ceil(h/dt), tolerant to round-off when h is a multiple of dt */
    n = (long)ratio;
    if ((double)n < ratio - 1e-6) {
        n++;
    }
    if (n < 1) {
        n = 1;
    }
    for (i = 0; i < NJ; i++) {
        decay_full[i] = exp(-dt / d->v[TIME_CONSTANT_VR[i]]);
        command[i] = d->v[COMMAND_VR[i]];
    }
    for (k = 0; k < n; k++) {
        const int last = (k == n - 1);
        const double hs = last ? h - (double)(n - 1) * dt : dt;
        for (i = 0; i < NJ; i++) {
            const double a = (last && hs != dt) ? exp(-hs / d->v[TIME_CONSTANT_VR[i]])
                                                : decay_full[i];
            d->x[NJ + i] = a * d->x[NJ + i] + (1.0 - a) * command[i];
            d->x[i] += hs * d->x[NJ + i];
        }
    }
    for (i = 0; i < 2 * NJ; i++) {
        if (!isfinite(d->x[i])) {
            snprintf(msg, msg_len, "joint state is not finite");
            return 1;
        }
    }
    update_outputs(d);
    return 0;
}
