/* FMI 2.0 co-simulation glue around model.c: call order, argument checks and
 * logging live here; physics does not. Every entry point asserts the call is
 * legal in the instance's state (one mask per function, as in the FMI
 * standard's state machine), checks its pointers, and names the variable in
 * every message. Freed instances are forgotten, so a second free, or a call
 * on a freed instance, is refused rather than crashing the importer. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "glue.h"
#include "guid.h"

/* The states in which each function may be called. */
#define MASK_fmi2SetDebugLogging ANY
#define MASK_fmi2SetupExperiment INSTANTIATED
#define MASK_fmi2EnterInitializationMode INSTANTIATED
#define MASK_fmi2ExitInitializationMode INIT_MODE
#define MASK_fmi2Terminate (INIT_MODE | STEP_MODE)
#define MASK_fmi2Reset ANY
#define MASK_fmi2GetReal ANY
#define MASK_fmi2GetInteger ANY
#define MASK_fmi2GetBoolean ANY
#define MASK_fmi2GetString ANY
#define MASK_fmi2SetReal (INSTANTIATED | INIT_MODE | STEP_MODE)
#define MASK_fmi2SetInteger (INSTANTIATED | INIT_MODE)
#define MASK_fmi2SetBoolean (INSTANTIATED | INIT_MODE | STEP_MODE)
#define MASK_fmi2SetString (INSTANTIATED | INIT_MODE | STEP_MODE)
#define MASK_fmi2DoStep STEP_MODE
#define MASK_fmi2GetStatus (STEP_MODE | TERMINATED | FAILED)

typedef struct {
    Glue g;
    fmi2String name;
    fmi2CallbackFunctions cb;
} Instance;

static void say(Lifecycle *life, const char *message) {
    Instance *c = (Instance *)life;
    if (c->cb.logger) c->cb.logger(c->cb.componentEnvironment, c->name, fmi2Error, "logStatusError", "%s", message);
}

/* Refused, said to the importer's logger: fmi2Error. */
#define refuse(c, call, ...) (lifecycle_refuse(&(c)->g.life, call, __VA_ARGS__), fmi2Error)
#define allowed(c, call, phases) lifecycle_allowed(c, call, phases)

#define ASSERT_STATE(F) \
    Instance *inst = (Instance *)c; \
    if (!allowed(inst, #F, MASK_##F)) return fmi2Error
#define ASSERT_ARRAYS(F, vr, value) \
    if (nvr > 0 && (!(vr) || !(value))) return refuse(inst, #F, "a NULL array for %zu values", nvr)

static const char *name_of(fmi2ValueReference vr, char *out, int n) {
    model_variable_name(vr, out, n);
    return out;
}


const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String categories[]) {
    ASSERT_STATE(fmi2SetDebugLogging);
    if (n > 0 && !categories) return refuse(inst, "fmi2SetDebugLogging", "a NULL category array");
    for (size_t k = 0; k < n; k++)
        if (!categories[k] || (strcmp(categories[k], "logAll") != 0 && strcmp(categories[k], "logStatusError") != 0))
            return refuse(inst, "fmi2SetDebugLogging", "unknown log category %s", categories[k] ? categories[k] : "NULL");
    inst->g.life.logging = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)location;
    (void)visible;
    if (!functions || !functions->allocateMemory || !functions->freeMemory) return NULL;
    if (!name || !*name) name = "Spacecraft";
    Instance *c = functions->allocateMemory(1, sizeof(Instance));
    if (!c) return NULL;
    c->cb = *functions;
    c->g.life.say = say;
    c->g.life.logging = loggingOn;
    char *copy = functions->allocateMemory(strlen(name) + 1, 1);
    if (!copy) {
        functions->freeMemory(c);
        return NULL;
    }
    strcpy(copy, name);
    c->name = copy;
    if (type != fmi2CoSimulation) {
        lifecycle_refuse(&c->g.life, "fmi2Instantiate", "only co-simulation is supported");
    } else if (!guid || strcmp(guid, MODEL_GUID) != 0) {
        lifecycle_refuse(&c->g.life, "fmi2Instantiate", "GUID %s does not match %s", guid ? guid : "(null)", MODEL_GUID);
    } else if (!instance_register(c)) {
        lifecycle_refuse(&c->g.life, "fmi2Instantiate", "more than %d live instances", MAX_INSTANCES);
    } else {
        glue_start(&c->g);
        return c;
    }
    functions->freeMemory(copy);
    functions->freeMemory(c);
    return NULL;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!inst || !instance_forget(inst)) return;  /* NULL, or freed already: nothing to do */
    inst->cb.freeMemory((void *)inst->name);
    inst->cb.freeMemory(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    ASSERT_STATE(fmi2SetupExperiment);
    if (!isfinite(startTime)) return refuse(inst, "fmi2SetupExperiment", "startTime must be finite, got %g", startTime);
    inst->g.start_time = inst->g.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ASSERT_STATE(fmi2EnterInitializationMode);
    inst->g.life.phase = INIT_MODE;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    ASSERT_STATE(fmi2ExitInitializationMode);
    char why[256];
    if (glue_exit_initialization(&inst->g, why, sizeof(why))) return refuse(inst, "fmi2ExitInitializationMode", "%s", why);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ASSERT_STATE(fmi2Terminate);
    inst->g.life.phase = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    ASSERT_STATE(fmi2Reset);
    glue_start(&inst->g);
    return fmi2OK;
}

#define EACH(F, access) GLUE_EACH(nvr, F, access, fmi2OK)

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    ASSERT_STATE(fmi2GetReal);
    ASSERT_ARRAYS(fmi2GetReal, vr, value);
    EACH(fmi2GetReal, plant_get_real(&inst->g.model, vr[k], &value[k], why, sizeof(why)));
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    ASSERT_STATE(fmi2SetReal);
    ASSERT_ARRAYS(fmi2SetReal, vr, value);
    EACH(fmi2SetReal, plant_set_real(&inst->g.model, inst->g.life.phase == STEP_MODE, vr[k], value[k], why, sizeof(why)));
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    ASSERT_STATE(fmi2GetInteger);
    ASSERT_ARRAYS(fmi2GetInteger, vr, value);
    EACH(fmi2GetInteger, plant_get_seed(&inst->g.model, vr[k], &value[k], why, sizeof(why)));
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    ASSERT_STATE(fmi2SetInteger);
    ASSERT_ARRAYS(fmi2SetInteger, vr, value);
    EACH(fmi2SetInteger, plant_set_seed(&inst->g.model, vr[k], value[k], why, sizeof(why)));
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    ASSERT_STATE(fmi2GetBoolean);
    ASSERT_ARRAYS(fmi2GetBoolean, vr, value);
    for (size_t k = 0; k < nvr; k++) {
        bool b = false;
        char why[200];
        if (plant_get_boolean(&inst->g.model, vr[k], &b, why, sizeof(why))) return refuse(inst, "fmi2GetBoolean", "%s", why);
        value[k] = b;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    ASSERT_STATE(fmi2SetBoolean);
    ASSERT_ARRAYS(fmi2SetBoolean, vr, value);
    char name[48];
    if (nvr == 0) return fmi2OK;
    return refuse(inst, "fmi2SetBoolean", "%s cannot be set: the model has no Boolean inputs or parameters",
                  name_of(vr[0], name, sizeof(name)));
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    ASSERT_STATE(fmi2GetString);
    ASSERT_ARRAYS(fmi2GetString, vr, value);
    if (nvr == 0) return fmi2OK;
    return refuse(inst, "fmi2GetString", "the model has no String variables (value reference %u)", vr[0]);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    ASSERT_STATE(fmi2SetString);
    ASSERT_ARRAYS(fmi2SetString, vr, value);
    if (nvr == 0) return fmi2OK;
    return refuse(inst, "fmi2SetString", "the model has no String variables (value reference %u)", vr[0]);
}

static fmi2Status unsupported(fmi2Component c, const char *call) {
    Instance *inst = (Instance *)c;
    if (inst && instance_is_live(inst)) lifecycle_refuse(&inst->g.life, call, "not supported by this FMU");
    return fmi2Error;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return unsupported(c, "fmi2GetFMUstate");
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    (void)s;
    return unsupported(c, "fmi2SetFMUstate");
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)s;
    return unsupported(c, "fmi2FreeFMUstate");
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)s;
    (void)n;
    return unsupported(c, "fmi2SerializedFMUstateSize");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)s;
    (void)b;
    (void)n;
    return unsupported(c, "fmi2SerializeFMUstate");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    (void)b;
    (void)n;
    (void)s;
    return unsupported(c, "fmi2DeSerializeFMUstate");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) {
    (void)u;
    (void)nu;
    (void)z;
    (void)nz;
    (void)dv;
    (void)dz;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real H, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    ASSERT_STATE(fmi2DoStep);
    char why[256];
    if (glue_do_step(&inst->g, t, H, why, sizeof(why))) return refuse(inst, "fmi2DoStep", "%s", why);
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep"); }

static fmi2Status no_status(fmi2Component c, const char *call) {
    Instance *inst = (Instance *)c;
    if (inst && instance_is_live(inst)) lifecycle_refuse(&inst->g.life, call, "doStep never runs asynchronously");
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    (void)s;
    (void)v;
    return no_status(c, "fmi2GetStatus");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    ASSERT_STATE(fmi2GetStatus);
    if (s == fmi2LastSuccessfulTime && v) {
        *v = inst->g.time;
        return fmi2OK;
    }
    return no_status(c, "fmi2GetRealStatus");
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    (void)s;
    (void)v;
    return no_status(c, "fmi2GetIntegerStatus");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    (void)s;
    (void)v;
    return no_status(c, "fmi2GetBooleanStatus");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    (void)s;
    (void)v;
    return no_status(c, "fmi2GetStringStatus");
}
