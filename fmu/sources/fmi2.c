/* FMI 2.0 co-simulation glue around model.c: call order, argument checks and
 * logging live here; physics does not. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model.h"

#define GUID "{5b7c1e2a-8f4d-4c39-9a61-3d2f0e7b1c55}"

typedef enum { INSTANTIATED = 1, INIT_MODE = 2, STEP_MODE = 4, TERMINATED = 8, FAILED = 16 } Phase;

typedef struct {
    Model model;
    Phase phase;
    double time;
    double start_time;
    bool logging;
    fmi2String name;
    fmi2CallbackFunctions cb;
} Instance;

static void log_message(Instance *c, fmi2Status status, const char *category, const char *fmt, ...) {
    if (!c->cb.logger || (!c->logging && status == fmi2OK)) return;
    char buf[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof(buf), fmt, ap);
    va_end(ap);
    c->cb.logger(c->cb.componentEnvironment, c->name, status, category, "%s", buf);
}

/* Is `call` legal in the instance's current phase? */
static bool allowed(Instance *c, const char *call, int phases) {
    if (!c) return false;
    if (c->phase & phases) return true;
    log_message(c, fmi2Error, "logStatusError", "%s: illegal call sequence (not allowed in the current state)", call);
    c->phase = FAILED;
    return false;
}

/* Variable names, for messages that name the offending variable. */
static void variable_name(fmi2ValueReference vr, char *out, size_t n) {
    static const struct { unsigned first, count; const char *name; } groups[] = {
        {VR_V, 3, "V"}, {VR_T_EXT, 3, "T_ext"}, {VR_BETA0_INIT, 1, "beta0_init"}, {VR_BETA_INIT, 3, "beta_init"},
        {VR_OMEGA_INIT, 3, "omega_init"}, {VR_WHEEL_INIT, 3, "Omega_init"}, {VR_IA, 3, "IA"}, {VR_K_M, 1, "k_m"},
        {VR_R, 1, "R"}, {VR_I_MAX, 1, "i_max"}, {VR_V_BUS, 1, "V_bus"}, {VR_FRICTION_C, 1, "friction_coulomb"},
        {VR_FRICTION_V, 1, "friction_viscous"}, {VR_FRICTION_W, 1, "friction_speed"},
        {VR_WHEEL_MAX, 1, "Omega_max"}, {VR_GYRO_ND, 1, "gyro_noise_density"}, {VR_GYRO_BIAS, 3, "gyro_bias"},
        {VR_GYRO_RW, 1, "gyro_bias_random_walk"}, {VR_GYRO_Q, 1, "gyro_quantum"},
        {VR_TACH_Q, 1, "tach_resolution"}, {VR_ST_NOISE, 1, "st_noise"}, {VR_ST_RATE, 1, "st_rate"},
        {VR_H_STEP, 1, "h_step"}};
    if (vr >= VR_I0 && vr < VR_I0 + 9) {
        snprintf(out, n, "I0[%u,%u]", (vr - VR_I0) / 3 + 1, (vr - VR_I0) % 3 + 1);
        return;
    }
    for (size_t k = 0; k < sizeof(groups) / sizeof(groups[0]); k++)
        if (vr >= groups[k].first && vr < groups[k].first + groups[k].count) {
            if (groups[k].count == 1) snprintf(out, n, "%s", groups[k].name);
            else snprintf(out, n, "%s[%u]", groups[k].name, vr - groups[k].first + 1);
            return;
        }
    snprintf(out, n, "value reference %u", vr);
}

static bool is_input(fmi2ValueReference vr) { return vr >= VR_V && vr < VR_T_EXT + 3; }
static bool is_parameter(fmi2ValueReference vr) { return vr >= VR_BETA0_INIT && vr <= VR_H_STEP; }

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String categories[]) {
    (void)n;
    (void)categories;
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2SetDebugLogging", INSTANTIATED | INIT_MODE | STEP_MODE | TERMINATED | FAILED)) return fmi2Error;
    inst->logging = loggingOn;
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
    c->logging = loggingOn;
    char *copy = functions->allocateMemory(strlen(name) + 1, 1);
    if (!copy) {
        functions->freeMemory(c);
        return NULL;
    }
    strcpy(copy, name);
    c->name = copy;
    if (type != fmi2CoSimulation) {
        log_message(c, fmi2Error, "logStatusError", "fmi2Instantiate: only co-simulation is supported");
    } else if (!guid || strcmp(guid, GUID) != 0) {
        log_message(c, fmi2Error, "logStatusError", "fmi2Instantiate: GUID %s does not match %s", guid ? guid : "(null)", GUID);
    } else {
        model_set_defaults(&c->model);
        c->phase = INSTANTIATED;
        return c;
    }
    functions->freeMemory(copy);
    functions->freeMemory(c);
    return NULL;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!inst) return;
    inst->cb.freeMemory((void *)inst->name);
    inst->cb.freeMemory(inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2SetupExperiment", INSTANTIATED)) return fmi2Error;
    if (!isfinite(startTime)) {
        log_message(inst, fmi2Error, "logStatusError", "fmi2SetupExperiment: startTime must be finite");
        return fmi2Error;
    }
    inst->start_time = inst->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2EnterInitializationMode", INSTANTIATED)) return fmi2Error;
    inst->phase = INIT_MODE;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2ExitInitializationMode", INIT_MODE)) return fmi2Error;
    char why[256];
    const char *bad = model_initialize(&inst->model, inst->time, why, sizeof(why));
    if (bad) {
        log_message(inst, fmi2Error, "logStatusError", "fmi2ExitInitializationMode: %s %s", bad, why);
        inst->phase = FAILED;
        return fmi2Error;
    }
    inst->phase = STEP_MODE;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2Terminate", STEP_MODE | INIT_MODE)) return fmi2Error;
    inst->phase = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2Reset", INSTANTIATED | INIT_MODE | STEP_MODE | TERMINATED | FAILED)) return fmi2Error;
    model_set_defaults(&inst->model);
    inst->time = inst->start_time = 0.0;
    inst->phase = INSTANTIATED;
    return fmi2OK;
}

#define ANY_PHASE (INSTANTIATED | INIT_MODE | STEP_MODE | TERMINATED | FAILED)

static bool valid_vr(Instance *inst, const char *call, fmi2ValueReference vr, unsigned first, unsigned end) {
    if (vr >= first && vr < end) return true;
    log_message(inst, fmi2Error, "logStatusError", "%s: unknown value reference %u", call, vr);
    return false;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2GetReal", ANY_PHASE)) return fmi2Error;
    if (nvr > 0 && (!vr || !value)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) {
        if (!valid_vr(inst, "fmi2GetReal", vr[k], 1, VR_REAL_END)) return fmi2Error;
        value[k] = inst->model.real[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2SetReal", INSTANTIATED | INIT_MODE | STEP_MODE)) return fmi2Error;
    if (nvr > 0 && (!vr || !value)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) {
        char name[48];
        variable_name(vr[k], name, sizeof(name));
        if (!is_input(vr[k]) && !(is_parameter(vr[k]) && inst->phase != STEP_MODE)) {
            log_message(inst, fmi2Error, "logStatusError", "fmi2SetReal: %s cannot be set %s", name,
                        is_parameter(vr[k]) ? "after initialization" : "(not an input or parameter)");
            return fmi2Error;
        }
        if (!isfinite(value[k])) {
            log_message(inst, fmi2Error, "logStatusError", "fmi2SetReal: %s must be finite, got %g", name, value[k]);
            return fmi2Error;
        }
        inst->model.real[vr[k]] = value[k];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2GetInteger", ANY_PHASE)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) {
        if (!valid_vr(inst, "fmi2GetInteger", vr[k], VR_SEED, VR_SEED + 1)) return fmi2Error;
        value[k] = inst->model.seed;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2SetInteger", INSTANTIATED | INIT_MODE)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) {
        if (!valid_vr(inst, "fmi2SetInteger", vr[k], VR_SEED, VR_SEED + 1)) return fmi2Error;
        inst->model.seed = value[k];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2GetBoolean", ANY_PHASE)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) {
        if (!valid_vr(inst, "fmi2GetBoolean", vr[k], VR_SATURATED, VR_ST_VALID + 1)) return fmi2Error;
        value[k] = vr[k] == VR_ST_VALID ? inst->model.st_valid : inst->model.saturated[vr[k] - VR_SATURATED];
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2SetBoolean", ANY_PHASE)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    log_message(inst, fmi2Error, "logStatusError", "fmi2SetBoolean: the model has no Boolean inputs or parameters");
    return fmi2Error;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)vr;
    (void)value;
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2GetString", ANY_PHASE)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    log_message(inst, fmi2Error, "logStatusError", "fmi2GetString: the model has no String variables");
    return fmi2Error;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    (void)vr;
    (void)value;
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2SetString", ANY_PHASE)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    log_message(inst, fmi2Error, "logStatusError", "fmi2SetString: the model has no String variables");
    return fmi2Error;
}

static fmi2Status unsupported(fmi2Component c, const char *call) {
    Instance *inst = (Instance *)c;
    if (inst) log_message(inst, fmi2Error, "logStatusError", "%s is not supported by this FMU", call);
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

/* Fixed-step RK4 up to the next communication point: n equal sub-steps no
 * longer than h_step, time recomputed from the sub-step count. */
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real H, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2DoStep", STEP_MODE)) return fmi2Error;
    if (!(H > 0) || !isfinite(H)) {
        log_message(inst, fmi2Error, "logStatusError", "fmi2DoStep: communicationStepSize must be positive, got %g", H);
        return fmi2Error;
    }
    if (!isfinite(t) || fabs(t - inst->time) > 1e-9 * fmax(1.0, fabs(inst->time))) {
        log_message(inst, fmi2Error, "logStatusError",
                    "fmi2DoStep: currentCommunicationPoint %.17g is not the expected %.17g", t, inst->time);
        return fmi2Error;
    }
    Model *m = &inst->model;
    long n = (long)ceil(H / m->real[VR_H_STEP] - 1e-9);
    double h = H / (double)n;
    for (int i = 0; i < 3; i++) m->saturated[i] = false;
    for (long k = 0; k < n; k++) model_rk4_step(m, h);
    inst->time = t + H;
    model_update_outputs(m);
    sensors_sample(m, inst->time, H);
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep"); }

static fmi2Status no_status(fmi2Component c, const char *call) {
    Instance *inst = (Instance *)c;
    if (inst) log_message(inst, fmi2Error, "logStatusError", "%s: doStep never runs asynchronously", call);
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    (void)s;
    (void)v;
    return no_status(c, "fmi2GetStatus");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    Instance *inst = (Instance *)c;
    if (inst && s == fmi2LastSuccessfulTime) {
        *v = inst->time;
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
