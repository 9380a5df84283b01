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
 * With output_lead = 1 every output reports the joints one internal step
 * ahead of the lag, under the held command (a one-step predictor): a Jacobi
 * co-simulation master passes each output on one communication step late,
 * and the lead cancels that step in the loop through the arm, so that the
 * controller's sample acts on the plant step right after the state it read,
 * as in the project's Drake loop (docs/fmus.md measures both).
 *
 * Kinematics (serial_chain.c, shared with the controller FMU, and the same
 * chain_* parameters): X_WT(q) = A_0 Rot(a_1, q_1) A_1 ... Rot(a_n, q_n) A_n.
 * The outputs at the end of each step are the joint state, the TCP pose
 * (position, unit quaternion w >= 0) and spatial velocity [w; v] = J q' in
 * the world frame W, and the tool position and velocity along the
 * environment axis a: tool_position = a . p_WT - offset, tool_velocity =
 * a . v_WT.
 *
 * The environment's force F = `contact_force` (>= 0 when the environment
 * pushes back) acts on the tool at the TCP along -a.  The tool is massless
 * (no gravity, no inertia), so the wrist sensor reads that force alone:
 * the wrench the tool exerts on the environment, +F a at the TCP, is output
 *   - about the TCP in W (wrench_tcp_*: the Python controller's
 *     F_TCP_W_measured), and
 *   - about the sensor frame's origin in the sensor frame S (wrench_sensor_*:
 *     f_S = R_SW F a, tau_S = p_ST_S x f_S; S is given by its pose X_TS
 *     in the TCP frame, the sensor_frame_* parameters).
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
#if 4 * NJ > HS_MAX_STATES
#error "HS_MAX_STATES is too small for the arm's joint states"
#endif

/* d->x: the lag's state [q; q'] (eq. 6), then the joints' state [q; q'] the outputs
 * report: the lag's with output_lead = 0, the lag's one internal step ahead under the
 * held command with output_lead = 1. */
#define LAG 0
#define JOINTS (2 * NJ)
#if NJ > HS_CHAIN_MAX_JOINTS
#error "more joints than serial_chain.h accepts"
#endif

#define MAX_SUBSTEPS_PER_STEP 100000000L

/* Value references of the fixed transforms: 9 rotation entries (row-major), then p. */
static const unsigned CHAIN_VR[NJ + 1][12] = HS_ARM_CHAIN_VRS;
static const unsigned AXIS_VR[NJ][3] = HS_ARM_AXIS_VRS;
static const unsigned SENSOR_FRAME_VR[12] = HS_ARM_SENSOR_FRAME_VRS;
static const unsigned TIME_CONSTANT_VR[NJ] = HS_ARM_TIME_CONSTANT_VRS;
static const unsigned INITIAL_POSITION_VR[NJ] = HS_ARM_INITIAL_POSITION_VRS;
static const unsigned COMMAND_VR[NJ] = HS_ARM_VELOCITY_COMMAND_VRS;
static const unsigned POSITION_VR[NJ] = HS_ARM_POSITION_VRS;
static const unsigned VELOCITY_VR[NJ] = HS_ARM_VELOCITY_VRS;
static const unsigned TCP_POSE_VR[7] = HS_ARM_TCP_POSE_VRS;       /* qw qx qy qz x y z */
static const unsigned TCP_TWIST_VR[6] = HS_ARM_TCP_TWIST_VRS;     /* wx wy wz vx vy vz */
static const unsigned WRENCH_TCP_VR[6] = HS_ARM_WRENCH_TCP_VRS;   /* tx ty tz fx fy fz */
static const unsigned WRENCH_SENSOR_VR[6] = HS_ARM_WRENCH_SENSOR_VRS;
static const unsigned ENVIRONMENT_AXIS_VR[3] = HS_ARM_ENVIRONMENT_AXIS_VRS;

static void transform_parameter(const HsModelData *d, const unsigned vr[12], HsTransform *X) {
    int k;
    for (k = 0; k < 9; k++) {
        X->R[k] = d->v[vr[k]];
    }
    for (k = 0; k < 3; k++) {
        X->p[k] = d->v[vr[9 + k]];
    }
}

static double norm3(const double a[3]) { return sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }

/* The kinematic chain: X_WT and the TCP Jacobian (6 x NJ) at the state's q. */
static int chain_kinematics(const HsModelData *d, HsTransform *X_WT, double J[]) {
    HsTransform fixed[NJ + 1];
    double axes[3 * NJ];
    size_t i;
    int k;
    for (i = 0; i <= NJ; i++) {
        transform_parameter(d, CHAIN_VR[i], &fixed[i]);
    }
    for (i = 0; i < NJ; i++) {
        for (k = 0; k < 3; k++) {
            axes[3 * i + k] = d->v[AXIS_VR[i][k]];
        }
    }
    return hs_chain_kinematics(NJ, fixed, axes, &d->x[JOINTS], X_WT, J);
}

/* All outputs from the joint state and the (held) force input. */
static void update_outputs(HsModelData *d) {
    HsTransform X_WT, X_TS, X_WS;
    double J[6 * NJ], V[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0}, quat[4], a_W[3], f_W[3], f_S[3];
    double p_ST_S[3];
    const double force = d->v[VR_contact_force];
    const double axis_norm = norm3((const double[3]){d->v[ENVIRONMENT_AXIS_VR[0]],
                                                     d->v[ENVIRONMENT_AXIS_VR[1]],
                                                     d->v[ENVIRONMENT_AXIS_VR[2]]});
    size_t i;
    int r, c;
    for (i = 0; i < NJ; i++) {
        d->v[POSITION_VR[i]] = d->x[JOINTS + i];
        d->v[VELOCITY_VR[i]] = d->x[JOINTS + NJ + i];
    }
    if (chain_kinematics(d, &X_WT, J) != 0) {
        /* a zero axis (rejected at exitInitializationMode): finite placeholders */
        for (i = 0; i < 6 * NJ; i++) {
            J[i] = 0.0;
        }
        transform_parameter(d, CHAIN_VR[0], &X_WT);
    }
    for (r = 0; r < 6; r++) {
        for (i = 0; i < NJ; i++) {
            V[r] += J[r * NJ + i] * d->x[JOINTS + NJ + i];
        }
        d->v[TCP_TWIST_VR[r]] = V[r];
    }
    hs_quaternion_from_matrix(X_WT.R, quat);
    for (r = 0; r < 4; r++) {
        d->v[TCP_POSE_VR[r]] = quat[0] < 0.0 ? -quat[r] : quat[r]; /* w >= 0 */
    }
    for (r = 0; r < 3; r++) {
        d->v[TCP_POSE_VR[4 + r]] = X_WT.p[r];
        a_W[r] = d->v[ENVIRONMENT_AXIS_VR[r]] / axis_norm;
    }
    d->v[VR_tool_position] =
        a_W[0] * X_WT.p[0] + a_W[1] * X_WT.p[1] + a_W[2] * X_WT.p[2] - d->v[VR_environment_offset];
    d->v[VR_tool_velocity] = a_W[0] * V[3] + a_W[1] * V[4] + a_W[2] * V[5];

    /* The wrench of the tool on the environment: force +F a at the TCP. */
    for (r = 0; r < 3; r++) {
        f_W[r] = force * a_W[r];
        d->v[WRENCH_TCP_VR[r]] = 0.0;
        d->v[WRENCH_TCP_VR[3 + r]] = f_W[r];
    }
    /* In S (X_WS = X_WT X_TS): f_S = R_WS^T f_W; about S's origin, tau_S = p_ST_S x f_S
     * with p_ST_S = -R_TS^T p_TS. */
    transform_parameter(d, SENSOR_FRAME_VR, &X_TS);
    hs_transform_compose(&X_WT, &X_TS, &X_WS);
    for (r = 0; r < 3; r++) {
        f_S[r] = 0.0;
        p_ST_S[r] = 0.0;
        for (c = 0; c < 3; c++) {
            f_S[r] += X_WS.R[3 * c + r] * f_W[c];
            p_ST_S[r] -= X_TS.R[3 * c + r] * X_TS.p[c];
        }
    }
    d->v[WRENCH_SENSOR_VR[0]] = p_ST_S[1] * f_S[2] - p_ST_S[2] * f_S[1];
    d->v[WRENCH_SENSOR_VR[1]] = p_ST_S[2] * f_S[0] - p_ST_S[0] * f_S[2];
    d->v[WRENCH_SENSOR_VR[2]] = p_ST_S[0] * f_S[1] - p_ST_S[1] * f_S[0];
    for (r = 0; r < 3; r++) {
        d->v[WRENCH_SENSOR_VR[3 + r]] = f_S[r];
    }
}

/* 0 if R (row-major) is a rotation to round-off (R R^T = I, det = +1). */
static int check_rotation(const HsModelData *d, const unsigned vr[12], const char *what,
                          char *msg, size_t msg_len) {
    HsTransform X;
    double worst = 0.0, det;
    int r, c, k;
    transform_parameter(d, vr, &X);
    for (r = 0; r < 3; r++) {
        for (c = 0; c < 3; c++) {
            double dot = 0.0;
            for (k = 0; k < 3; k++) {
                dot += X.R[3 * r + k] * X.R[3 * c + k];
            }
            dot -= (r == c) ? 1.0 : 0.0;
            worst = fabs(dot) > worst ? fabs(dot) : worst;
        }
    }
    det = X.R[0] * (X.R[4] * X.R[8] - X.R[5] * X.R[7]) -
          X.R[1] * (X.R[3] * X.R[8] - X.R[5] * X.R[6]) +
          X.R[2] * (X.R[3] * X.R[7] - X.R[4] * X.R[6]);
    if (!(worst < 1e-9) || !(det > 0.0)) {
        snprintf(msg, msg_len, "the rotation of %s is not a rotation matrix "
                 "(|R R^T - I| = %g, det = %g)", what, worst, det);
        return 1;
    }
    return 0;
}

int hs_model_check_parameters(const HsModelData *d, char *msg, size_t msg_len) {
    char what[64];
    size_t i;
    for (i = 0; i <= NJ; i++) {
        snprintf(what, sizeof what, "chain_T%lu", (unsigned long)i);
        if (check_rotation(d, CHAIN_VR[i], what, msg, msg_len)) {
            return 1;
        }
    }
    if (check_rotation(d, SENSOR_FRAME_VR, "sensor_frame", msg, msg_len)) {
        return 1;
    }
    for (i = 0; i < NJ; i++) {
        const double a[3] = {d->v[AXIS_VR[i][0]], d->v[AXIS_VR[i][1]], d->v[AXIS_VR[i][2]]};
        if (!(norm3(a) > 1e-9)) {
            snprintf(msg, msg_len, "chain_axis%lu must be a non-zero vector", (unsigned long)(i + 1));
            return 1;
        }
        if (!(d->v[TIME_CONSTANT_VR[i]] > 0.0)) {
            snprintf(msg, msg_len, "time_constant_%lu must be > 0", (unsigned long)(i + 1));
            return 1;
        }
    }
    {
        const double a[3] = {d->v[ENVIRONMENT_AXIS_VR[0]], d->v[ENVIRONMENT_AXIS_VR[1]],
                             d->v[ENVIRONMENT_AXIS_VR[2]]};
        if (!(norm3(a) > 1e-9)) {
            snprintf(msg, msg_len, "environment_axis must be a non-zero vector");
            return 1;
        }
    }
    if (!(d->v[VR_internal_step] > 0.0)) {
        snprintf(msg, msg_len, "internal_step must be > 0");
        return 1;
    }
    if (d->v[VR_output_lead] != 0.0 && d->v[VR_output_lead] != 1.0) {
        snprintf(msg, msg_len, "output_lead must be 0 or 1 (got %g)", d->v[VR_output_lead]);
        return 1;
    }
    return 0;
}

void hs_model_initialize(HsModelData *d) {
    size_t i;
    /* The arm starts at rest at its initial posture. */
    for (i = 0; i < NJ; i++) {
        d->x[LAG + i] = d->x[JOINTS + i] = d->v[INITIAL_POSITION_VR[i]];
        d->x[LAG + NJ + i] = d->x[JOINTS + NJ + i] = 0.0;
    }
    update_outputs(d);
}

int hs_model_step(HsModelData *d, double h, char *msg, size_t msg_len) {
    const double dt = d->v[VR_internal_step];
    const int lead = d->v[VR_output_lead] == 1.0;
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
            d->x[LAG + NJ + i] = a * d->x[LAG + NJ + i] + (1.0 - a) * command[i];
            d->x[LAG + i] += hs * d->x[LAG + NJ + i];
        }
    }
    for (i = 0; i < NJ; i++) {
        double v = d->x[LAG + NJ + i];
        if (lead) { /* one more internal step under the held command, not kept */
            v = decay_full[i] * v + (1.0 - decay_full[i]) * command[i];
        }
        d->x[JOINTS + NJ + i] = v;
        d->x[JOINTS + i] = d->x[LAG + i] + (lead ? dt * v : 0.0);
    }
    for (i = 0; i < 4 * NJ; i++) {
        if (!isfinite(d->x[i])) {
            snprintf(msg, msg_len, "joint state is not finite");
            return 1;
        }
    }
    update_outputs(d);
    return 0;
}
