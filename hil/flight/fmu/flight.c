/* FMI 3.0 co-simulation glue of SpacecraftFlight.fmu: the flight computer as an FMI-LS-BUS CAN network FMU
 * (network abstraction, one bus terminal). Its body is the bench's Python flight software
 * (hil.flight.network_node), run in the importing process's own interpreter: the FMU is loaded from Python
 * (fmpy, or a co-simulation tool fmpy runs) and takes the interpreter's lock for each call into it.
 * Rx_Data is read in fmi3UpdateDiscreteStates, where a SYNC runs the control step; its answer waits on
 * Tx_Clock. A step only advances time. Every call checks its state and arguments; what this FMU does not
 * do is refused with the reason. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "guid.h"

enum { VR_TIME = 0, VR_RX_DATA = 1001, VR_RX_CLOCK = 1002, VR_TX_DATA = 1003, VR_TX_CLOCK = 1004 };
typedef enum { INSTANTIATED, INIT_MODE, EVENT_MODE, STEP_MODE, TERMINATED, FAILED } Phase;

typedef struct {
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log;
    Phase phase;
    double time;
    PyObject *node;    /* hil.flight.network_node.FlightNetworkNode */
    PyObject *rx;      /* bytes: the Rx_Data last set */
    bool rx_clock;     /* Rx_Clock set active in this event mode */
    PyObject *queued;  /* bytes: operations waiting on Tx_Clock */
    PyObject *handed;  /* bytes: what fmi3GetBinary handed out, alive until the next call */
} Flight;

static fmi3Status refuse(Flight *f, const char *call, const char *format, ...) {
    char message[512];
    int n = snprintf(message, sizeof(message), "%s: ", call);
    va_list args;
    va_start(args, format);
    vsnprintf(message + n, sizeof(message) - (size_t)n, format, args);
    va_end(args);
    if (f && f->log) f->log(f->environment, fmi3Error, "logStatusError", message);
    return fmi3Error;
}

/* The Python exception just raised, said and cleared (the interpreter's lock held). */
static fmi3Status python_failed(Flight *f, const char *call) {
    PyObject *type, *value, *traceback;
    PyErr_Fetch(&type, &value, &traceback);
    PyObject *text = value ? PyObject_Str(value) : NULL;
    const char *said = text ? PyUnicode_AsUTF8(text) : NULL;
    fmi3Status status = refuse(f, call, "the flight software raised %s: %s",
                               type ? ((PyTypeObject *)type)->tp_name : "an error", said ? said : "(no message)");
    Py_XDECREF(text);
    Py_XDECREF(type);
    Py_XDECREF(value);
    Py_XDECREF(traceback);
    PyErr_Clear();
    if (f) f->phase = FAILED;
    return status;
}

static bool in(Flight *f, const char *call, int allowed) {
    if (!f) return false;
    if (allowed & (1 << f->phase)) return true;
    refuse(f, call, "illegal call sequence (not allowed in the current state)");
    f->phase = FAILED;
    return false;
}
#define ONLY(F, phases) \
    Flight *f = (Flight *)instance; \
    if (!in(f, #F, phases)) return fmi3Error
#define P(phase) (1 << (phase))

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    (void)loggingOn;
    (void)nCategories;
    (void)categories;
    return instance ? fmi3OK : fmi3Error;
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
    (void)loggingOn;
    (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;
    Flight said = {.environment = instanceEnvironment, .log = logMessage};
    const char *call = "fmi3InstantiateCoSimulation";
    if (!instantiationToken || strcmp(instantiationToken, MODEL_GUID) != 0) {
        refuse(&said, call, "instantiationToken %s does not match %s", instantiationToken ? instantiationToken : "(null)",
               MODEL_GUID);
        return NULL;
    }
    if (!eventModeUsed || nRequiredIntermediateVariables > 0 || !resourcePath) {
        refuse(&said, call, "needs event mode (its bus terminal's clocks), a resource path, no intermediate variables");
        return NULL;
    }
    if (!Py_IsInitialized()) {
        refuse(&said, call, "the flight software runs in the importer's Python interpreter: load this FMU from Python");
        return NULL;
    }
    Flight *f = calloc(1, sizeof(Flight));
    if (!f) return NULL;
    *f = said;
    PyGILState_STATE lock = PyGILState_Ensure();
    PyObject *module = PyImport_ImportModule("hil.flight.network_node");
    f->node = module ? PyObject_CallMethod(module, "FlightNetworkNode", "s", resourcePath) : NULL;
    Py_XDECREF(module);
    f->queued = PyBytes_FromStringAndSize(NULL, 0);
    if (!f->node || !f->queued) {
        python_failed(f, call);
        Py_XDECREF(f->node);
        Py_XDECREF(f->queued);
        PyGILState_Release(lock);
        free(f);
        return NULL;
    }
    PyGILState_Release(lock);
    f->phase = INSTANTIATED;
    return f;
}

void fmi3FreeInstance(fmi3Instance instance) {
    Flight *f = (Flight *)instance;
    if (!f) return;
    PyGILState_STATE lock = PyGILState_Ensure();
    PyObject *closed = f->node ? PyObject_CallMethod(f->node, "close", NULL) : NULL;
    if (!closed) PyErr_Clear();
    Py_XDECREF(closed);
    Py_XDECREF(f->node);
    Py_XDECREF(f->rx);
    Py_XDECREF(f->queued);
    Py_XDECREF(f->handed);
    PyGILState_Release(lock);
    free(f);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    ONLY(fmi3EnterInitializationMode, P(INSTANTIATED));
    f->time = startTime;
    f->phase = INIT_MODE;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    ONLY(fmi3ExitInitializationMode, P(INIT_MODE));
    f->phase = EVENT_MODE;  /* event mode used: the first cycle's frames come now */
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    ONLY(fmi3EnterEventMode, P(STEP_MODE));
    f->phase = EVENT_MODE;
    return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    ONLY(fmi3EnterStepMode, P(EVENT_MODE));
    f->rx_clock = false;
    f->phase = STEP_MODE;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    ONLY(fmi3Terminate, P(INIT_MODE) | P(EVENT_MODE) | P(STEP_MODE));
    f->phase = TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    (void)noSetFMUStatePriorToCurrentPoint;
    ONLY(fmi3DoStep, P(STEP_MODE));
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime)
        return refuse(f, "fmi3DoStep", "a NULL output argument");
    if (!(communicationStepSize > 0)) return refuse(f, "fmi3DoStep", "communicationStepSize %g", communicationStepSize);
    f->time = currentCommunicationPoint + communicationStepSize;
    *eventHandlingNeeded = *terminateSimulation = *earlyReturn = fmi3False;
    *lastSuccessfulTime = f->time;
    return fmi3OK;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    ONLY(fmi3UpdateDiscreteStates, P(EVENT_MODE));
    if (!discreteStatesNeedUpdate || !terminateSimulation || !nominalsOfContinuousStatesChanged ||
        !valuesOfContinuousStatesChanged || !nextEventTimeDefined || !nextEventTime)
        return refuse(f, "fmi3UpdateDiscreteStates", "a NULL output argument");
    *discreteStatesNeedUpdate = *terminateSimulation = *nominalsOfContinuousStatesChanged = fmi3False;
    *valuesOfContinuousStatesChanged = *nextEventTimeDefined = fmi3False;
    *nextEventTime = 0.0;
    if (!f->rx_clock || !f->rx) return fmi3OK;
    f->rx_clock = false;
    PyGILState_STATE lock = PyGILState_Ensure();
    PyObject *answer = PyObject_CallMethod(f->node, "receive", "O", f->rx);
    Py_CLEAR(f->rx);
    if (answer) PyBytes_Concat(&f->queued, answer);
    Py_XDECREF(answer);
    fmi3Status status = answer && f->queued ? fmi3OK : python_failed(f, "fmi3UpdateDiscreteStates");
    PyGILState_Release(lock);
    return status;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Float64 values[], size_t nValues) {
    ONLY(fmi3GetFloat64, P(INIT_MODE) | P(EVENT_MODE) | P(STEP_MODE) | P(TERMINATED));
    if (nValues != nValueReferences || (nValueReferences && (!valueReferences || !values)))
        return refuse(f, "fmi3GetFloat64", "%zu values for %zu value references", nValues, nValueReferences);
    for (size_t k = 0; k < nValueReferences; k++) {
        if (valueReferences[k] != VR_TIME) return refuse(f, "fmi3GetFloat64", "no Float64 %u", valueReferences[k]);
        values[k] = f->time;
    }
    return fmi3OK;
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[]) {
    ONLY(fmi3GetClock, P(EVENT_MODE));
    for (size_t k = 0; k < nValueReferences; k++) {
        if (!valueReferences || !values || valueReferences[k] != VR_TX_CLOCK)
            return refuse(f, "fmi3GetClock", "only Tx_Clock (%u) is an output clock", VR_TX_CLOCK);
        values[k] = PyBytes_GET_SIZE(f->queued) > 0;
    }
    return fmi3OK;
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[]) {
    ONLY(fmi3SetClock, P(EVENT_MODE));
    for (size_t k = 0; k < nValueReferences; k++) {
        if (!valueReferences || !values || valueReferences[k] != VR_RX_CLOCK)
            return refuse(f, "fmi3SetClock", "only Rx_Clock (%u) is an input clock", VR_RX_CLOCK);
        f->rx_clock = values[k];
    }
    return fmi3OK;
}

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    ONLY(fmi3GetBinary, P(EVENT_MODE));
    if (nValues != nValueReferences || (nValueReferences && (!valueReferences || !values || !valueSizes)))
        return refuse(f, "fmi3GetBinary", "%zu values for %zu value references", nValues, nValueReferences);
    PyGILState_STATE lock = PyGILState_Ensure();
    fmi3Status status = fmi3OK;
    for (size_t k = 0; k < nValueReferences && status == fmi3OK; k++) {
        if (valueReferences[k] != VR_TX_DATA) {
            status = refuse(f, "fmi3GetBinary", "only Tx_Data (%u) is a Binary output", VR_TX_DATA);
            break;
        }
        Py_XSETREF(f->handed, f->queued);
        f->queued = PyBytes_FromStringAndSize(NULL, 0);
        if (!f->queued) status = python_failed(f, "fmi3GetBinary");
        values[k] = (const fmi3Byte *)PyBytes_AS_STRING(f->handed);
        valueSizes[k] = (size_t)PyBytes_GET_SIZE(f->handed);
    }
    PyGILState_Release(lock);
    return status;
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    ONLY(fmi3SetBinary, P(EVENT_MODE));
    if (nValues != nValueReferences || (nValueReferences && (!valueReferences || !values || !valueSizes)))
        return refuse(f, "fmi3SetBinary", "%zu values for %zu value references", nValues, nValueReferences);
    PyGILState_STATE lock = PyGILState_Ensure();
    fmi3Status status = fmi3OK;
    for (size_t k = 0; k < nValueReferences && status == fmi3OK; k++) {
        if (valueReferences[k] != VR_RX_DATA || (valueSizes[k] && !values[k])) {
            status = refuse(f, "fmi3SetBinary", "only Rx_Data (%u) is a Binary input, and not NULL", VR_RX_DATA);
            break;
        }
        Py_XSETREF(f->rx, PyBytes_FromStringAndSize((const char *)values[k], (Py_ssize_t)valueSizes[k]));
        if (!f->rx) status = python_failed(f, "fmi3SetBinary");
    }
    PyGILState_Release(lock);
    return status;
}

/* What this FMU does not have or do: a call on no variables is fine, the rest refused with the reason. */
static fmi3Status unsupported(fmi3Instance instance, const char *call) {
    return refuse((Flight *)instance, call, "not supported by the flight computer's FMU (co-simulation, a bus "
                                            "terminal and the time only)");
}

#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
#endif
#define NONE(F, ...) \
    fmi3Status F(fmi3Instance instance, __VA_ARGS__) { return unsupported(instance, #F); }
#define NONE0(F) \
    fmi3Status F(fmi3Instance instance) { return unsupported(instance, #F); }
#define NO_TYPE(GET, SET, T) \
    fmi3Status GET(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, T values[], size_t nValues) { \
        return n ? unsupported(instance, #GET) : fmi3OK; \
    } \
    fmi3Status SET(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const T values[], size_t nValues) { \
        return n ? unsupported(instance, #SET) : fmi3OK; \
    }
NO_TYPE(fmi3GetFloat32, fmi3SetFloat32, fmi3Float32)
NO_TYPE(fmi3GetInt8, fmi3SetInt8, fmi3Int8)
NO_TYPE(fmi3GetUInt8, fmi3SetUInt8, fmi3UInt8)
NO_TYPE(fmi3GetInt16, fmi3SetInt16, fmi3Int16)
NO_TYPE(fmi3GetUInt16, fmi3SetUInt16, fmi3UInt16)
NO_TYPE(fmi3GetInt32, fmi3SetInt32, fmi3Int32)
NO_TYPE(fmi3GetUInt32, fmi3SetUInt32, fmi3UInt32)
NO_TYPE(fmi3GetInt64, fmi3SetInt64, fmi3Int64)
NO_TYPE(fmi3GetUInt64, fmi3SetUInt64, fmi3UInt64)
NO_TYPE(fmi3GetBoolean, fmi3SetBoolean, fmi3Boolean)
NO_TYPE(fmi3GetString, fmi3SetString, fmi3String)
fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n, const fmi3Float64 values[],
                          size_t nValues) {
    return n ? unsupported(instance, "fmi3SetFloat64") : fmi3OK;
}
NONE0(fmi3Reset)
NONE0(fmi3EnterConfigurationMode)
NONE0(fmi3ExitConfigurationMode)
NONE0(fmi3EvaluateDiscreteStates)
NONE0(fmi3EnterContinuousTimeMode)
NONE(fmi3GetNumberOfVariableDependencies, fmi3ValueReference vr, size_t *n)
NONE(fmi3GetVariableDependencies, fmi3ValueReference dependent, size_t elementIndicesOfDependent[],
     fmi3ValueReference independents[], size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
     size_t nDependencies)
NONE(fmi3GetFMUState, fmi3FMUState *state)
NONE(fmi3SetFMUState, fmi3FMUState state)
NONE(fmi3FreeFMUState, fmi3FMUState *state)
NONE(fmi3SerializedFMUStateSize, fmi3FMUState state, size_t *size)
NONE(fmi3SerializeFMUState, fmi3FMUState state, fmi3Byte serializedState[], size_t size)
NONE(fmi3DeserializeFMUState, const fmi3Byte serializedState[], size_t size, fmi3FMUState *state)
NONE(fmi3GetDirectionalDerivative, const fmi3ValueReference unknowns[], size_t nUnknowns,
     const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
     fmi3Float64 sensitivity[], size_t nSensitivity)
NONE(fmi3GetAdjointDerivative, const fmi3ValueReference unknowns[], size_t nUnknowns,
     const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
     fmi3Float64 sensitivity[], size_t nSensitivity)
NONE(fmi3GetIntervalDecimal, const fmi3ValueReference vr[], size_t n, fmi3Float64 intervals[],
     fmi3IntervalQualifier qualifiers[])
NONE(fmi3GetIntervalFraction, const fmi3ValueReference vr[], size_t n, fmi3UInt64 counters[],
     fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
NONE(fmi3GetShiftDecimal, const fmi3ValueReference vr[], size_t n, fmi3Float64 shifts[])
NONE(fmi3GetShiftFraction, const fmi3ValueReference vr[], size_t n, fmi3UInt64 counters[], fmi3UInt64 resolutions[])
NONE(fmi3SetIntervalDecimal, const fmi3ValueReference vr[], size_t n, const fmi3Float64 intervals[])
NONE(fmi3SetIntervalFraction, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 counters[],
     const fmi3UInt64 resolutions[])
NONE(fmi3SetShiftDecimal, const fmi3ValueReference vr[], size_t n, const fmi3Float64 shifts[])
NONE(fmi3SetShiftFraction, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 counters[],
     const fmi3UInt64 resolutions[])
NONE(fmi3CompletedIntegratorStep, fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *enterEventMode,
     fmi3Boolean *terminateSimulation)
NONE(fmi3SetTime, fmi3Float64 time)
NONE(fmi3SetContinuousStates, const fmi3Float64 continuousStates[], size_t nContinuousStates)
NONE(fmi3GetContinuousStateDerivatives, fmi3Float64 derivatives[], size_t nContinuousStates)
NONE(fmi3GetEventIndicators, fmi3Float64 eventIndicators[], size_t nEventIndicators)
NONE(fmi3GetContinuousStates, fmi3Float64 continuousStates[], size_t nContinuousStates)
NONE(fmi3GetNominalsOfContinuousStates, fmi3Float64 nominals[], size_t nContinuousStates)
NONE(fmi3GetNumberOfEventIndicators, size_t *nEventIndicators)
NONE(fmi3GetNumberOfContinuousStates, size_t *nContinuousStates)
NONE(fmi3GetOutputDerivatives, const fmi3ValueReference vr[], size_t n, const fmi3Int32 orders[], fmi3Float64 values[],
     size_t nValues)
NONE(fmi3ActivateModelPartition, fmi3ValueReference clockReference, fmi3Float64 activationTime)
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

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
