/*
 * hybrid_controller.c - the velocity-based hybrid force/motion controller
 * (Listmann, Hans, Wahrburg, Fig. 1) as a Co-Simulation FMU, FMI 2.0 and 3.0.
 *
 * The reference is the Python controller path of hybrid_systems
 * (control/laws.py: modified_velocity_command, classical_velocity_command,
 * contact_switch_transition; control/decoupled.py: decoupled_velocity_command;
 * control/systems.py: HybridForceMotionController;
 * control/switch_reference.py: ContactSwitch).  This file computes the same
 * sample from the same inputs; tests/test_controller_fmu.py ties the two.
 *
 * One communication step is one controller sample: doStep(t, h) reads the
 * inputs set before it (their values at t), runs the contact switch at t,
 * computes the joint velocity command q'_r(t) and outputs it; the command is
 * meant to be held over [t, t + h) (zero-order hold).  h equals
 * sample_period, or divides it: then the steps that start on a multiple of
 * sample_period sample and the others hold the outputs, so that a master
 * stepping every FMU at the plant's step applies the command one plant step
 * after its sample, as the Drake loop does (instead of one whole sample
 * later).
 *
 *   modified (scheme = 1, eqs. 12a, 12b):
 *     q'_r = K_P (S_perp J)^+ x_e + (S J)^+ (D^-1 (f_d - f) - P J q') + (I - J^+ J) zeta
 *   classical (scheme = 2, section 2.2):
 *     q'_r = K_P J^+ S_perp x_e + J^+ S D^-1 (f_d - f) + (I - J^+ J) zeta
 *   decoupled (scheme = 3, docs/decoupled_controller.md section 7;
 *   control/decoupled.py: decoupled_velocity_command):
 *     q'_r = K_P (S_perp J)^+ x_e + (S J N_p)^+ (D^-1 (f_d - f) - P J q') + (I - J^+ J) zeta,
 *     N_p = I - V_r V_r^T from the undamped SVD of S_perp J, (S J N_p)^+ damped with
 *     force_pinv_damping / force_manipulability_threshold; with position_inverse = 1
 *     the position part is k_bar K_P^(1/2) (S_perp J K_P^(1/2))^+ x_e (section 8)
 *
 * J: the task rows of the TCP's spatial Jacobian in W (serial_chain.c), x_e =
 * [rotation vector of R_d R^T; p_d - p], f the measured wrench (tool on
 * environment, [torque; force] in W) with the deadband in force rows, S the
 * selection (the internal contact switch, or the selection inputs), every
 * pseudo-inverse the damped one of dense_pinv.c.
 *
 * Variables: the generated HybridController<n>_vars.h (from
 * hybrid_systems/fmu_build.py); every vector's entries have consecutive value
 * references, so VR_name_1 + i addresses entry i.
 */
#include "model.h"
#include "HybridController_vars.h"

#include "dense_pinv.h"
#include "serial_chain.h"

#include <float.h>
#include <math.h>
#include <stdio.h>

const char HS_MODEL_IDENTIFIER[] = HS_GENERATED_IDENTIFIER;
const char HS_MODEL_TOKEN[] = HS_GENERATED_TOKEN;
const size_t HS_MODEL_NUM_VARS = HS_GENERATED_NUM_VARS;
const HsVarInfo HS_MODEL_VARS[] = HS_GENERATED_VAR_TABLE;
#ifdef HS_TEST_HOOKS
const unsigned HS_MODEL_FAIL_AT_TIME_VR = VR_fail_at_time;
const unsigned HS_MODEL_ABORT_AT_TIME_VR = VR_abort_at_time;
#endif

#define NJ HC_NUM_JOINTS
#define V(name) (d->v[VR_##name])
#define VEC(name, i) (d->v[VR_##name + (unsigned)(i)])

/* The switch state in d->x: mode (6), lost_since (6, NaN: not lost), first
 * switch time (NaN before). */
#define X_MODE 0
#define X_LOST 6
#define X_SWITCH_TIME 12

#if NJ > HS_PINV_MAX_COLS || NJ > HS_CHAIN_MAX_JOINTS
#error "too many joints for dense_pinv.c / serial_chain.c"
#endif

static int is_flag(double x) { return x == 0.0 || x == 1.0; }

int hs_model_check_parameters(const HsModelData *d, char *msg, size_t msg_len) {
    int i, rows = 0;
    const char *flags[] = {"feedforward_reference_velocity", "clamp_null_space", "contact_switch",
                           "initial_force_controlled"};
    const double flag_values[] = {V(feedforward_reference_velocity), V(clamp_null_space),
                                  V(contact_switch), V(initial_force_controlled)};
    if (!(V(scheme) == 1.0 || V(scheme) == 2.0 || V(scheme) == 3.0)) {
        snprintf(msg, msg_len, "scheme must be 1 (modified), 2 (classical) or 3 (decoupled); "
                 "got %g", V(scheme));
        return 1;
    }
    if (!is_flag(V(position_inverse))) {
        snprintf(msg, msg_len, "position_inverse must be 0 (joint) or 1 (gain_weighted); got %g",
                 V(position_inverse));
        return 1;
    }
    if (V(scheme) == 3.0 && V(position_inverse) == 1.0 && !(V(cartesian_position_gain) > 0.0)) {
        snprintf(msg, msg_len, "cartesian_position_gain must be > 0; got %g",
                 V(cartesian_position_gain));
        return 1;
    }
    for (i = 0; i < 4; i++) {
        if (!is_flag(flag_values[i])) {
            snprintf(msg, msg_len, "%s must be 0 or 1; got %g", flags[i], flag_values[i]);
            return 1;
        }
    }
    for (i = 0; i < 6; i++) {
        if (!is_flag(VEC(task_row_rx, i)) || !is_flag(VEC(switch_rx, i))) {
            snprintf(msg, msg_len, "task_row_* and switch_* must be 0 or 1 (direction %d)", i);
            return 1;
        }
        rows += VEC(task_row_rx, i) == 1.0;
    }
    if (rows == 0) {
        snprintf(msg, msg_len, "at least one task_row_* must be 1");
        return 1;
    }
    if (!(V(null_space) == 0.0 || V(null_space) == 1.0 || V(null_space) == 2.0)) {
        snprintf(msg, msg_len, "null_space must be 0 (none), 1 (posture) or 2 (joint limits); "
                 "got %g", V(null_space));
        return 1;
    }
    if (!(V(release_threshold_force) > 0.0 &&
          V(release_threshold_force) <= V(switch_threshold_force)) ||
        !(V(release_threshold_torque) > 0.0 &&
          V(release_threshold_torque) <= V(switch_threshold_torque))) {
        snprintf(msg, msg_len, "release thresholds must be in (0, switch threshold]");
        return 1;
    }
    for (i = 0; i < NJ; i++) {
        const double *a = &VEC(chain_axis1_x, 3 * i);
        if (!(a[0] * a[0] + a[1] * a[1] + a[2] * a[2] > 0.0)) {
            snprintf(msg, msg_len, "chain_axis%d is zero", i + 1);
            return 1;
        }
    }
    return 0;
}

static void write_selection_outputs(HsModelData *d, const double selection6[6]) {
    int i;
    for (i = 0; i < 6; i++) {
        VEC(selection_active_rx, i) = selection6[i];
    }
}

void hs_model_initialize(HsModelData *d) {
    int i;
    double selection6[6];
    for (i = 0; i < 6; i++) {
        d->x[X_MODE + i] = (V(initial_force_controlled) == 1.0 && VEC(switch_rx, i) == 1.0)
                               ? 1.0 : 0.0;
        d->x[X_LOST + i] = NAN;
        selection6[i] = V(contact_switch) == 1.0 ? d->x[X_MODE + i] : VEC(selection_rx, i);
    }
    d->x[X_SWITCH_TIME] = NAN;
    for (i = 0; i < NJ; i++) {
        VEC(qdot_cmd_1, i) = 0.0; /* the command before the first sample */
    }
    write_selection_outputs(d, selection6);
    V(has_switched) = 0.0;
    V(first_switch_time) = 0.0;
}

/* laws.contact_switch_transition at time t with the measured |f|. */
static void contact_switch(HsModelData *d, double t) {
    int i;
    const double return_after = V(return_to_position_after);
    for (i = 0; i < 6; i++) {
        const double value = fabs(VEC(wrench_measured_tx, i));
        const double threshold = i < 3 ? V(switch_threshold_torque) : V(switch_threshold_force);
        const double release = i < 3 ? V(release_threshold_torque) : V(release_threshold_force);
        double *mode = &d->x[X_MODE + i], *lost = &d->x[X_LOST + i];
        if (VEC(switch_rx, i) == 1.0 && value > threshold && *mode < 0.5) {
            *mode = 1.0;
            if (isnan(d->x[X_SWITCH_TIME])) {
                d->x[X_SWITCH_TIME] = t;
            }
        }
        if (!(*mode > 0.5)) {
            continue;
        }
        if (!(value < release)) {
            *lost = NAN; /* contact regained (or never lost) */
        } else if (return_after > 0.0) {
            if (isnan(*lost)) {
                *lost = t;
            }
            if (t - *lost >= return_after) {
                *mode = 0.0;
                *lost = NAN;
            }
        }
    }
}

/* Rotation vector of the quaternion q_d * conj(q) (laws.orientation_error_quaternion_scalars). */
static int orientation_error(const double q1[4], const double q2[4], double e[3]) {
    const double w1 = q1[0], x1 = q1[1], y1 = q1[2], z1 = q1[3];
    const double w2 = q2[0], x2 = q2[1], y2 = q2[2], z2 = q2[3];
    double n1 = sqrt(w1 * w1 + x1 * x1 + y1 * y1 + z1 * z1);
    double n2 = sqrt(w2 * w2 + x2 * x2 + y2 * y2 + z2 * z2);
    double w, x, y, z, vnorm, scale;
    if (!(n1 > 1e-12 && n2 > 1e-12)) {
        return 1;
    }
    w = w2 * w1 + x2 * x1 + y2 * y1 + z2 * z1;
    x = -w2 * x1 + x2 * w1 - y2 * z1 + z2 * y1;
    y = -w2 * y1 + x2 * z1 + y2 * w1 - z2 * x1;
    z = -w2 * z1 - x2 * y1 + y2 * x1 + z2 * w1;
    if (w < 0.0) {
        w = -w;
        x = -x;
        y = -y;
        z = -z;
    }
    vnorm = sqrt(x * x + y * y + z * z);
    if (vnorm < 1e-300) {
        e[0] = e[1] = e[2] = 0.0;
        return 0;
    }
    scale = 2.0 * atan2(vnorm, w) / vnorm;
    e[0] = x * scale;
    e[1] = y * scale;
    e[2] = z * scale;
    return 0;
}

/* zeta of the null-space configuration (laws.posture_zeta, joint_limit_zeta,
 * clamp_null_space_vector); returns 0 when there is none. */
static int null_space_vector(const HsModelData *d, const double q[], const double qd[],
                             double zeta[]) {
    int i;
    const double gain = V(null_space_gain);
    if (V(null_space) == 0.0) {
        return 0;
    }
    for (i = 0; i < NJ; i++) {
        if (V(null_space) == 1.0) {
            zeta[i] = gain * (VEC(q_rest_1, i) - q[i]);
        } else {
            const double low = VEC(q_lower_1, i) + V(null_space_margin);
            const double high = VEC(q_upper_1, i) - V(null_space_margin);
            zeta[i] = q[i] < low ? gain * (low - q[i]) : (q[i] > high ? gain * (high - q[i]) : 0.0);
        }
    }
    if (V(clamp_null_space) == 1.0) {
        double limit = 0.0, size = 0.0;
        for (i = 0; i < NJ; i++) {
            limit += qd[i] * qd[i];
            size += zeta[i] * zeta[i];
        }
        limit = sqrt(limit);
        size = sqrt(size);
        if (!(size <= limit || size == 0.0)) {
            for (i = 0; i < NJ; i++) {
                zeta[i] *= limit / size;
            }
        }
    }
    return 1;
}

/* One sample's task-row quantities. */
typedef struct {
    int m, rows[6];
    double J[6 * NJ];           /* task rows, row-major m x NJ */
    double x_e[6], f[6], f_d[6], ff[6], s[6];
    int force[6], position[6], n_force, n_position;
} Sample;

static void picked(const int which[], int count, const double full[], double out[]) {
    int i;
    for (i = 0; i < count; i++) {
        out[i] = full[which[i]];
    }
}

static void picked_rows(const Sample *S, const int which[], int count, double out[]) {
    int i, j;
    for (i = 0; i < count; i++) {
        for (j = 0; j < NJ; j++) {
            out[i * NJ + j] = S->J[which[i] * NJ + j];
        }
    }
}

static int factor_with(int k, const double A[], double damping, double threshold, HsPinv *p,
                       char *msg, size_t msg_len) {
    if (hs_pinv_factor(k, NJ, A, damping, threshold, p) != 0) {
        snprintf(msg, msg_len, "the Jacobi SVD of a %d x %d block did not converge", k, NJ);
        return 1;
    }
    return 0;
}

static int factor(const HsModelData *d, int k, const double A[], HsPinv *p, char *msg,
                  size_t msg_len) {
    return factor_with(k, A, V(pinv_damping), V(manipulability_threshold), p, msg, msg_len);
}

/* D^-1 (f_d - f) per task row (f deadbanded in the force rows). */
static void force_velocity(const HsModelData *d, const Sample *S, double cv[]) {
    int i;
    for (i = 0; i < S->m; i++) {
        const int r = S->rows[i];
        cv[i] = (S->f_d[i] - S->f[i]) / VEC(damping_rx, r);
    }
}

static int modified_law(const HsModelData *d, const Sample *S, const double qd[],
                        const double *zeta, double q_r[], char *msg, size_t msg_len) {
    HsPinv pos, frc, full;
    const HsPinv *full_p = NULL;
    double A[6 * NJ], y[6], x[NJ];
    int i, j;
    for (j = 0; j < NJ; j++) {
        q_r[j] = 0.0;
    }
    if (S->n_position) {
        picked_rows(S, S->position, S->n_position, A);
        if (factor(d, S->n_position, A, &pos, msg, msg_len)) return 1;
        if (!S->n_force) full_p = &pos;
        picked(S->position, S->n_position, S->x_e, y);
        hs_pinv_apply(&pos, y, x);
        for (j = 0; j < NJ; j++) q_r[j] = VEC(position_gain_1, j) * x[j];
        if (V(feedforward_reference_velocity) == 1.0) {
            picked(S->position, S->n_position, S->ff, y);
            hs_pinv_apply(&pos, y, x);
            for (j = 0; j < NJ; j++) q_r[j] += x[j];
        }
    }
    if (S->n_force) {
        double cv[6], any_p = 0.0;
        force_velocity(d, S, cv);
        for (i = 0; i < S->m; i++) any_p += VEC(velocity_feedback_rx, S->rows[i]) > 0.0;
        if (any_p > 0.0) {
            for (i = 0; i < S->m; i++) {
                double v = 0.0;
                for (j = 0; j < NJ; j++) v += S->J[i * NJ + j] * qd[j];
                cv[i] = cv[i] - VEC(velocity_feedback_rx, S->rows[i]) * v;
            }
        }
        picked_rows(S, S->force, S->n_force, A);
        if (factor(d, S->n_force, A, &frc, msg, msg_len)) return 1;
        if (!S->n_position) full_p = &frc;
        picked(S->force, S->n_force, cv, y);
        hs_pinv_apply(&frc, y, x);
        for (j = 0; j < NJ; j++) q_r[j] = q_r[j] + x[j];
    }
    if (zeta != NULL) {
        if (full_p == NULL) {
            if (factor(d, S->m, S->J, &full, msg, msg_len)) return 1;
            full_p = &full;
        }
        for (i = 0; i < S->m; i++) {
            y[i] = 0.0;
            for (j = 0; j < NJ; j++) y[i] += S->J[i * NJ + j] * zeta[j];
        }
        hs_pinv_apply(full_p, y, x);
        for (j = 0; j < NJ; j++) q_r[j] += zeta[j] - x[j];
    }
    return 0;
}

static int classical_law(const HsModelData *d, const Sample *S, const double *zeta,
                         double q_r[], char *msg, size_t msg_len) {
    HsPinv full;
    double y[6], x[NJ];
    int i, j;
    if (factor(d, S->m, S->J, &full, msg, msg_len)) return 1;
    for (i = 0; i < S->m; i++) y[i] = S->s[i] > 0.5 ? 0.0 : S->x_e[i];
    hs_pinv_apply(&full, y, x);
    for (j = 0; j < NJ; j++) q_r[j] = VEC(position_gain_1, j) * x[j];
    if (V(feedforward_reference_velocity) == 1.0) {
        for (i = 0; i < S->m; i++) y[i] = S->s[i] > 0.5 ? 0.0 : S->ff[i];
        hs_pinv_apply(&full, y, x);
        for (j = 0; j < NJ; j++) q_r[j] = q_r[j] + x[j];
    }
    if (S->n_force) {
        force_velocity(d, S, y);
        for (i = 0; i < S->m; i++) if (!(S->s[i] > 0.5)) y[i] = 0.0;
        hs_pinv_apply(&full, y, x);
        for (j = 0; j < NJ; j++) q_r[j] += x[j];
    }
    if (zeta != NULL) {
        for (i = 0; i < S->m; i++) {
            y[i] = 0.0;
            for (j = 0; j < NJ; j++) y[i] += S->J[i * NJ + j] * zeta[j];
        }
        hs_pinv_apply(&full, y, x);
        for (j = 0; j < NJ; j++) q_r[j] += zeta[j] - x[j];
    }
    return 0;
}

/* J^+ (J zeta) subtracted from zeta: q_r += (I - J^+ J) zeta, J^+ damped as pinv_damping. */
static int add_null_space(const HsModelData *d, const Sample *S, const double zeta[],
                          double q_r[], char *msg, size_t msg_len) {
    HsPinv full;
    double y[6], x[NJ];
    int i, j;
    if (factor(d, S->m, S->J, &full, msg, msg_len)) return 1;
    for (i = 0; i < S->m; i++) {
        y[i] = 0.0;
        for (j = 0; j < NJ; j++) y[i] += S->J[i * NJ + j] * zeta[j];
    }
    hs_pinv_apply(&full, y, x);
    for (j = 0; j < NJ; j++) q_r[j] += zeta[j] - x[j];
    return 0;
}

/* A = J_f N_p = J_f - (J_f V_r) V_r^T (k_f x NJ, row-major): V_r the right
 * singular vectors of J_p whose singular values exceed max(k_p, NJ) eps sigma_1
 * (the undamped rank of J_p; damping changes the gains of a factorization,
 * not its vectors, so the damped factor `pos` of J_p serves). */
static void force_rows_in_position_null_space(const HsPinv *pos, const double J_f[], int k_f,
                                              double A[]) {
    double smax = 0.0, tol;
    int i, j, t;
    for (i = 0; i < pos->r; i++) smax = pos->sigma[i] > smax ? pos->sigma[i] : smax;
    tol = (double)(pos->k > pos->n ? pos->k : pos->n) * DBL_EPSILON * smax;
    for (i = 0; i < k_f * NJ; i++) A[i] = J_f[i];
    if (smax == 0.0) return; /* J_p = 0: N_p = I */
    for (t = 0; t < pos->r; t++) {
        const double *v = pos->right[t];
        if (!(pos->sigma[t] > tol)) continue;
        for (i = 0; i < k_f; i++) {
            double c = 0.0;
            for (j = 0; j < NJ; j++) c += J_f[i * NJ + j] * v[j];
            for (j = 0; j < NJ; j++) A[i * NJ + j] -= c * v[j];
        }
    }
}

/* q_r += (J_f N_p)^+ (D^-1 (f_d - f) - P J q')_f, the damped force correction of the
 * decoupled scheme; `pos` the factor of J_p (NULL without position rows: N_p = I). */
static int add_force_correction(const HsModelData *d, const Sample *S, const double qd[],
                                const HsPinv *pos, double q_r[], char *msg, size_t msg_len) {
    HsPinv frc;
    double J_f[6 * NJ], A[6 * NJ], y[6], x[NJ], cv[6];
    int i, j;
    force_velocity(d, S, cv);
    for (i = 0; i < S->m; i++) {
        const double p = VEC(velocity_feedback_rx, S->rows[i]);
        if (p > 0.0) {
            double v = 0.0;
            for (j = 0; j < NJ; j++) v += S->J[i * NJ + j] * qd[j];
            cv[i] -= p * v;
        }
    }
    picked_rows(S, S->force, S->n_force, J_f);
    if (pos != NULL) {
        force_rows_in_position_null_space(pos, J_f, S->n_force, A);
    } else {
        for (i = 0; i < S->n_force * NJ; i++) A[i] = J_f[i];
    }
    if (factor_with(S->n_force, A, V(force_pinv_damping), V(force_manipulability_threshold),
                    &frc, msg, msg_len)) return 1;
    picked(S->force, S->n_force, cv, y);
    hs_pinv_apply(&frc, y, x);
    for (j = 0; j < NJ; j++) q_r[j] += x[j];
    return 0;
}

/* The gain-weighted position part (position_inverse = 1, docs/decoupled_controller.md
 * section 8; decoupled.gain_weighted_position_command): q_r = k_bar W^(1/2)
 * (J_p W^(1/2))^+ (k_bar x_e + x'_d) / k_bar with W = K_P, i.e. W^(1/2) (J_p W^(1/2))^+
 * applied to k_bar x_e,p [+ x'_d,p], J_p W^(1/2) damped as pinv_damping. */
static int weighted_position_part(const HsModelData *d, const Sample *S, double q_r[],
                                  char *msg, size_t msg_len) {
    HsPinv weighted;
    double Jw[6 * NJ], root[NJ], y[6], x[NJ];
    int i, j;
    for (j = 0; j < NJ; j++) root[j] = sqrt(VEC(position_gain_1, j));
    picked_rows(S, S->position, S->n_position, Jw);
    for (i = 0; i < S->n_position; i++) {
        for (j = 0; j < NJ; j++) Jw[i * NJ + j] *= root[j];
    }
    if (factor(d, S->n_position, Jw, &weighted, msg, msg_len)) return 1;
    for (i = 0; i < S->n_position; i++) {
        const int r = S->position[i];
        y[i] = V(cartesian_position_gain) * S->x_e[r];
        if (V(feedforward_reference_velocity) == 1.0) y[i] += S->ff[r];
    }
    hs_pinv_apply(&weighted, y, x);
    for (j = 0; j < NJ; j++) q_r[j] = root[j] * x[j];
    return 0;
}

/* The decoupled law (docs/decoupled_controller.md section 7); with the joint position
 * part and no force row or no position row it is the modified law (N_p = I or no force
 * term), as in decoupled_velocity_command.  With the gain-weighted position part every
 * selection takes the path of decoupled._weighted_command. */
static int decoupled_law(const HsModelData *d, const Sample *S, const double qd[],
                         const double *zeta, double q_r[], char *msg, size_t msg_len) {
    HsPinv pos;
    double J_p[6 * NJ], y[6], x[NJ];
    int j;
    const int weighted = V(position_inverse) == 1.0;
    if (!weighted && !(S->n_force && S->n_position)) {
        return modified_law(d, S, qd, zeta, q_r, msg, msg_len);
    }
    for (j = 0; j < NJ; j++) q_r[j] = 0.0;
    if (S->n_position) {
        picked_rows(S, S->position, S->n_position, J_p);
        if (factor(d, S->n_position, J_p, &pos, msg, msg_len)) return 1;
    }
    if (weighted) {
        if (S->n_position && weighted_position_part(d, S, q_r, msg, msg_len)) return 1;
    } else {
        picked(S->position, S->n_position, S->x_e, y);
        hs_pinv_apply(&pos, y, x);
        for (j = 0; j < NJ; j++) q_r[j] = VEC(position_gain_1, j) * x[j];
        if (V(feedforward_reference_velocity) == 1.0) {
            picked(S->position, S->n_position, S->ff, y);
            hs_pinv_apply(&pos, y, x);
            for (j = 0; j < NJ; j++) q_r[j] += x[j];
        }
    }
    if (S->n_force &&
        add_force_correction(d, S, qd, S->n_position ? &pos : NULL, q_r, msg, msg_len)) {
        return 1;
    }
    return zeta != NULL ? add_null_space(d, S, zeta, q_r, msg, msg_len) : 0;
}

/* The TCP pose, J and the task-row quantities of the current inputs. */
static int make_sample(HsModelData *d, const double q[], const double selection6[6], Sample *S,
                       char *msg, size_t msg_len) {
    HsTransform fixed[NJ + 1], X_WT;
    double J6[6 * NJ], quat[4], e_R[3], x_e6[6], width[6], any_width = 0.0;
    int i, j;
    for (i = 0; i <= NJ; i++) {
        const double *T = &VEC(chain_T0_R11, 12 * i);
        for (j = 0; j < 9; j++) fixed[i].R[j] = T[j];
        for (j = 0; j < 3; j++) fixed[i].p[j] = T[9 + j];
    }
    if (hs_chain_kinematics(NJ, fixed, &VEC(chain_axis1_x, 0), q, &X_WT, J6) != 0) {
        snprintf(msg, msg_len, "the kinematic chain is invalid (zero joint axis)");
        return 1;
    }
    hs_quaternion_from_matrix(X_WT.R, quat);
    if (orientation_error(quat, &VEC(pose_desired_qw, 0), e_R) != 0) {
        snprintf(msg, msg_len, "pose_desired_q* is not a non-zero quaternion");
        return 1;
    }
    for (i = 0; i < 3; i++) {
        x_e6[i] = e_R[i];
        x_e6[3 + i] = VEC(pose_desired_x, i) - X_WT.p[i];
    }
    S->m = S->n_force = S->n_position = 0;
    for (i = 0; i < 6; i++) {
        double s = selection6[i];
        if (VEC(task_row_rx, i) != 1.0) continue;
        if (!(fabs(s) < 1e-9 || fabs(s - 1.0) < 1e-9)) {
            snprintf(msg, msg_len, "selection of direction %d must be 0 or 1; got %g", i, s);
            return 1;
        }
        S->rows[S->m] = i;
        for (j = 0; j < NJ; j++) S->J[S->m * NJ + j] = J6[i * NJ + j];
        S->x_e[S->m] = x_e6[i];
        S->f[S->m] = VEC(wrench_measured_tx, i);
        S->f_d[S->m] = VEC(wrench_desired_tx, i);
        S->ff[S->m] = VEC(twist_desired_wx, i);
        S->s[S->m] = s;
        width[S->m] = i < 3 ? V(torque_deadband) : V(force_deadband);
        any_width += width[S->m] > 0.0;
        if (s > 0.5) S->force[S->n_force++] = S->m;
        else S->position[S->n_position++] = S->m;
        S->m++;
    }
    if (any_width > 0.0) {
        for (i = 0; i < S->n_force; i++) {
            const int r = S->force[i];
            const double value = S->f[r], w = width[r];
            S->f[r] = value > w ? value - w : (value < -w ? value + w : 0.0);
        }
    }
    return 0;
}

int hs_model_step(HsModelData *d, double h, char *msg, size_t msg_len) {
    const double t = d->time;
    double q[NJ], qd[NJ], zeta[NJ], q_r[NJ], selection6[6];
    Sample S;
    int i, has_zeta, failed;
    const double steps_per_sample = V(sample_period) / h;
    const double whole = floor(steps_per_sample + 0.5);
    const double phase = t / V(sample_period) - floor(t / V(sample_period) + 0.5);
    if (!(whole >= 1.0) || fabs(steps_per_sample - whole) > 1e-9 * steps_per_sample) {
        snprintf(msg, msg_len, "the communication step %.17g s neither is nor divides the "
                 "controller's sample_period %.17g s", h, V(sample_period));
        return 1;
    }
    /* A finer communication grid (a co-simulation master whose base step is the
     * plant's): sample at the steps that start on a multiple of sample_period,
     * hold the command (and the switch) over the others. */
    if (fabs(phase) * whole > 1e-6) {
        return 0;
    }
    for (i = 0; i < NJ; i++) {
        q[i] = VEC(q_1, i);
        qd[i] = VEC(qd_1, i);
    }
    if (V(contact_switch) == 1.0) {
        contact_switch(d, t);
    }
    for (i = 0; i < 6; i++) {
        selection6[i] = V(contact_switch) == 1.0 ? d->x[X_MODE + i] : VEC(selection_rx, i);
    }
    if (make_sample(d, q, selection6, &S, msg, msg_len) != 0) {
        return 1;
    }
    has_zeta = null_space_vector(d, q, qd, zeta);
    if (V(scheme) == 1.0) {
        failed = modified_law(d, &S, qd, has_zeta ? zeta : NULL, q_r, msg, msg_len);
    } else if (V(scheme) == 2.0) {
        failed = classical_law(d, &S, has_zeta ? zeta : NULL, q_r, msg, msg_len);
    } else {
        failed = decoupled_law(d, &S, qd, has_zeta ? zeta : NULL, q_r, msg, msg_len);
    }
    if (failed) {
        return 1;
    }
    for (i = 0; i < NJ; i++) {
        if (!isfinite(q_r[i])) {
            snprintf(msg, msg_len, "the command of joint %d is not finite at t = %g", i + 1, t);
            return 1;
        }
        VEC(qdot_cmd_1, i) = q_r[i];
    }
    write_selection_outputs(d, selection6);
    V(has_switched) = isnan(d->x[X_SWITCH_TIME]) ? 0.0 : 1.0;
    V(first_switch_time) = isnan(d->x[X_SWITCH_TIME]) ? 0.0 : d->x[X_SWITCH_TIME];
    return 0;
}
