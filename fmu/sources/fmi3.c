/* FMI 3.0 co-simulation glue around model.c, beside fmi2.c over the same model_do_step: call order,
 * argument checks and logging live here; physics does not. Every entry point asserts the call is legal
 * in the instance's state (one mask per function, as in the standard's state machine), checks its
 * pointers and array sizes, and names the variable in every message. Variables are typed: Float64 (the
 * independent variable `time` at value reference 0, then the model's reals), Int32 (the seed), Boolean.
 * Built with SPACECRAFT_NETWORK it is SpacecraftCAN.fmu's glue: the plant's CAN node (can_node.c) behind
 * an FMI-LS-BUS bus terminal, event mode, clocks and binaries; otherwise those calls are refused with a
 * reason, as Model Exchange and Scheduled Execution always are. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "can_node.h"
#include "fmi3Functions.h"
#include "glue.h"
#include "guid.h"

#ifndef SPACECRAFT_NETWORK
#define SPACECRAFT_NETWORK 0
#endif
static const bool NETWORK = SPACECRAFT_NETWORK;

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
/* The bus terminal's (the network build). */
#define MASK_fmi3EnterEventMode STEP_MODE
#define MASK_fmi3EnterStepMode EVENT_MODE
#define MASK_fmi3UpdateDiscreteStates EVENT_MODE
#define MASK_fmi3GetClock EVENT_MODE
#define MASK_fmi3SetClock EVENT_MODE
#define MASK_fmi3GetBinary EVENT_MODE
#define MASK_fmi3SetBinary EVENT_MODE

typedef struct {
    Glue g;
    char *name;
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log;
    CanNode node;                     /* the network build's; idle in the plain one */
    bool rx_clock;                    /* Rx_Clock set active in this event mode */
    uint8_t rx[LSBUS_RX_CAPACITY];    /* the Rx_Data binary last set */
    size_t rx_size;
} Instance;

static void say(Glue *g, const char *message) {
    Instance *c = (Instance *)g;
    if (c->log) c->log(c->environment, fmi3Error, "logStatusError", message);
}

/* Refused, said to the importer's logger: fmi3Error. */
#define refuse(c, call, ...) (glue_refuse(&(c)->g, call, __VA_ARGS__), fmi3Error)
#define allowed(c, call, phases) glue_allowed(c, call, phases)

#define ASSERT_STATE(F) \
    Instance *inst = (Instance *)instance; \
    if (!allowed(inst, #F, MASK_##F)) return fmi3Error
/* Scalar variables only: one value per value reference. */
#define ASSERT_ARRAYS(F, vr, values) \
    if (nValueReferences > 0 && (!(vr) || !(values))) \
        return refuse(inst, #F, "a NULL array for %zu values", nValueReferences); \
    if (nValues != nValueReferences) \
        return refuse(inst, #F, "%zu values for %zu value references (every variable is a scalar)", nValues, \
                      nValueReferences)

static const char *name_of(fmi3ValueReference vr, char *out, int n) {
    if (vr == VR_TIME || (NETWORK && (vr == VR_CONTROL_PERIOD || vr == VR_WATCHDOG_CYCLES))) {
        snprintf(out, (size_t)n, vr == VR_TIME ? "time" : vr == VR_CONTROL_PERIOD ? "control_period" : "watchdog_cycles");
        return out;
    }
    model_variable_name(vr, out, n);
    return out;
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
    inst->g.logging = loggingOn;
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
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed;  /* a step never returns early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    if (!instanceName || !*instanceName) instanceName = "Spacecraft";
    Instance *c = calloc(1, sizeof(Instance));
    if (!c) return NULL;
    c->environment = instanceEnvironment;
    c->log = logMessage;
    c->g.say = say;
    c->g.logging = loggingOn;
    c->name = malloc(strlen(instanceName) + 1);
    if (!c->name) {
        free(c);
        return NULL;
    }
    strcpy(c->name, instanceName);
    if (!instantiationToken || strcmp(instantiationToken, MODEL_GUID) != 0) {
        glue_refuse(&c->g, "fmi3InstantiateCoSimulation", "instantiationToken %s does not match %s",
               instantiationToken ? instantiationToken : "(null)", MODEL_GUID);
    } else if (eventModeUsed != NETWORK) {
        glue_refuse(&c->g, "fmi3InstantiateCoSimulation", NETWORK
                    ? "event mode not asked for: this network FMU's bus terminal needs it (hasEventMode true)"
                    : "event mode asked for: this FMU has none (hasEventMode false)");
    } else if (nRequiredIntermediateVariables > 0) {
        glue_refuse(&c->g, "fmi3InstantiateCoSimulation", "%zu intermediate variables asked for: this FMU gives none",
               nRequiredIntermediateVariables);
    } else if (!instance_register(c)) {
        glue_refuse(&c->g, "fmi3InstantiateCoSimulation", "more than %d live instances", MAX_INSTANCES);
    } else {
        glue_start(&c->g);
        node_start(&c->node);
        return c;
    }
    free(c->name);
    free(c);
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    Instance *inst = (Instance *)instance;
    if (!inst || !instance_forget(inst)) return;  /* NULL, or freed already: nothing to do */
    free(inst->name);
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
    inst->g.start_time = inst->g.time = startTime;
    inst->g.phase = INIT_MODE;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    ASSERT_STATE(fmi3ExitInitializationMode);
    char why[256];
    const char *bad = NETWORK ? node_initialize(&inst->node, why, sizeof(why)) : NULL;
    if (bad) {
        inst->g.phase = FAILED;
        return refuse(inst, "fmi3ExitInitializationMode", "%s %s", bad, why);
    }
    if (glue_exit_initialization(&inst->g, why, sizeof(why))) return refuse(inst, "fmi3ExitInitializationMode", "%s", why);
    if (NETWORK) {  /* into event mode, the first cycle's sensor frames waiting on Tx_Clock */
        node_send_sensors(&inst->node, &inst->g.model);
        inst->g.phase = EVENT_MODE;
    }
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    ASSERT_STATE(fmi3Terminate);
    inst->g.phase = TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    ASSERT_STATE(fmi3Reset);
    glue_start(&inst->g);
    node_start(&inst->node);
    return fmi3OK;
}

#define EACH(F, access) GLUE_EACH(nValueReferences, F, access, fmi3OK)

/* A parameter of the network build's node: settable before initialization ends, checked when it does. */
static const char *node_parameter(const Instance *inst, const char *name, char *why, int why_size) {
    if (inst->g.phase & (INSTANTIATED | INIT_MODE)) return NULL;
    snprintf(why, (size_t)why_size, "%s cannot be set after initialization", name);
    return why;
}

static const char *get_float64(const Instance *inst, fmi3ValueReference vr, double *value, char *why, int why_size) {
    if (vr == VR_TIME || (NETWORK && vr == VR_CONTROL_PERIOD)) {
        *value = vr == VR_TIME ? inst->g.time : inst->node.period;
        return NULL;
    }
    return glue_get_real(&inst->g, vr, value, why, why_size);
}

static const char *set_float64(Instance *inst, fmi3ValueReference vr, double value, char *why, int why_size) {
    if (vr == VR_TIME) return "time is the independent variable: it cannot be set";
    if (NETWORK && vr == VR_CONTROL_PERIOD) {
        const char *bad = node_parameter(inst, "control_period", why, why_size);
        if (!bad) inst->node.period = value;
        return bad;
    }
    if (NETWORK && vr >= VR_V && vr < VR_V + 3) {
        snprintf(why, (size_t)why_size, "V[%u] is not an input of the network FMU: the wheel driver sets it from "
                                        "WHEEL_CMD frames", vr - VR_V + 1);
        return why;
    }
    return glue_set_real(&inst->g, vr, value, why, why_size);
}

static const char *get_int32(const Instance *inst, fmi3ValueReference vr, int *value, char *why, int why_size) {
    if (NETWORK && vr == VR_WATCHDOG_CYCLES) {
        *value = inst->node.watchdog_cycles;
        return NULL;
    }
    return glue_get_seed(&inst->g, vr, value, why, why_size);
}

static const char *set_int32(Instance *inst, fmi3ValueReference vr, int value, char *why, int why_size) {
    if (NETWORK && vr == VR_WATCHDOG_CYCLES) {
        const char *bad = node_parameter(inst, "watchdog_cycles", why, why_size);
        if (!bad) inst->node.watchdog_cycles = value;
        return bad;
    }
    return glue_set_seed(&inst->g, vr, value, why, why_size);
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
    EACH(fmi3GetInt32, get_int32(inst, valueReferences[k], &values[k], why, sizeof(why)));
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Int32 values[], size_t nValues) {
    ASSERT_STATE(fmi3SetInt32);
    ASSERT_ARRAYS(fmi3SetInt32, valueReferences, values);
    EACH(fmi3SetInt32, set_int32(inst, valueReferences[k], values[k], why, sizeof(why)));
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Boolean values[], size_t nValues) {
    ASSERT_STATE(fmi3GetBoolean);
    ASSERT_ARRAYS(fmi3GetBoolean, valueReferences, values);
    EACH(fmi3GetBoolean, glue_get_boolean(&inst->g, valueReferences[k], &values[k], why, sizeof(why)));
}

/* The variable types the model has none of: a call with no value references is fine, any other refused. */
static fmi3Status no_variables(fmi3Instance instance, const char *call, const fmi3ValueReference vr[], size_t n,
                               const char *type) {
    Instance *inst = (Instance *)instance;
    if (!allowed(inst, call, ANY)) return fmi3Error;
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
static fmi3Status unsupported(fmi3Instance instance, const char *call);

/* The bus terminal, in the network build: Tx_Clock ticks while operations wait, Tx_Data hands them out;
 * Rx_Data and Rx_Clock take the bus's operations, read in fmi3UpdateDiscreteStates. The plain build has
 * no Binary or Clock variables. */
#define TERMINAL(F, vr, n, TYPE) \
    if (!NETWORK) return no_variables(instance, #F, vr, n, TYPE); \
    ASSERT_STATE(F)

static fmi3Status not_terminal(Instance *inst, const char *call, fmi3ValueReference vr, const char *what) {
    char name[48];
    return refuse(inst, call, "%s is not %s", name_of(vr, name, sizeof(name)), what);
}

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t sizes[], fmi3Binary values[], size_t nValues) {
    TERMINAL(fmi3GetBinary, valueReferences, nValueReferences, "Binary");
    ASSERT_ARRAYS(fmi3GetBinary, valueReferences, values);
    if (nValueReferences > 0 && !sizes) return refuse(inst, "fmi3GetBinary", "a NULL sizes array");
    for (size_t k = 0; k < nValueReferences; k++) {
        if (valueReferences[k] != VR_TX_DATA) return not_terminal(inst, "fmi3GetBinary", valueReferences[k], "Tx_Data");
        lsbus_hand_out(&inst->node.tx, &values[k], &sizes[k]);
    }
    return fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t sizes[], const fmi3Binary values[], size_t nValues) {
    TERMINAL(fmi3SetBinary, valueReferences, nValueReferences, "Binary");
    ASSERT_ARRAYS(fmi3SetBinary, valueReferences, values);
    if (nValueReferences > 0 && !sizes) return refuse(inst, "fmi3SetBinary", "a NULL sizes array");
    for (size_t k = 0; k < nValueReferences; k++) {
        if (valueReferences[k] != VR_RX_DATA) return not_terminal(inst, "fmi3SetBinary", valueReferences[k], "Rx_Data");
        if (sizes[k] > LSBUS_RX_CAPACITY)
            return refuse(inst, "fmi3SetBinary", "Rx_Data of %zu bytes: at most %u are taken", sizes[k], LSBUS_RX_CAPACITY);
        if (sizes[k] > 0 && !values[k]) return refuse(inst, "fmi3SetBinary", "Rx_Data: a NULL binary of %zu bytes", sizes[k]);
        if (sizes[k] > 0) memcpy(inst->rx, values[k], sizes[k]);
        inst->rx_size = sizes[k];
    }
    return fmi3OK;
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[]) {
    TERMINAL(fmi3GetClock, valueReferences, nValueReferences, "Clock");
    if (nValueReferences > 0 && (!valueReferences || !values))
        return refuse(inst, "fmi3GetClock", "a NULL array for %zu clocks", nValueReferences);
    for (size_t k = 0; k < nValueReferences; k++) {
        if (valueReferences[k] != VR_TX_CLOCK) return not_terminal(inst, "fmi3GetClock", valueReferences[k], "Tx_Clock");
        values[k] = inst->node.tx.queued_size > 0;
    }
    return fmi3OK;
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[]) {
    TERMINAL(fmi3SetClock, valueReferences, nValueReferences, "Clock");
    if (nValueReferences > 0 && (!valueReferences || !values))
        return refuse(inst, "fmi3SetClock", "a NULL array for %zu clocks", nValueReferences);
    for (size_t k = 0; k < nValueReferences; k++) {
        if (valueReferences[k] != VR_RX_CLOCK) return not_terminal(inst, "fmi3SetClock", valueReferences[k], "Rx_Clock");
        inst->rx_clock = values[k];
    }
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    (void)noSetFMUStatePriorToCurrentPoint;
    ASSERT_STATE(fmi3DoStep);
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime)
        return refuse(inst, "fmi3DoStep", "a NULL output argument (eventHandlingNeeded, terminateSimulation, "
                                          "earlyReturn and lastSuccessfulTime are required)");
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = inst->g.time;
    CanNode *node = &inst->node;
    if (NETWORK && fabs(communicationStepSize - node->period) > 1e-9 * node->period)
        return refuse(inst, "fmi3DoStep", "communicationStepSize %.17g is not the control period %.17g: a step of "
                      "the network FMU is one control cycle", communicationStepSize, node->period);
    char why[256];
    const char *bad = glue_do_step(&inst->g, currentCommunicationPoint, communicationStepSize, why, sizeof(why));
    *lastSuccessfulTime = inst->g.time;
    if (bad) {
        *terminateSimulation = inst->g.phase == FAILED;  /* the state is lost */
        return refuse(inst, "fmi3DoStep", "%s", why);
    }
    if (NETWORK) {  /* the next cycle's sensor frames and SYNC, behind RIG_STATUS: Tx_Clock ticks */
        node_send_sensors(node, &inst->g.model);
        *eventHandlingNeeded = node->tx.queued_size > 0;
    }
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    if (!NETWORK) return unsupported(instance, "fmi3EnterEventMode");
    ASSERT_STATE(fmi3EnterEventMode);
    inst->g.phase = EVENT_MODE;
    return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    if (!NETWORK) return unsupported(instance, "fmi3EnterStepMode");
    ASSERT_STATE(fmi3EnterStepMode);
    inst->rx_clock = false;
    node_apply(&inst->node, &inst->g.model);  /* the cycle's event mode is over: the wheel driver latches */
    inst->g.phase = STEP_MODE;
    return fmi3OK;
}

/* Rx_Data read when Rx_Clock ticked: frames checked and taken, a malformed operation answered with a Format
 * Error (Tx_Clock then ticks). Nothing here has a continuous state or a next event of its own. */
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    if (!NETWORK) return unsupported(instance, "fmi3UpdateDiscreteStates");
    ASSERT_STATE(fmi3UpdateDiscreteStates);
    if (!discreteStatesNeedUpdate || !terminateSimulation || !nominalsOfContinuousStatesChanged ||
        !valuesOfContinuousStatesChanged || !nextEventTimeDefined || !nextEventTime)
        return refuse(inst, "fmi3UpdateDiscreteStates", "a NULL output argument (all six are required)");
    if (inst->rx_clock) node_receive(&inst->node, inst->rx, inst->rx_size);
    inst->rx_clock = false;
    inst->rx_size = 0;
    *discreteStatesNeedUpdate = *terminateSimulation = *nominalsOfContinuousStatesChanged = fmi3False;
    *valuesOfContinuousStatesChanged = *nextEventTimeDefined = fmi3False;
    *nextEventTime = 0.0;
    return fmi3OK;
}

/* What this FMU does not do (capability flags false in modelDescription.xml): refused, with the reason. */
static fmi3Status unsupported(fmi3Instance instance, const char *call) {
    Instance *inst = (Instance *)instance;
    if (inst && instance_is_live(inst)) glue_refuse(&inst->g, call, NETWORK ? "not supported by this FMU (co-simulation with a bus terminal)"
                                                                  : "not supported by this FMU (co-simulation, no events)");
    return fmi3Error;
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
