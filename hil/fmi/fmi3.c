/* The FMI 3.0 co-simulation glue of every FMU here (the plant's, its network build's, the flight
 * computer's), around a model that supplies its variables, its step and its event handling (fmu_model.h):
 * call order, argument checks and logging live here, and no model does. Every entry point asserts the
 * call is legal in the instance's state (one mask per function, as in the standard's state machine),
 * checks its pointers and array sizes, and names the variable in every message. The independent variable
 * `time` is value reference 0. What an FMU does not do (Model Exchange, Scheduled Execution, states,
 * derivatives; event mode, clocks and binaries without FMU_EVENT_MODE) is refused with the reason. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "fmu_model.h"
#include "guid.h"

#define VR_TIME 0
/* The states in which each function may be called. */
#define MASK_fmi3SetDebugLogging ANY
#define MASK_fmi3EnterInitializationMode INSTANTIATED
#define MASK_fmi3ExitInitializationMode INIT_MODE
#define MASK_fmi3Terminate (INIT_MODE | STEP_MODE | EVENT_MODE)
#define MASK_fmi3Reset ANY
#define MASK_fmi3GetFloat64 (INIT_MODE | STEP_MODE | EVENT_MODE | TERMINATED | FAILED)
#define MASK_fmi3GetInt32 (INIT_MODE | STEP_MODE | EVENT_MODE | TERMINATED | FAILED)
#define MASK_fmi3GetBoolean (INIT_MODE | STEP_MODE | EVENT_MODE | TERMINATED | FAILED)
#define MASK_fmi3SetFloat64 (INSTANTIATED | INIT_MODE | STEP_MODE | EVENT_MODE)
#define MASK_fmi3SetInt32 (INSTANTIATED | INIT_MODE)
#define MASK_fmi3DoStep STEP_MODE
/* Event mode's (FMU_EVENT_MODE). */
#define MASK_fmi3EnterEventMode STEP_MODE
#define MASK_fmi3EnterStepMode EVENT_MODE
#define MASK_fmi3UpdateDiscreteStates EVENT_MODE
/* As the FMI 3.0 standard's states allow them (tests/test_fmi3_call_states.py cites the section of each row):
 * clocks in Event Mode only (2.3.5); the terminal's binaries, all clocked, set in Instantiated (2.3.2),
 * Initialization (2.3.3) and Event Mode, got in Initialization, Event Mode and Terminated (2.3.10), neither in
 * Step Mode, where clocked variables are neither set nor got (4.2.1). */
#define MASK_fmi3GetClock EVENT_MODE
#define MASK_fmi3SetClock EVENT_MODE
#define MASK_fmi3GetBinary (INIT_MODE | EVENT_MODE | TERMINATED | FAILED)
#define MASK_fmi3SetBinary (INSTANTIATED | INIT_MODE | EVENT_MODE)

typedef struct {
    Lifecycle life;
    double time;
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log;
    FmuModel *model;
} Instance;

static void say(Lifecycle *life, const char *message) {
    Instance *c = (Instance *)life;
    if (c->log) c->log(c->environment, fmi3Error, "logStatusError", message);
}

/* Refused, said to the importer's logger: fmi3Error. */
#define refuse(c, call, ...) (lifecycle_refuse(&(c)->life, call, __VA_ARGS__), fmi3Error)

#define ASSERT_STATE(F) \
    Instance *inst = (Instance *)instance; \
    if (!lifecycle_allowed(inst, #F, MASK_##F)) return fmi3Error
/* Scalar variables only: one value per value reference. */
#define ASSERT_ARRAYS(F, vr, values) \
    if (nValueReferences > 0 && (!(vr) || !(values))) \
        return refuse(inst, #F, "a NULL array for %zu values", nValueReferences); \
    if (nValues != nValueReferences) \
        return refuse(inst, #F, "%zu values for %zu value references (every variable is a scalar)", nValues, \
                      nValueReferences)
/* `access` (a model's call for value reference k, with a `why` buffer) for each of the value references;
 * the first refusal ends the call. */
#define EACH(F, access) \
    for (size_t k = 0; k < nValueReferences; k++) { \
        char why[256]; \
        const char *bad = (access); \
        if (bad) return refuse(inst, #F, "%s", bad); \
    } \
    return fmi3OK

static const char *name_of(fmi3ValueReference vr, char *out, int n) {
    if (vr == VR_TIME) snprintf(out, (size_t)n, "time");
    else fmu_variable_name(vr, out, n);
    return out;
}

/* What this FMU does not do (capability flags false in modelDescription.xml): refused, with the reason. */
static fmi3Status unsupported(fmi3Instance instance, const char *call) {
    Instance *inst = (Instance *)instance;
    if (inst && instance_is_live(inst)) lifecycle_refuse(&inst->life, call, "not supported by this FMU (%s)", FMU_KIND);
    return fmi3Error;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    ASSERT_STATE(fmi3SetDebugLogging);
    if (nCategories > 0 && !categories) return refuse(inst, "fmi3SetDebugLogging", "a NULL category array");
    for (size_t k = 0; k < nCategories; k++)
        if (!categories[k] || (strcmp(categories[k], "logAll") != 0 && strcmp(categories[k], "logStatusError") != 0))
            return refuse(inst, "fmi3SetDebugLogging", "unknown log category %s",
                          categories[k] ? categories[k] : "NULL");
    inst->life.logging = loggingOn;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)instanceName;
    (void)visible;
    (void)earlyReturnAllowed;  /* a step never returns early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    Instance *c = calloc(1, sizeof(Instance));
    if (!c) return NULL;
    c->environment = instanceEnvironment;
    c->log = logMessage;
    c->life.say = say;
    c->life.logging = loggingOn;
    const char *call = "fmi3InstantiateCoSimulation";
    char why[256];
    if (!instantiationToken || strcmp(instantiationToken, MODEL_GUID) != 0) {
        lifecycle_refuse(&c->life, call, "instantiationToken %s does not match %s",
                         instantiationToken ? instantiationToken : "(null)", MODEL_GUID);
    } else if (eventModeUsed != FMU_EVENT_MODE) {
        lifecycle_refuse(&c->life, call, FMU_EVENT_MODE
                         ? "event mode not asked for: this FMU's bus terminal needs it (hasEventMode true)"
                         : "event mode asked for: this FMU has none (hasEventMode false)");
    } else if (nRequiredIntermediateVariables > 0) {
        lifecycle_refuse(&c->life, call, "%zu intermediate variables asked for: this FMU gives none",
                         nRequiredIntermediateVariables);
    } else if (!(c->model = fmu_new(resourcePath, why, sizeof(why)))) {
        lifecycle_refuse(&c->life, call, "%s", why);
    } else if (!instance_register(c)) {
        lifecycle_refuse(&c->life, call, "more than %d live instances", MAX_INSTANCES);
        fmu_free(c->model);
    } else {
        c->life.phase = INSTANTIATED;
        return c;
    }
    free(c);
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    Instance *inst = (Instance *)instance;
    if (!inst || !instance_forget(inst)) return;  /* NULL, or freed already: nothing to do */
    fmu_free(inst->model);
    free(inst);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    ASSERT_STATE(fmi3EnterInitializationMode);
    if (!isfinite(startTime))
        return refuse(inst, "fmi3EnterInitializationMode", "startTime must be finite, got %g", startTime);
    if (stopTimeDefined && !(stopTime >= startTime))
        return refuse(inst, "fmi3EnterInitializationMode", "stopTime %g before startTime %g", stopTime, startTime);
    inst->time = startTime;
    inst->life.phase = INIT_MODE;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    ASSERT_STATE(fmi3ExitInitializationMode);
    char why[256];
    if (fmu_initialize(inst->model, inst->time, why, sizeof(why))) {
        inst->life.phase = FAILED;
        return refuse(inst, "fmi3ExitInitializationMode", "%s", why);
    }
    inst->life.phase = FMU_EVENT_MODE ? EVENT_MODE : STEP_MODE;  /* with event mode, the first cycle's events now */
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    ASSERT_STATE(fmi3Terminate);
    inst->life.phase = TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    Instance *inst = (Instance *)instance;
    if (!lifecycle_allowed(inst, "fmi3Reset", MASK_fmi3Reset)) return fmi3Error;
    char why[256];
    if (fmu_reset(inst->model, why, sizeof(why))) return refuse(inst, "fmi3Reset", "%s", why);
    inst->time = 0.0;
    inst->life.phase = INSTANTIATED;
    return fmi3OK;
}

static const char *get_float64(const Instance *inst, fmi3ValueReference vr, double *value, char *why, int why_size) {
    if (vr != VR_TIME) return fmu_get_float64(inst->model, vr, value, why, why_size);
    *value = inst->time;
    return NULL;
}

static const char *set_float64(Instance *inst, fmi3ValueReference vr, double value, char *why, int why_size) {
    if (vr == VR_TIME) return "time is the independent variable: it cannot be set";
    return fmu_set_float64(inst->model, inst->life.phase, vr, value, why, why_size);
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Float64 values[], size_t nValues) {
    ASSERT_STATE(fmi3GetFloat64);
    ASSERT_ARRAYS(fmi3GetFloat64, valueReferences, values);
    EACH(fmi3GetFloat64, get_float64(inst, valueReferences[k], &values[k], why, sizeof(why)));
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Float64 values[], size_t nValues) {
    ASSERT_STATE(fmi3SetFloat64);
    ASSERT_ARRAYS(fmi3SetFloat64, valueReferences, values);
    EACH(fmi3SetFloat64, set_float64(inst, valueReferences[k], values[k], why, sizeof(why)));
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Int32 values[], size_t nValues) {
    ASSERT_STATE(fmi3GetInt32);
    ASSERT_ARRAYS(fmi3GetInt32, valueReferences, values);
    EACH(fmi3GetInt32, fmu_get_int32(inst->model, valueReferences[k], &values[k], why, sizeof(why)));
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Int32 values[], size_t nValues) {
    ASSERT_STATE(fmi3SetInt32);
    ASSERT_ARRAYS(fmi3SetInt32, valueReferences, values);
    EACH(fmi3SetInt32, fmu_set_int32(inst->model, inst->life.phase, valueReferences[k], values[k], why, sizeof(why)));
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Boolean values[], size_t nValues) {
    ASSERT_STATE(fmi3GetBoolean);
    ASSERT_ARRAYS(fmi3GetBoolean, valueReferences, values);
    EACH(fmi3GetBoolean, fmu_get_boolean(inst->model, valueReferences[k], &values[k], why, sizeof(why)));
}

/* The variable types no model here has: a call with no value references is fine, any other refused. */
static fmi3Status no_variables(fmi3Instance instance, const char *call, const fmi3ValueReference vr[], size_t n,
                               const char *type) {
    Instance *inst = (Instance *)instance;
    if (!lifecycle_allowed(inst, call, ANY)) return fmi3Error;
    if (n == 0) return fmi3OK;
    char name[48];
    return refuse(inst, call, "the model has no %s variables (value reference %u%s%s)", type, vr ? vr[0] : 0,
                  vr ? ": " : "", vr ? name_of(vr[0], name, sizeof(name)) : "");
}

#define NO_VARIABLES(GET, SET, T, TYPE) \
    fmi3Status GET(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, T values[], size_t nValues) { \
        (void)values; \
        (void)nValues; \
        return no_variables(instance, #GET, vr, n, TYPE); \
    } \
    fmi3Status SET(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const T values[], size_t nValues) { \
        (void)values; \
        (void)nValues; \
        return no_variables(instance, #SET, vr, n, TYPE); \
    }

NO_VARIABLES(fmi3GetFloat32, fmi3SetFloat32, fmi3Float32, "Float32")
NO_VARIABLES(fmi3GetInt8, fmi3SetInt8, fmi3Int8, "Int8")
NO_VARIABLES(fmi3GetUInt8, fmi3SetUInt8, fmi3UInt8, "UInt8")
NO_VARIABLES(fmi3GetInt16, fmi3SetInt16, fmi3Int16, "Int16")
NO_VARIABLES(fmi3GetUInt16, fmi3SetUInt16, fmi3UInt16, "UInt16")
NO_VARIABLES(fmi3GetUInt32, fmi3SetUInt32, fmi3UInt32, "UInt32")
NO_VARIABLES(fmi3GetInt64, fmi3SetInt64, fmi3Int64, "Int64")
NO_VARIABLES(fmi3GetUInt64, fmi3SetUInt64, fmi3UInt64, "UInt64")
NO_VARIABLES(fmi3GetString, fmi3SetString, fmi3String, "String")


fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Boolean values[],
                          size_t nValues) {
    (void)values;
    (void)nValues;
    return no_variables(instance, "fmi3SetBoolean", vr, n, "settable Boolean");
}

/* Clocks and binaries: the bus terminal's, with event mode; an FMU without has none. */
#define EVENTS(F, vr, n, TYPE) \
    if (!FMU_EVENT_MODE) return no_variables(instance, #F, vr, n, TYPE); \
    ASSERT_STATE(F)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t sizes[], fmi3Binary values[], size_t nValues) {
    EVENTS(fmi3GetBinary, valueReferences, nValueReferences, "Binary");
    ASSERT_ARRAYS(fmi3GetBinary, valueReferences, values);
    if (nValueReferences > 0 && !sizes) return refuse(inst, "fmi3GetBinary", "a NULL sizes array");
    EACH(fmi3GetBinary, fmu_get_binary(inst->model, valueReferences[k], &values[k], &sizes[k], why, sizeof(why)));
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t sizes[], const fmi3Binary values[], size_t nValues) {
    EVENTS(fmi3SetBinary, valueReferences, nValueReferences, "Binary");
    ASSERT_ARRAYS(fmi3SetBinary, valueReferences, values);
    if (nValueReferences > 0 && !sizes) return refuse(inst, "fmi3SetBinary", "a NULL sizes array");
    for (size_t k = 0; k < nValueReferences; k++)
        if (sizes[k] > 0 && !values[k]) {
            char name[48];
            return refuse(inst, "fmi3SetBinary", "%s: a NULL binary of %zu bytes",
                          name_of(valueReferences[k], name, sizeof(name)), sizes[k]);
        }
    EACH(fmi3SetBinary, fmu_set_binary(inst->model, valueReferences[k], values[k], sizes[k], why, sizeof(why)));
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[]) {
    EVENTS(fmi3GetClock, valueReferences, nValueReferences, "Clock");
    if (nValueReferences > 0 && (!valueReferences || !values))
        return refuse(inst, "fmi3GetClock", "a NULL array for %zu clocks", nValueReferences);
    EACH(fmi3GetClock, fmu_get_clock(inst->model, valueReferences[k], &values[k], why, sizeof(why)));
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[]) {
    EVENTS(fmi3SetClock, valueReferences, nValueReferences, "Clock");
    if (nValueReferences > 0 && (!valueReferences || !values))
        return refuse(inst, "fmi3SetClock", "a NULL array for %zu clocks", nValueReferences);
    EACH(fmi3SetClock, fmu_set_clock(inst->model, valueReferences[k], values[k], why, sizeof(why)));
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    (void)noSetFMUStatePriorToCurrentPoint;
    ASSERT_STATE(fmi3DoStep);
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime)
        return refuse(inst, "fmi3DoStep", "a NULL output argument (eventHandlingNeeded, terminateSimulation, "
                                          "earlyReturn and lastSuccessfulTime are required)");
    *eventHandlingNeeded = *terminateSimulation = *earlyReturn = fmi3False;
    *lastSuccessfulTime = inst->time;
    double t = currentCommunicationPoint;
    if (!isfinite(t) || fabs(t - inst->time) > 1e-9 * fmax(1.0, fabs(inst->time)))
        return refuse(inst, "fmi3DoStep", "currentCommunicationPoint %.17g is not the expected %.17g", t, inst->time);
    char why[256];
    bool lost = false, event = false;
    if (fmu_step(inst->model, t, communicationStepSize, &lost, &event, why, sizeof(why))) {
        if (lost) inst->life.phase = FAILED;
        *terminateSimulation = lost;  /* the state is lost */
        return refuse(inst, "fmi3DoStep", "%s", why);
    }
    inst->time = *lastSuccessfulTime = t + communicationStepSize;
    *eventHandlingNeeded = event;
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    if (!FMU_EVENT_MODE) return unsupported(instance, "fmi3EnterEventMode");
    ASSERT_STATE(fmi3EnterEventMode);
    inst->life.phase = EVENT_MODE;
    return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    if (!FMU_EVENT_MODE) return unsupported(instance, "fmi3EnterStepMode");
    ASSERT_STATE(fmi3EnterStepMode);
    fmu_enter_step_mode(inst->model);
    inst->life.phase = STEP_MODE;
    return fmi3OK;
}

/* No model here has a continuous state or a next event of its own. */
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    if (!FMU_EVENT_MODE) return unsupported(instance, "fmi3UpdateDiscreteStates");
    ASSERT_STATE(fmi3UpdateDiscreteStates);
    if (!discreteStatesNeedUpdate || !terminateSimulation || !nominalsOfContinuousStatesChanged ||
        !valuesOfContinuousStatesChanged || !nextEventTimeDefined || !nextEventTime)
        return refuse(inst, "fmi3UpdateDiscreteStates", "a NULL output argument (all six are required)");
    *discreteStatesNeedUpdate = *terminateSimulation = *nominalsOfContinuousStatesChanged = fmi3False;
    *valuesOfContinuousStatesChanged = *nextEventTimeDefined = fmi3False;
    *nextEventTime = 0.0;
    char why[256];
    if (fmu_update_discrete_states(inst->model, why, sizeof(why))) {
        inst->life.phase = FAILED;
        return refuse(inst, "fmi3UpdateDiscreteStates", "%s", why);
    }
    return fmi3OK;
}

#define UNSUPPORTED(F, ...) \
    fmi3Status F(fmi3Instance instance, __VA_ARGS__) { return unsupported(instance, #F); }
#define UNSUPPORTED0(F) \
    fmi3Status F(fmi3Instance instance) { return unsupported(instance, #F); }

#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
#endif
UNSUPPORTED0(fmi3EnterConfigurationMode)
UNSUPPORTED0(fmi3ExitConfigurationMode)
UNSUPPORTED0(fmi3EvaluateDiscreteStates)
UNSUPPORTED0(fmi3EnterContinuousTimeMode)
UNSUPPORTED(fmi3GetNumberOfVariableDependencies, fmi3ValueReference vr, size_t *n)
UNSUPPORTED(fmi3GetVariableDependencies, fmi3ValueReference dependent, size_t elementIndicesOfDependent[],
            fmi3ValueReference independents[], size_t elementIndicesOfIndependents[],
            fmi3DependencyKind dependencyKinds[], size_t nDependencies)
UNSUPPORTED(fmi3GetFMUState, fmi3FMUState *state)
UNSUPPORTED(fmi3SetFMUState, fmi3FMUState state)
UNSUPPORTED(fmi3FreeFMUState, fmi3FMUState *state)
UNSUPPORTED(fmi3SerializedFMUStateSize, fmi3FMUState state, size_t *size)
UNSUPPORTED(fmi3SerializeFMUState, fmi3FMUState state, fmi3Byte serializedState[], size_t size)
UNSUPPORTED(fmi3DeserializeFMUState, const fmi3Byte serializedState[], size_t size, fmi3FMUState *state)
UNSUPPORTED(fmi3GetDirectionalDerivative, const fmi3ValueReference unknowns[], size_t nUnknowns,
            const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
            fmi3Float64 sensitivity[], size_t nSensitivity)
UNSUPPORTED(fmi3GetAdjointDerivative, const fmi3ValueReference unknowns[], size_t nUnknowns,
            const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
            fmi3Float64 sensitivity[], size_t nSensitivity)
UNSUPPORTED(fmi3GetIntervalDecimal, const fmi3ValueReference vr[], size_t n, fmi3Float64 intervals[],
            fmi3IntervalQualifier qualifiers[])
UNSUPPORTED(fmi3GetIntervalFraction, const fmi3ValueReference vr[], size_t n, fmi3UInt64 counters[],
            fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
UNSUPPORTED(fmi3GetShiftDecimal, const fmi3ValueReference vr[], size_t n, fmi3Float64 shifts[])
UNSUPPORTED(fmi3GetShiftFraction, const fmi3ValueReference vr[], size_t n, fmi3UInt64 counters[],
            fmi3UInt64 resolutions[])
UNSUPPORTED(fmi3SetIntervalDecimal, const fmi3ValueReference vr[], size_t n, const fmi3Float64 intervals[])
UNSUPPORTED(fmi3SetIntervalFraction, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 counters[],
            const fmi3UInt64 resolutions[])
UNSUPPORTED(fmi3SetShiftDecimal, const fmi3ValueReference vr[], size_t n, const fmi3Float64 shifts[])
UNSUPPORTED(fmi3SetShiftFraction, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 counters[],
            const fmi3UInt64 resolutions[])
UNSUPPORTED(fmi3CompletedIntegratorStep, fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *enterEventMode,
            fmi3Boolean *terminateSimulation)
UNSUPPORTED(fmi3SetTime, fmi3Float64 time)
UNSUPPORTED(fmi3SetContinuousStates, const fmi3Float64 continuousStates[], size_t nContinuousStates)
UNSUPPORTED(fmi3GetContinuousStateDerivatives, fmi3Float64 derivatives[], size_t nContinuousStates)
UNSUPPORTED(fmi3GetEventIndicators, fmi3Float64 eventIndicators[], size_t nEventIndicators)
UNSUPPORTED(fmi3GetContinuousStates, fmi3Float64 continuousStates[], size_t nContinuousStates)
UNSUPPORTED(fmi3GetNominalsOfContinuousStates, fmi3Float64 nominals[], size_t nContinuousStates)
UNSUPPORTED(fmi3GetNumberOfEventIndicators, size_t *nEventIndicators)
UNSUPPORTED(fmi3GetNumberOfContinuousStates, size_t *nContinuousStates)
UNSUPPORTED(fmi3GetOutputDerivatives, const fmi3ValueReference vr[], size_t n, const fmi3Int32 orders[],
            fmi3Float64 values[], size_t nValues)
UNSUPPORTED(fmi3ActivateModelPartition, fmi3ValueReference clockReference, fmi3Float64 activationTime)
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

/* Only co-simulation: the other interface types are not in modelDescription.xml. */
fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError", "only co-simulation is supported");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    return fmi3InstantiateModelExchange(instanceName, instantiationToken, resourcePath, visible, loggingOn,
                                        instanceEnvironment, logMessage);
}
