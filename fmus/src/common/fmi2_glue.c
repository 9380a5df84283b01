/*
 * fmi2_glue.c - FMI 2.0 Co-Simulation interface on top of fmu_core.c.
 *
 * Only Real variables exist; Integer/Boolean/String access succeeds for an
 * empty list and fails for any value reference.  Model Exchange is not
 * provided.  Compile against the standard FMI 2.0 headers (fmi2Functions.h).
 */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmu_core.h"

typedef struct {
    HsCore core; /* must be first */
    fmi2CallbackFunctions callbacks;
} Fmi2Instance;

static void fmi2_forward_log(HsCore *core, HsStatus status, const char *category,
                             const char *message) {
    Fmi2Instance *inst = (Fmi2Instance *)core->glue;
    if (inst->callbacks.logger != NULL) {
        inst->callbacks.logger(inst->callbacks.componentEnvironment, core->instance_name,
                               (fmi2Status)status, category, message);
    }
}

/* Returns the core of a valid component or NULL. */
static HsCore *core_of(fmi2Component c) { return c == NULL ? NULL : &((Fmi2Instance *)c)->core; }

#define GET_CORE(c)                                                                              \
    HsCore *core = core_of(c);                                                                   \
    if (core == NULL) {                                                                          \
        return fmi2Error;                                                                        \
    }

/* ---- inquire version / platform ----------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    GET_CORE(c)
    return (fmi2Status)hs_set_debug_logging(core, "fmi2SetDebugLogging", loggingOn ? 1 : 0,
                                            nCategories, (const char *const *)categories);
}

/* ---- instantiation -------------------------------------------------------- */

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    Fmi2Instance *inst;
    HsAllocFunction alloc = calloc;
    HsFreeFunction release = free;
    (void)fmuResourceLocation; /* the models need no resources */
    (void)visible;
    if (functions != NULL && functions->allocateMemory != NULL && functions->freeMemory != NULL) {
        alloc = functions->allocateMemory;
        release = functions->freeMemory;
    }
    inst = (Fmi2Instance *)alloc(1, sizeof *inst);
    if (inst == NULL) {
        return NULL;
    }
    if (functions != NULL) {
        inst->callbacks = *functions;
    } else {
        memset(&inst->callbacks, 0, sizeof inst->callbacks);
    }
    hs_core_init(&inst->core, instanceName, loggingOn ? 1 : 0, 0, fmi2_forward_log, alloc, release,
                 inst);
    if (instanceName == NULL || instanceName[0] == '\0') {
        hs_log(&inst->core, HS_ERROR, "logStatusError", "fmi2Instantiate: missing instance name");
        release(inst);
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        hs_log(&inst->core, HS_ERROR, "logStatusError",
               "fmi2Instantiate: %s supports Co-Simulation only", HS_MODEL_IDENTIFIER);
        release(inst);
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, HS_MODEL_TOKEN) != 0) {
        hs_log(&inst->core, HS_ERROR, "logStatusError",
               "fmi2Instantiate: GUID '%s' does not match '%s'", fmuGUID ? fmuGUID : "(null)",
               HS_MODEL_TOKEN);
        release(inst);
        return NULL;
    }
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    Fmi2Instance *inst = (Fmi2Instance *)c;
    if (inst == NULL) {
        return;
    }
    inst->core.release(inst);
}

/* ---- initialization, termination, reset --------------------------------- */

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined,
                               fmi2Real stopTime) {
    GET_CORE(c)
    (void)toleranceDefined; /* fixed-step integrator: tolerance not used */
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (!hs_check_mode(core, "fmi2SetupExperiment", HS_IN(HS_MODE_INSTANTIATED))) {
        return fmi2Error;
    }
    core->data.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    GET_CORE(c)
    return (fmi2Status)hs_enter_initialization(core, "fmi2EnterInitializationMode",
                                               core->data.time);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    GET_CORE(c)
    return (fmi2Status)hs_exit_initialization(core, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c) {
    GET_CORE(c)
    return (fmi2Status)hs_terminate(core, "fmi2Terminate");
}

fmi2Status fmi2Reset(fmi2Component c) {
    GET_CORE(c)
    return (fmi2Status)hs_reset(core, "fmi2Reset");
}

/* ---- variable access ------------------------------------------------------ */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    GET_CORE(c)
    return (fmi2Status)hs_get_real(core, "fmi2GetReal", vr, nvr, value);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    GET_CORE(c)
    return (fmi2Status)hs_set_real(core, "fmi2SetReal", vr, nvr, value);
}

/* There are no Integer, Boolean or String variables. */
static fmi2Status no_such_variables(fmi2Component c, const char *function, size_t nvr) {
    GET_CORE(c)
    if (!hs_check_mode(core, function, HS_MASK_ANY_BUT_FATAL)) {
        return fmi2Error;
    }
    if (nvr == 0) {
        return fmi2OK;
    }
    hs_log(core, HS_ERROR, "logStatusError", "%s: the FMU has no variables of this type",
           function);
    return fmi2Error;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    (void)vr;
    (void)value;
    return no_such_variables(c, "fmi2GetInteger", nvr);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return no_such_variables(c, "fmi2GetBoolean", nvr);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    (void)vr;
    (void)value;
    return no_such_variables(c, "fmi2GetString", nvr);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    (void)vr;
    (void)value;
    return no_such_variables(c, "fmi2SetInteger", nvr);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return no_such_variables(c, "fmi2SetBoolean", nvr);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    (void)vr;
    (void)value;
    return no_such_variables(c, "fmi2SetString", nvr);
}

/* ---- FMU state -------------------------------------------------------------- */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    GET_CORE(c)
    return (fmi2Status)hs_get_state(core, "fmi2GetFMUstate", (HsSnapshot **)FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    GET_CORE(c)
    return (fmi2Status)hs_set_state(core, "fmi2SetFMUstate", (const HsSnapshot *)FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    GET_CORE(c)
    return (fmi2Status)hs_free_state(core, "fmi2FreeFMUstate", (HsSnapshot **)FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    GET_CORE(c)
    if (!hs_check_mode(core, "fmi2SerializedFMUstateSize", HS_MASK_ANY_BUT_FATAL)) {
        return fmi2Error;
    }
    if (FMUstate == NULL || size == NULL) {
        hs_log(core, HS_ERROR, "logStatusError", "fmi2SerializedFMUstateSize: NULL argument");
        return fmi2Error;
    }
    *size = hs_serialized_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size) {
    GET_CORE(c)
    return (fmi2Status)hs_serialize_state(core, "fmi2SerializeFMUstate",
                                          (const HsSnapshot *)FMUstate,
                                          (unsigned char *)serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    GET_CORE(c)
    return (fmi2Status)hs_deserialize_state(core, "fmi2DeSerializeFMUstate",
                                            (const unsigned char *)serializedState, size,
                                            (HsSnapshot **)FMUstate);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    GET_CORE(c)
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return (fmi2Status)hs_not_supported(core, "fmi2GetDirectionalDerivative");
}

/* ---- Co-Simulation ------------------------------------------------------------ */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    GET_CORE(c)
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    /* canInterpolateInputs = false */
    return (fmi2Status)hs_not_supported(core, "fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[], fmi2Real value[]) {
    GET_CORE(c)
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    /* maxOutputDerivativeOrder = 0 */
    return (fmi2Status)hs_not_supported(core, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    GET_CORE(c)
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)hs_do_step(core, "fmi2DoStep", currentCommunicationPoint,
                                  communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    GET_CORE(c)
    /* doStep always completes synchronously, there is nothing to cancel */
    return (fmi2Status)hs_not_supported(core, "fmi2CancelStep");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    GET_CORE(c)
    (void)core;
    (void)s;
    (void)value;
    /* only meaningful for asynchronous doStep, which is not provided */
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    GET_CORE(c)
    if (s == fmi2LastSuccessfulTime && value != NULL &&
        hs_check_mode(core, "fmi2GetRealStatus", HS_MASK_ANY_BUT_FATAL)) {
        *value = core->data.time;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)c;
    (void)s;
    (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    GET_CORE(c)
    (void)core;
    if (s == fmi2Terminated && value != NULL) {
        *value = fmi2False; /* the FMU never requests termination */
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)c;
    (void)s;
    (void)value;
    return fmi2Discard;
}
