/*
 * guided_spring.c - physics of the GuidedSpring environment FMU (shared by the
 * FMI 2.0 and FMI 3.0 builds).
 *
 * A plate of mass m slides on a guide along the axis coordinate s
 * (s > 0 = compression, i.e. the direction the tool pushes).  It is held by a
 * linear spring k with viscous guide damping c about s = 0 and limited to
 * 0 <= s <= travel by stiff, damped end stops.  The tool touches the plate
 * through a penalty contact with penetration d = tool_position - s:
 *
 *     F_contact = max(0, k_c*d + c_c*(tool_velocity - s_dot))   if d > 0
 *               = 0                                              otherwise
 *     m*s_ddot  = F_contact - k*s - c*s_dot + F_stop
 *
 * Integration: symplectic (semi-implicit) Euler with a fixed internal step:
 *     v[n+1] = v[n] + dt * a(s[n], v[n], t[n]);   s[n+1] = s[n] + dt * v[n+1]
 * The communication step h is split into N = ceil(h/internal_step) sub-steps,
 * the last one shortened so that they add up to h exactly.  Inputs are held
 * over the communication step, except that the tool position is extrapolated
 * linearly with the (held) tool velocity: x_tool(t_c + tau) = x0 + v0*tau.
 */
#include "model.h"
#include "GuidedSpring_vars.h"

#include <math.h>
#include <stdio.h>

const char HS_MODEL_IDENTIFIER[] = "GuidedSpring";
const char HS_MODEL_TOKEN[] = HS_GENERATED_TOKEN;
const size_t HS_MODEL_NUM_VARS = HS_GENERATED_NUM_VARS;
const HsVarInfo HS_MODEL_VARS[] = HS_GENERATED_VAR_TABLE;
#ifdef HS_TEST_HOOKS
const unsigned HS_MODEL_FAIL_AT_TIME_VR = VR_fail_at_time;
const unsigned HS_MODEL_ABORT_AT_TIME_VR = VR_abort_at_time;
#endif

#define X_POS 0
#define X_VEL 1

#define DIVERGENCE_LIMIT 10.0      /* m */
#define MAX_SUBSTEPS_PER_STEP 100000000L

static double contact_force(const HsModelData *d, double s, double s_dot, double x_tool,
                            double v_tool) {
    double pen = x_tool - s;
    double f;
    if (pen <= 0.0) {
        return 0.0;
    }
    f = d->v[VR_contact_stiffness] * pen + d->v[VR_contact_damping] * (v_tool - s_dot);
    return f > 0.0 ? f : 0.0; /* no adhesion */
}

/* End stop force (N, along +s): a one-sided spring-damper at each limit that
 * only pushes the plate back into the travel range. */
static double end_stop_force(const HsModelData *d, double s, double s_dot) {
    double k = d->v[VR_end_stop_stiffness];
    double c = d->v[VR_end_stop_damping];
    double travel = d->v[VR_travel];
    double f;
    if (s < 0.0) {
        f = -k * s - c * s_dot;
        return f > 0.0 ? f : 0.0;
    }
    if (s > travel) {
        f = -k * (s - travel) - c * s_dot;
        return f < 0.0 ? f : 0.0;
    }
    return 0.0;
}

static void update_outputs(HsModelData *d, double x_tool, double v_tool) {
    double s = d->x[X_POS];
    double s_dot = d->x[X_VEL];
    d->v[VR_contact_force] = contact_force(d, s, s_dot, x_tool, v_tool);
    d->v[VR_plate_position] = s;
    d->v[VR_plate_velocity] = s_dot;
    d->v[VR_compression] = s;
}

int hs_model_check_parameters(const HsModelData *d, char *msg, size_t msg_len) {
    if (!(d->v[VR_plate_mass] > 0.0)) {
        snprintf(msg, msg_len, "plate_mass must be > 0");
        return 1;
    }
    if (!(d->v[VR_travel] > 0.0)) {
        snprintf(msg, msg_len, "travel must be > 0");
        return 1;
    }
    if (!(d->v[VR_internal_step] > 0.0)) {
        snprintf(msg, msg_len, "internal_step must be > 0");
        return 1;
    }
    return 0;
}

void hs_model_initialize(HsModelData *d) {
    /* the plate starts at rest at its rest position */
    d->x[X_POS] = 0.0;
    d->x[X_VEL] = 0.0;
    update_outputs(d, d->v[VR_tool_position], d->v[VR_tool_velocity]);
}

int hs_model_step(HsModelData *d, double h, char *msg, size_t msg_len) {
    const double m = d->v[VR_plate_mass];
    const double k = d->v[VR_spring_stiffness];
    const double c = d->v[VR_guide_damping];
    const double dt = d->v[VR_internal_step];
    const double x0 = d->v[VR_tool_position];
    const double v_tool = d->v[VR_tool_velocity];
    double ratio = h / dt;
    double s = d->x[X_POS];
    double s_dot = d->x[X_VEL];
    double tau = 0.0;
    long n, i;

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
    for (i = 0; i < n; i++) {
        double hs = (i == n - 1) ? h - (double)(n - 1) * dt : dt;
        double x_tool = x0 + v_tool * tau;
        double f = contact_force(d, s, s_dot, x_tool, v_tool) - k * s - c * s_dot +
                   end_stop_force(d, s, s_dot);
        s_dot += hs * f / m;
        s += hs * s_dot;
        tau += hs;
        if (!isfinite(s) || !isfinite(s_dot) || fabs(s) > DIVERGENCE_LIMIT) {
            d->x[X_POS] = s;
            d->x[X_VEL] = s_dot;
            update_outputs(d, x0 + v_tool * tau, v_tool);
            snprintf(msg, msg_len,
                     "state diverged (plate_position = %g m, |limit| = %g m); "
                     "reduce internal_step or check the inputs",
                     s, DIVERGENCE_LIMIT);
            return 1;
        }
    }
    d->x[X_POS] = s;
    d->x[X_VEL] = s_dot;
    update_outputs(d, x0 + v_tool * h, v_tool);
    return 0;
}
