/*
 * fmi3_glue.c - FMI 3.0 Co-Simulation interface on top of fmu_core.c.
 *
 * All functions of fmi3Functions.h are exported as the standard requires;
 * the ones that do not apply (Model Exchange, Scheduled Execution, clocks,
 * event mode, derivatives, configuration mode) log an error and return
 * fmi3Error.  Only Float64 variables exist; value reference 0 is "time".
 */
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "fmu_core.h"

typedef struct {
    HsCore core; /* must be first */
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log_message;
} Fmi3Instance;

static void fmi3_forward_log(HsCore *core, HsStatus status, const char *category,
                             const char *message) {
    Fmi3Instance *inst = (Fmi3Instance *)core->glue;
    if (inst->log_message != NULL) {
        inst->log_message(inst->environment, (fmi3Status)status, category, message);
    }
}

static HsCore *core_of(fmi3Instance instance) {
    return instance == NULL ? NULL : &((Fmi3Instance *)instance)->core;
}

#define GET_CORE(instance)                                                                       \
    HsCore *core = core_of(instance);                                                            \
    if (core == NULL) {                                                                          \
        return fmi3Error;                                                                        \
    }

#define NOT_SUPPORTED(instance, name)                                                            \
    {                                                                                            \
        GET_CORE(instance)                                                                       \
        return (fmi3Status)hs_not_supported(core, name);                                         \
    }

/* ---- inquire version, logging ---------------------------------------------- */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    GET_CORE(instance)
    return (fmi3Status)hs_set_debug_logging(core, "fmi3SetDebugLogging", loggingOn ? 1 : 0,
                                            nCategories, (const char *const *)categories);
}

/* ---- instantiation ------------------------------------------------------------ */

static void log_without_instance(fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                 const char *message) {
    if (log != NULL) {
        log(env, fmi3Error, "logStatusError", message);
    }
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    log_without_instance(instanceEnvironment, logMessage,
                         "fmi3InstantiateModelExchange: this FMU supports Co-Simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    Fmi3Instance *inst;
    (void)resourcePath; /* the models need no resources */
    (void)visible;
    (void)earlyReturnAllowed; /* doStep never returns early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate; /* providesIntermediateUpdate = false */
    if (instanceName == NULL || instanceName[0] == '\0') {
        log_without_instance(instanceEnvironment, logMessage,
                             "fmi3InstantiateCoSimulation: missing instance name");
        return NULL;
    }
    if (instantiationToken == NULL || strcmp(instantiationToken, HS_MODEL_TOKEN) != 0) {
        log_without_instance(instanceEnvironment, logMessage,
                             "fmi3InstantiateCoSimulation: instantiationToken does not match");
        return NULL;
    }
    if (eventModeUsed) {
        log_without_instance(instanceEnvironment, logMessage,
                             "fmi3InstantiateCoSimulation: eventModeUsed requested but the FMU "
                             "has no event mode (hasEventMode = false)");
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        log_without_instance(instanceEnvironment, logMessage,
                             "fmi3InstantiateCoSimulation: intermediate variable access is not "
                             "provided");
        return NULL;
    }
    inst = (Fmi3Instance *)calloc(1, sizeof *inst);
    if (inst == NULL) {
        log_without_instance(instanceEnvironment, logMessage,
                             "fmi3InstantiateCoSimulation: out of memory");
        return NULL;
    }
    inst->environment = instanceEnvironment;
    inst->log_message = logMessage;
    hs_core_init(&inst->core, instanceName, loggingOn ? 1 : 0, 1, fmi3_forward_log, calloc, free,
                 inst);
    return inst;
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    log_without_instance(instanceEnvironment, logMessage,
                         "fmi3InstantiateScheduledExecution: this FMU supports Co-Simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    Fmi3Instance *inst = (Fmi3Instance *)instance;
    if (inst != NULL) {
        free(inst);
    }
}

/* ---- initialization, termination, reset ------------------------------------------ */

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    GET_CORE(instance)
    (void)toleranceDefined; /* fixed-step integrator: tolerance not used */
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    return (fmi3Status)hs_enter_initialization(core, "fmi3EnterInitializationMode", startTime);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    GET_CORE(instance)
    return (fmi3Status)hs_exit_initialization(core, "fmi3ExitInitializationMode");
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
    NOT_SUPPORTED(instance, "fmi3EnterEventMode")

fmi3Status fmi3Terminate(fmi3Instance instance) {
    GET_CORE(instance)
    return (fmi3Status)hs_terminate(core, "fmi3Terminate");
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    GET_CORE(instance)
    return (fmi3Status)hs_reset(core, "fmi3Reset");
}

/* ---- variable access ---------------------------------------------------------------- */

static int check_counts(HsCore *core, const char *function, size_t nvr, size_t nValues) {
    if (nvr != nValues) {
        hs_log(core, HS_ERROR, "logStatusError",
               "%s: nValues (%lu) must equal nValueReferences (%lu) for scalar variables",
               function, (unsigned long)nValues, (unsigned long)nvr);
        return 0;
    }
    return 1;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues) {
    GET_CORE(instance)
    if (!check_counts(core, "fmi3GetFloat64", nValueReferences, nValues)) {
        return fmi3Error;
    }
    return (fmi3Status)hs_get_real(core, "fmi3GetFloat64", valueReferences, nValueReferences,
                                   values);
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues) {
    GET_CORE(instance)
    if (!check_counts(core, "fmi3SetFloat64", nValueReferences, nValues)) {
        return fmi3Error;
    }
    return (fmi3Status)hs_set_real(core, "fmi3SetFloat64", valueReferences, nValueReferences,
                                   values);
}

/* The FMU has no variables of any other type: an empty request succeeds,
 * anything else is an unknown value reference. */
static fmi3Status no_such_variables(fmi3Instance instance, const char *function, size_t nvr) {
    GET_CORE(instance)
    if (!hs_check_mode(core, function, HS_MASK_ANY_BUT_FATAL)) {
        return fmi3Error;
    }
    if (nvr == 0) {
        return fmi3OK;
    }
    hs_log(core, HS_ERROR, "logStatusError", "%s: the FMU has no variables of this type",
           function);
    return fmi3Error;
}

#define NO_GETTER(NAME, TYPE)                                                                    \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference valueReferences[],           \
                    size_t nValueReferences, TYPE values[], size_t nValues) {                    \
        (void)valueReferences;                                                                   \
        (void)values;                                                                            \
        (void)nValues;                                                                           \
        return no_such_variables(instance, #NAME, nValueReferences);                             \
    }

#define NO_SETTER(NAME, TYPE)                                                                    \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference valueReferences[],           \
                    size_t nValueReferences, const TYPE values[], size_t nValues) {              \
        (void)valueReferences;                                                                   \
        (void)values;                                                                            \
        (void)nValues;                                                                           \
        return no_such_variables(instance, #NAME, nValueReferences);                             \
    }

NO_GETTER(fmi3GetFloat32, fmi3Float32)
NO_GETTER(fmi3GetInt8, fmi3Int8)
NO_GETTER(fmi3GetUInt8, fmi3UInt8)
NO_GETTER(fmi3GetInt16, fmi3Int16)
NO_GETTER(fmi3GetUInt16, fmi3UInt16)
NO_GETTER(fmi3GetInt32, fmi3Int32)
NO_GETTER(fmi3GetUInt32, fmi3UInt32)
NO_GETTER(fmi3GetInt64, fmi3Int64)
NO_GETTER(fmi3GetUInt64, fmi3UInt64)
NO_GETTER(fmi3GetBoolean, fmi3Boolean)
NO_GETTER(fmi3GetString, fmi3String)

NO_SETTER(fmi3SetFloat32, fmi3Float32)
NO_SETTER(fmi3SetInt8, fmi3Int8)
NO_SETTER(fmi3SetUInt8, fmi3UInt8)
NO_SETTER(fmi3SetInt16, fmi3Int16)
NO_SETTER(fmi3SetUInt16, fmi3UInt16)
NO_SETTER(fmi3SetInt32, fmi3Int32)
NO_SETTER(fmi3SetUInt32, fmi3UInt32)
NO_SETTER(fmi3SetInt64, fmi3Int64)
NO_SETTER(fmi3SetUInt64, fmi3UInt64)
NO_SETTER(fmi3SetBoolean, fmi3Boolean)
NO_SETTER(fmi3SetString, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                         size_t nValues) {
    (void)valueReferences;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return no_such_variables(instance, "fmi3GetBinary", nValueReferences);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues) {
    (void)valueReferences;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return no_such_variables(instance, "fmi3SetBinary", nValueReferences);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[]) {
    (void)valueReferences;
    (void)values;
    return no_such_variables(instance, "fmi3GetClock", nValueReferences);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[]) {
    (void)valueReferences;
    (void)values;
    return no_such_variables(instance, "fmi3SetClock", nValueReferences);
}

/* ---- variable dependencies (providesPerElementDependencies = false) ------------------- */

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference;
    (void)nDependencies;
    NOT_SUPPORTED(instance, "fmi3GetNumberOfVariableDependencies")
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    NOT_SUPPORTED(instance, "fmi3GetVariableDependencies")
}

/* ---- FMU state ---------------------------------------------------------------------------- */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    GET_CORE(instance)
    return (fmi3Status)hs_get_state(core, "fmi3GetFMUState", (HsSnapshot **)FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    GET_CORE(instance)
    return (fmi3Status)hs_set_state(core, "fmi3SetFMUState", (const HsSnapshot *)FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    GET_CORE(instance)
    return (fmi3Status)hs_free_state(core, "fmi3FreeFMUState", (HsSnapshot **)FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState,
                                      size_t *size) {
    GET_CORE(instance)
    if (!hs_check_mode(core, "fmi3SerializedFMUStateSize", HS_MASK_ANY_BUT_FATAL)) {
        return fmi3Error;
    }
    if (FMUState == NULL || size == NULL) {
        hs_log(core, HS_ERROR, "logStatusError", "fmi3SerializedFMUStateSize: NULL argument");
        return fmi3Error;
    }
    *size = hs_serialized_size();
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size) {
    GET_CORE(instance)
    return (fmi3Status)hs_serialize_state(core, "fmi3SerializeFMUState",
                                          (const HsSnapshot *)FMUState, serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState) {
    GET_CORE(instance)
    return (fmi3Status)hs_deserialize_state(core, "fmi3DeserializeFMUState", serializedState, size,
                                            (HsSnapshot **)FMUState);
}

/* ---- derivatives (not provided) ------------------------------------------------------------ */

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    NOT_SUPPORTED(instance, "fmi3GetDirectionalDerivative")
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    NOT_SUPPORTED(instance, "fmi3GetAdjointDerivative")
}

/* ---- configuration mode and clocks (not provided) ------------------------------------------ */

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
    NOT_SUPPORTED(instance, "fmi3EnterConfigurationMode")

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
    NOT_SUPPORTED(instance, "fmi3ExitConfigurationMode")

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    (void)qualifiers;
    NOT_SUPPORTED(instance, "fmi3GetIntervalDecimal")
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    (void)qualifiers;
    NOT_SUPPORTED(instance, "fmi3GetIntervalFraction")
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    NOT_SUPPORTED(instance, "fmi3GetShiftDecimal")
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    NOT_SUPPORTED(instance, "fmi3GetShiftFraction")
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    NOT_SUPPORTED(instance, "fmi3SetIntervalDecimal")
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    NOT_SUPPORTED(instance, "fmi3SetIntervalFraction")
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    NOT_SUPPORTED(instance, "fmi3SetShiftDecimal")
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    NOT_SUPPORTED(instance, "fmi3SetShiftFraction")
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
    NOT_SUPPORTED(instance, "fmi3EvaluateDiscreteStates")

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate;
    (void)terminateSimulation;
    (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined;
    (void)nextEventTime;
    NOT_SUPPORTED(instance, "fmi3UpdateDiscreteStates")
}

/* ---- Model Exchange (not provided) -------------------------------------------------------- */

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
    NOT_SUPPORTED(instance, "fmi3EnterContinuousTimeMode")

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    (void)enterEventMode;
    (void)terminateSimulation;
    NOT_SUPPORTED(instance, "fmi3CompletedIntegratorStep")
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    NOT_SUPPORTED(instance, "fmi3SetTime")
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates;
    (void)nContinuousStates;
    NOT_SUPPORTED(instance, "fmi3SetContinuousStates")
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    (void)derivatives;
    (void)nContinuousStates;
    NOT_SUPPORTED(instance, "fmi3GetContinuousStateDerivatives")
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators) {
    (void)eventIndicators;
    (void)nEventIndicators;
    NOT_SUPPORTED(instance, "fmi3GetEventIndicators")
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates;
    (void)nContinuousStates;
    NOT_SUPPORTED(instance, "fmi3GetContinuousStates")
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    (void)nominals;
    (void)nContinuousStates;
    NOT_SUPPORTED(instance, "fmi3GetNominalsOfContinuousStates")
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    (void)nEventIndicators;
    NOT_SUPPORTED(instance, "fmi3GetNumberOfEventIndicators")
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    (void)nContinuousStates;
    NOT_SUPPORTED(instance, "fmi3GetNumberOfContinuousStates")
}

/* ---- Co-Simulation -------------------------------------------------------------------------- */

fmi3Status fmi3EnterStepMode(fmi3Instance instance)
    NOT_SUPPORTED(instance, "fmi3EnterStepMode (the FMU has no event mode)")

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance,
                                    const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)orders;
    (void)values;
    (void)nValues;
    NOT_SUPPORTED(instance, "fmi3GetOutputDerivatives")
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    HsStatus status;
    GET_CORE(instance)
    (void)noSetFMUStatePriorToCurrentPoint;
    status = hs_do_step(core, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    if (eventHandlingNeeded != NULL) {
        *eventHandlingNeeded = fmi3False;
    }
    if (terminateSimulation != NULL) {
        *terminateSimulation = fmi3False;
    }
    if (earlyReturn != NULL) {
        *earlyReturn = fmi3False;
    }
    if (lastSuccessfulTime != NULL) {
        *lastSuccessfulTime = status == HS_OK ? core->data.time : currentCommunicationPoint;
    }
    return (fmi3Status)status;
}

/* ---- Scheduled Execution (not provided) ------------------------------------------------------ */

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference;
    (void)activationTime;
    NOT_SUPPORTED(instance, "fmi3ActivateModelPartition")
}
