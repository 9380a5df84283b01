/*
 * fmu_core.h - FMI-version independent runtime shared by the FMI 2.0 and
 * FMI 3.0 glue layers: mode state machine, variable access with permission
 * checks, co-simulation step driver, FMU state snapshots and serialization,
 * logging.
 *
 * Status codes are the common subset of fmi2Status and fmi3Status, which have
 * the same numeric values (OK=0, Warning=1, Discard=2, Error=3, Fatal=4).
 */
#ifndef HS_FMU_CORE_H
#define HS_FMU_CORE_H

#include <stddef.h>
#include "model.h"

typedef enum {
    HS_OK = 0,
    HS_WARNING = 1,
    HS_DISCARD = 2,
    HS_ERROR = 3,
    HS_FATAL = 4
} HsStatus;

typedef enum {
    HS_MODE_INSTANTIATED = 0,
    HS_MODE_INITIALIZATION = 1,
    HS_MODE_STEP = 2,        /* FMI 2 "stepComplete", FMI 3 "Step Mode" */
    HS_MODE_TERMINATED = 3,
    HS_MODE_ERROR = 4,
    HS_MODE_FATAL = 5
} HsMode;

/* Bit masks of modes, used to state where a function may be called. */
#define HS_IN(mode) (1u << (unsigned)(mode))
#define HS_MASK_ANY_BUT_FATAL (HS_IN(HS_MODE_INSTANTIATED) | HS_IN(HS_MODE_INITIALIZATION) | \
                               HS_IN(HS_MODE_STEP) | HS_IN(HS_MODE_TERMINATED) | HS_IN(HS_MODE_ERROR))

struct HsCore;

/* The glue layer forwards log messages to the importer's callback. */
typedef void (*HsLogFunction)(struct HsCore *core, HsStatus status, const char *category,
                              const char *message);
typedef void *(*HsAllocFunction)(size_t nobj, size_t size);
typedef void (*HsFreeFunction)(void *obj);

typedef struct HsCore {
    HsModelData data;
    HsMode mode;
    int logging_on;
    int time_has_vr;        /* 1 for FMI 3 (value reference 0 is "time") */
    char instance_name[128];
    HsLogFunction log;
    HsAllocFunction alloc;  /* calloc semantics */
    HsFreeFunction release;
    void *glue;             /* owned by the glue layer */
} HsCore;

/* Opaque FMU state snapshot (fmi2FMUstate / fmi3FMUState point to this). */
typedef struct HsSnapshot HsSnapshot;

void hs_core_init(HsCore *core, const char *instance_name, int logging_on, int time_has_vr,
                  HsLogFunction log, HsAllocFunction alloc, HsFreeFunction release, void *glue);

/* Log helpers.  Messages are formatted here; the '%' character is never
 * passed on, so importers that treat the message as a format are safe. */
void hs_log(HsCore *core, HsStatus status, const char *category, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

/* Returns 1 if the current mode is in mask, otherwise logs an error naming
 * the function and returns 0. */
int hs_check_mode(HsCore *core, const char *function, unsigned mask);
const char *hs_mode_name(HsMode mode);

HsStatus hs_enter_initialization(HsCore *core, const char *function, double start_time);
HsStatus hs_exit_initialization(HsCore *core, const char *function);
HsStatus hs_terminate(HsCore *core, const char *function);
HsStatus hs_reset(HsCore *core, const char *function);

HsStatus hs_get_real(HsCore *core, const char *function, const unsigned vr[], size_t nvr,
                     double values[]);
HsStatus hs_set_real(HsCore *core, const char *function, const unsigned vr[], size_t nvr,
                     const double values[]);

/* Co-simulation step from t to t + h.  On failure the instance enters the
 * error mode. */
HsStatus hs_do_step(HsCore *core, const char *function, double t, double h);

HsStatus hs_get_state(HsCore *core, const char *function, HsSnapshot **state);
HsStatus hs_set_state(HsCore *core, const char *function, const HsSnapshot *state);
HsStatus hs_free_state(HsCore *core, const char *function, HsSnapshot **state);
size_t hs_serialized_size(void);
HsStatus hs_serialize_state(HsCore *core, const char *function, const HsSnapshot *state,
                            unsigned char *buffer, size_t size);
HsStatus hs_deserialize_state(HsCore *core, const char *function, const unsigned char *buffer,
                              size_t size, HsSnapshot **state);

/* fmi2/fmi3SetDebugLogging: checks the mode and every category (the ones
 * the model description lists), then switches logging. */
HsStatus hs_set_debug_logging(HsCore *core, const char *function, int logging_on,
                              size_t n_categories, const char *const categories[]);

/* Used by the glue for functions the FMU does not support. */
HsStatus hs_not_supported(HsCore *core, const char *function);

#endif /* HS_FMU_CORE_H */
