/*
 * fmu_core.c - FMI-version independent runtime (see fmu_core.h).
 *
 * Part of the hybrid_systems project.  C99, libc only.
 */
#include "fmu_core.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h> /* abort() of the test hook */
#include <string.h>

#define HS_SNAPSHOT_MAGIC 0x4d465348u /* "HSFM" little endian */
#define HS_SNAPSHOT_FORMAT 1u
#define HS_ID_LEN 64u

struct HsSnapshot {
    unsigned magic;
    int mode;
    HsModelData data;
};

/* Serialized layout (all integers uint32 in host byte order):
 *   [0]  magic, [4] format version, [8] payload size, [12] mode,
 *   [16] model identifier, NUL padded to HS_ID_LEN bytes,
 *   [16 + HS_ID_LEN] raw bytes of HsModelData.
 * The byte image is only meant to be read back by the same FMU binary on the
 * same platform (doubles are stored in native representation). */
#define HS_HEADER_LEN (16u + HS_ID_LEN)

static int hs_is_finite(double x) { return isfinite(x) ? 1 : 0; }

const char *hs_mode_name(HsMode mode) {
    switch (mode) {
    case HS_MODE_INSTANTIATED: return "instantiated";
    case HS_MODE_INITIALIZATION: return "initialization mode";
    case HS_MODE_STEP: return "step mode";
    case HS_MODE_TERMINATED: return "terminated";
    case HS_MODE_ERROR: return "error";
    case HS_MODE_FATAL: return "fatal";
    }
    return "unknown";
}

static void hs_set_defaults(HsCore *core) {
    size_t i;
    memset(&core->data, 0, sizeof core->data);
    for (i = 1; i <= HS_MODEL_NUM_VARS; i++) {
        core->data.v[i] = HS_MODEL_VARS[i].start;
    }
}

void hs_core_init(HsCore *core, const char *instance_name, int logging_on, int time_has_vr,
                  HsLogFunction log, HsAllocFunction alloc, HsFreeFunction release, void *glue) {
    size_t n;
    memset(core, 0, sizeof *core);
    if (instance_name == NULL) {
        instance_name = "";
    }
    n = strlen(instance_name);
    if (n >= sizeof core->instance_name) {
        n = sizeof core->instance_name - 1;
    }
    memcpy(core->instance_name, instance_name, n);
    core->instance_name[n] = '\0';
    core->logging_on = logging_on;
    core->time_has_vr = time_has_vr;
    core->log = log;
    core->alloc = alloc;
    core->release = release;
    core->glue = glue;
    core->mode = HS_MODE_INSTANTIATED;
    hs_set_defaults(core);
}

void hs_log(HsCore *core, HsStatus status, const char *category, const char *fmt, ...) {
    char buffer[512];
    va_list args;
    char *p;
    if (core == NULL || core->log == NULL) {
        return;
    }
    /* Errors and warnings are always reported, the rest only with debug
     * logging switched on. */
    if (status == HS_OK && !core->logging_on) {
        return;
    }
    va_start(args, fmt);
    vsnprintf(buffer, sizeof buffer, fmt, args);
    va_end(args);
    for (p = buffer; *p != '\0'; p++) {
        if (*p == '%') {
            *p = '#';
        }
    }
    core->log(core, status, category, buffer);
}

static void hs_log_error(HsCore *core, const char *function, const char *what) {
    hs_log(core, HS_ERROR, "logStatusError", "%s: %s", function, what);
}

int hs_check_mode(HsCore *core, const char *function, unsigned mask) {
    if (core == NULL) {
        return 0;
    }
    if ((HS_IN(core->mode) & mask) == 0u) {
        hs_log(core, HS_ERROR, "logStatusError", "%s: not allowed in mode '%s'", function,
               hs_mode_name(core->mode));
        return 0;
    }
    return 1;
}

static const char *const hs_log_categories[] = {"logStatusError", "logStatusWarning", "logInfo"};

HsStatus hs_set_debug_logging(HsCore *core, const char *function, int logging_on,
                              size_t n_categories, const char *const categories[]) {
    size_t i, j;
    if (!hs_check_mode(core, function, HS_MASK_ANY_BUT_FATAL)) {
        return HS_ERROR;
    }
    for (i = 0; i < n_categories; i++) {
        const char *name = categories != NULL ? categories[i] : NULL;
        int known = 0;
        for (j = 0; j < sizeof hs_log_categories / sizeof hs_log_categories[0]; j++) {
            if (name != NULL && strcmp(name, hs_log_categories[j]) == 0) {
                known = 1;
            }
        }
        if (!known) {
            hs_log(core, HS_ERROR, "logStatusError", "%s: unknown category '%s'", function,
                   name != NULL ? name : "(null)");
            return HS_ERROR;
        }
    }
    core->logging_on = logging_on ? 1 : 0;
    return HS_OK;
}

HsStatus hs_not_supported(HsCore *core, const char *function) {
    hs_log_error(core, function, "function not supported by this FMU");
    return HS_ERROR;
}

HsStatus hs_enter_initialization(HsCore *core, const char *function, double start_time) {
    if (!hs_check_mode(core, function, HS_IN(HS_MODE_INSTANTIATED))) {
        return HS_ERROR;
    }
    if (!hs_is_finite(start_time)) {
        hs_log_error(core, function, "start time is not finite");
        return HS_ERROR;
    }
    core->data.time = start_time;
    core->mode = HS_MODE_INITIALIZATION;
    hs_log(core, HS_OK, "logInfo", "%s: start time %g", function, start_time);
    return HS_OK;
}

HsStatus hs_exit_initialization(HsCore *core, const char *function) {
    char msg[256];
    if (!hs_check_mode(core, function, HS_IN(HS_MODE_INITIALIZATION))) {
        return HS_ERROR;
    }
    msg[0] = '\0';
    if (hs_model_check_parameters(&core->data, msg, sizeof msg) != 0) {
        hs_log(core, HS_ERROR, "logStatusError", "%s: invalid parameters: %s", function, msg);
        core->mode = HS_MODE_ERROR;
        return HS_ERROR;
    }
    hs_model_initialize(&core->data);
    core->mode = HS_MODE_STEP;
    return HS_OK;
}

HsStatus hs_terminate(HsCore *core, const char *function) {
    if (!hs_check_mode(core, function, HS_IN(HS_MODE_STEP))) {
        return HS_ERROR;
    }
    core->mode = HS_MODE_TERMINATED;
    return HS_OK;
}

HsStatus hs_reset(HsCore *core, const char *function) {
    if (!hs_check_mode(core, function, HS_MASK_ANY_BUT_FATAL)) {
        return HS_ERROR;
    }
    hs_set_defaults(core);
    core->mode = HS_MODE_INSTANTIATED;
    return HS_OK;
}

static int hs_valid_vr(const HsCore *core, unsigned vr) {
    if (vr == 0u) {
        return core->time_has_vr;
    }
    return vr <= HS_MODEL_NUM_VARS;
}

HsStatus hs_get_real(HsCore *core, const char *function, const unsigned vr[], size_t nvr,
                     double values[]) {
    size_t i;
    /* Getting values in the error mode is allowed for diagnostics. */
    if (!hs_check_mode(core, function,
                       HS_IN(HS_MODE_INITIALIZATION) | HS_IN(HS_MODE_STEP) |
                           HS_IN(HS_MODE_TERMINATED) | HS_IN(HS_MODE_ERROR))) {
        return HS_ERROR;
    }
    if (nvr > 0 && (vr == NULL || values == NULL)) {
        hs_log_error(core, function, "NULL argument");
        return HS_ERROR;
    }
    if (core->mode == HS_MODE_INITIALIZATION) {
        /* outputs follow the current parameters and inputs */
        hs_model_initialize(&core->data);
    }
    for (i = 0; i < nvr; i++) {
        if (!hs_valid_vr(core, vr[i])) {
            hs_log(core, HS_ERROR, "logStatusError", "%s: unknown value reference %u", function,
                   vr[i]);
            return HS_ERROR;
        }
        values[i] = (vr[i] == 0u) ? core->data.time : core->data.v[vr[i]];
    }
    return HS_OK;
}

static int hs_value_in_range(const HsVarInfo *info, double value) {
    if (!hs_is_finite(value)) {
        return 0;
    }
    if (info->min_is_open) {
        return value > info->min;
    }
    return value >= info->min;
}

HsStatus hs_set_real(HsCore *core, const char *function, const unsigned vr[], size_t nvr,
                     const double values[]) {
    size_t i;
    int tunable_changed = 0;
    HsModelData trial;
    char msg[256];
    if (!hs_check_mode(core, function,
                       HS_IN(HS_MODE_INSTANTIATED) | HS_IN(HS_MODE_INITIALIZATION) |
                           HS_IN(HS_MODE_STEP))) {
        return HS_ERROR;
    }
    if (nvr > 0 && (vr == NULL || values == NULL)) {
        hs_log_error(core, function, "NULL argument");
        return HS_ERROR;
    }
    /* Validate everything first and apply on a copy, so that a rejected call
     * leaves the instance unchanged. */
    trial = core->data;
    for (i = 0; i < nvr; i++) {
        const HsVarInfo *info;
        if (vr[i] == 0u || vr[i] > HS_MODEL_NUM_VARS) {
            hs_log(core, HS_ERROR, "logStatusError", "%s: value reference %u cannot be set",
                   function, vr[i]);
            return HS_ERROR;
        }
        info = &HS_MODEL_VARS[vr[i]];
        switch (info->kind) {
        case HS_KIND_INPUT:
            /* any value is accepted; non-finite inputs are reported by doStep */
            break;
        case HS_KIND_FIXED_PARAMETER:
            if (core->mode == HS_MODE_STEP) {
                hs_log(core, HS_ERROR, "logStatusError",
                       "%s: fixed parameter '%s' cannot be changed after initialization",
                       function, info->name);
                return HS_ERROR;
            }
            /* fall through */
        case HS_KIND_TUNABLE_PARAMETER:
            if (!hs_value_in_range(info, values[i])) {
                hs_log(core, HS_ERROR, "logStatusError",
                       "%s: value %g for parameter '%s' is out of range (must be %s %g)",
                       function, values[i], info->name, info->min_is_open ? ">" : ">=",
                       info->min);
                return HS_ERROR;
            }
            if (core->mode == HS_MODE_STEP) {
                tunable_changed = 1;
            }
            break;
        default:
            hs_log(core, HS_ERROR, "logStatusError", "%s: variable '%s' is not settable",
                   function, info->name);
            return HS_ERROR;
        }
        trial.v[vr[i]] = values[i];
    }
    if (tunable_changed) {
        msg[0] = '\0';
        if (hs_model_check_parameters(&trial, msg, sizeof msg) != 0) {
            hs_log(core, HS_ERROR, "logStatusError", "%s: rejected parameter change: %s",
                   function, msg);
            return HS_ERROR;
        }
    }
    core->data = trial;
    return HS_OK;
}

HsStatus hs_do_step(HsCore *core, const char *function, double t, double h) {
    size_t i;
#ifdef HS_TEST_HOOKS
    double fail_at, abort_at;
#endif
    char msg[256];
    if (!hs_check_mode(core, function, HS_IN(HS_MODE_STEP))) {
        return HS_ERROR;
    }
    if (!hs_is_finite(t) || !hs_is_finite(h) || h <= 0.0) {
        hs_log(core, HS_ERROR, "logStatusError",
               "%s: invalid communication point %g or step size %g (must be > 0)", function, t,
               h);
        core->mode = HS_MODE_ERROR;
        return HS_ERROR;
    }
    if (t != core->data.time) {
        hs_log(core, HS_OK, "logInfo",
               "%s: communication point %.17g differs from the FMU time %.17g; using the former",
               function, t, core->data.time);
    }
    for (i = 1; i <= HS_MODEL_NUM_VARS; i++) {
        if (HS_MODEL_VARS[i].kind == HS_KIND_INPUT && !hs_is_finite(core->data.v[i])) {
            hs_log(core, HS_ERROR, "logStatusError", "%s: input '%s' is not finite (%g) at t = %g",
                   function, HS_MODEL_VARS[i].name, core->data.v[i], t);
            core->mode = HS_MODE_ERROR;
            return HS_ERROR;
        }
    }
#ifdef HS_TEST_HOOKS
    fail_at = core->data.v[HS_MODEL_FAIL_AT_TIME_VR];
    if (fail_at >= 0.0 && t + h >= fail_at - 1e-9 * h) {
        hs_log(core, HS_ERROR, "logStatusError",
               "%s: test hook: fail_at_time = %g reached by the step from t = %g to %g", function,
               fail_at, t, t + h);
        core->mode = HS_MODE_ERROR;
        return HS_ERROR;
    }
    abort_at = core->data.v[HS_MODEL_ABORT_AT_TIME_VR];
    if (abort_at >= 0.0 && t + h >= abort_at - 1e-9 * h) {
        hs_log(core, HS_FATAL, "logStatusError",
               "%s: test hook: abort_at_time = %g reached by the step from t = %g to %g; "
               "calling abort()", function, abort_at, t, t + h);
        abort();
    }
#endif
    core->data.time = t;
    msg[0] = '\0';
    if (hs_model_step(&core->data, h, msg, sizeof msg) != 0) {
        hs_log(core, HS_ERROR, "logStatusError", "%s: step from t = %g failed: %s", function, t,
               msg);
        core->mode = HS_MODE_ERROR;
        return HS_ERROR;
    }
    core->data.time = t + h;
    return HS_OK;
}

/* ---- FMU state ---------------------------------------------------------- */

#define HS_MASK_STATE_ACCESS                                                                    \
    (HS_IN(HS_MODE_INSTANTIATED) | HS_IN(HS_MODE_INITIALIZATION) | HS_IN(HS_MODE_STEP) |       \
     HS_IN(HS_MODE_TERMINATED) | HS_IN(HS_MODE_ERROR))

/* The snapshot to write into: the caller's own, or a new one (NULL: out of memory). */
static HsSnapshot *hs_snapshot_to_fill(HsCore *core, const char *function, HsSnapshot *given) {
    HsSnapshot *s = given;
    if (s == NULL) {
        s = (HsSnapshot *)core->alloc(1, sizeof *s);
        if (s == NULL) {
            hs_log_error(core, function, "out of memory");
        }
    }
    return s;
}

HsStatus hs_get_state(HsCore *core, const char *function, HsSnapshot **state) {
    HsSnapshot *s;
    if (!hs_check_mode(core, function, HS_MASK_STATE_ACCESS)) {
        return HS_ERROR;
    }
    if (state == NULL) {
        hs_log_error(core, function, "NULL argument");
        return HS_ERROR;
    }
    if (*state != NULL && (*state)->magic != HS_SNAPSHOT_MAGIC) {
        hs_log_error(core, function, "the given FMU state was not created by this FMU");
        return HS_ERROR;
    }
    s = hs_snapshot_to_fill(core, function, *state);
    if (s == NULL) {
        return HS_ERROR;
    }
    s->magic = HS_SNAPSHOT_MAGIC;
    s->mode = (int)core->mode;
    s->data = core->data;
    *state = s;
    return HS_OK;
}

HsStatus hs_set_state(HsCore *core, const char *function, const HsSnapshot *state) {
    if (!hs_check_mode(core, function, HS_MASK_STATE_ACCESS)) {
        return HS_ERROR;
    }
    if (state == NULL || state->magic != HS_SNAPSHOT_MAGIC) {
        hs_log_error(core, function, "invalid FMU state");
        return HS_ERROR;
    }
    core->data = state->data;
    core->mode = (HsMode)state->mode;
    return HS_OK;
}

HsStatus hs_free_state(HsCore *core, const char *function, HsSnapshot **state) {
    if (!hs_check_mode(core, function, HS_MASK_STATE_ACCESS)) {
        return HS_ERROR;
    }
    if (state == NULL) {
        hs_log_error(core, function, "NULL argument");
        return HS_ERROR;
    }
    if (*state != NULL) {
        (*state)->magic = 0u;
        core->release(*state);
        *state = NULL;
    }
    return HS_OK;
}

size_t hs_serialized_size(void) { return HS_HEADER_LEN + sizeof(HsModelData); }

static void hs_put_u32(unsigned char *p, unsigned value) { memcpy(p, &value, 4); }

static unsigned hs_get_u32(const unsigned char *p) {
    unsigned value;
    memcpy(&value, p, 4);
    return value;
}

HsStatus hs_serialize_state(HsCore *core, const char *function, const HsSnapshot *state,
                            unsigned char *buffer, size_t size) {
    size_t id_len;
    if (!hs_check_mode(core, function, HS_MASK_STATE_ACCESS)) {
        return HS_ERROR;
    }
    if (state == NULL || state->magic != HS_SNAPSHOT_MAGIC || buffer == NULL) {
        hs_log_error(core, function, "invalid FMU state or buffer");
        return HS_ERROR;
    }
    if (size < hs_serialized_size()) {
        hs_log(core, HS_ERROR, "logStatusError", "%s: buffer of %lu bytes is too small (need %lu)",
               function, (unsigned long)size, (unsigned long)hs_serialized_size());
        return HS_ERROR;
    }
    memset(buffer, 0, HS_HEADER_LEN);
    hs_put_u32(buffer, HS_SNAPSHOT_MAGIC);
    hs_put_u32(buffer + 4, HS_SNAPSHOT_FORMAT);
    hs_put_u32(buffer + 8, (unsigned)sizeof(HsModelData));
    hs_put_u32(buffer + 12, (unsigned)state->mode);
    id_len = strlen(HS_MODEL_IDENTIFIER);
    if (id_len >= HS_ID_LEN) {
        id_len = HS_ID_LEN - 1;
    }
    memcpy(buffer + 16, HS_MODEL_IDENTIFIER, id_len);
    memcpy(buffer + HS_HEADER_LEN, &state->data, sizeof(HsModelData));
    return HS_OK;
}

HsStatus hs_deserialize_state(HsCore *core, const char *function, const unsigned char *buffer,
                              size_t size, HsSnapshot **state) {
    HsSnapshot *s;
    char id[HS_ID_LEN];
    unsigned mode;
    if (!hs_check_mode(core, function, HS_MASK_STATE_ACCESS)) {
        return HS_ERROR;
    }
    if (buffer == NULL || state == NULL) {
        hs_log_error(core, function, "NULL argument");
        return HS_ERROR;
    }
    if (size != hs_serialized_size() || hs_get_u32(buffer) != HS_SNAPSHOT_MAGIC ||
        hs_get_u32(buffer + 4) != HS_SNAPSHOT_FORMAT ||
        hs_get_u32(buffer + 8) != (unsigned)sizeof(HsModelData)) {
        hs_log_error(core, function, "serialized FMU state has the wrong size or format");
        return HS_ERROR;
    }
    memcpy(id, buffer + 16, HS_ID_LEN);
    id[HS_ID_LEN - 1] = '\0';
    if (strcmp(id, HS_MODEL_IDENTIFIER) != 0) {
        hs_log(core, HS_ERROR, "logStatusError",
               "%s: serialized FMU state belongs to model '%s', not '%s'", function, id,
               HS_MODEL_IDENTIFIER);
        return HS_ERROR;
    }
    mode = hs_get_u32(buffer + 12);
    if (mode > (unsigned)HS_MODE_ERROR) {
        hs_log_error(core, function, "serialized FMU state has an invalid mode");
        return HS_ERROR;
    }
    s = hs_snapshot_to_fill(core, function, *state);
    if (s == NULL) {
        return HS_ERROR;
    }
    s->magic = HS_SNAPSHOT_MAGIC;
    s->mode = (int)mode;
    memcpy(&s->data, buffer + HS_HEADER_LEN, sizeof(HsModelData));
    *state = s;
    return HS_OK;
}
