/*
 * spring_damper_wall.c - physics of the SpringDamperWall environment FMU
 * (shared by the FMI 2.0 and FMI 3.0 builds).
 *
 * A static wall at wall_position with a penalty contact:
 *     d = tool_position - wall_position
 *     F = max(0, stiffness*d + damping*tool_velocity)   if d > 0, else 0
 *     penetration = max(d, 0)
 * There are no continuous states.  doStep evaluates the outputs from the
 * inputs that were set before the call (no extrapolation), so after
 * doStep(t, h) the outputs reflect the inputs valid at t.
 */
#include "model.h"
#include "SpringDamperWall_vars.h"

#include <stdio.h>

const char HS_MODEL_IDENTIFIER[] = "SpringDamperWall";
const char HS_MODEL_TOKEN[] = HS_GENERATED_TOKEN;
const size_t HS_MODEL_NUM_VARS = HS_GENERATED_NUM_VARS;
const HsVarInfo HS_MODEL_VARS[] = HS_GENERATED_VAR_TABLE;
#ifdef HS_TEST_HOOKS
const unsigned HS_MODEL_FAIL_AT_TIME_VR = VR_fail_at_time;
const unsigned HS_MODEL_ABORT_AT_TIME_VR = VR_abort_at_time;
#endif

static void update_outputs(HsModelData *d) {
    double pen = d->v[VR_tool_position] - d->v[VR_wall_position];
    double f = 0.0;
    if (pen > 0.0) {
        f = d->v[VR_stiffness] * pen + d->v[VR_damping] * d->v[VR_tool_velocity];
        if (f < 0.0) {
            f = 0.0; /* no adhesion */
        }
    } else {
        pen = 0.0;
    }
    d->v[VR_contact_force] = f;
    d->v[VR_penetration] = pen;
}

int hs_model_check_parameters(const HsModelData *d, char *msg, size_t msg_len) {
    /* the per-variable ranges (stiffness, damping >= 0) are checked on set */
    (void)d;
    (void)msg;
    (void)msg_len;
    return 0;
}

void hs_model_initialize(HsModelData *d) { update_outputs(d); }

int hs_model_step(HsModelData *d, double h, char *msg, size_t msg_len) {
    (void)h;
    (void)msg;
    (void)msg_len;
    update_outputs(d);
    return 0;
}
