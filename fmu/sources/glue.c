/* The plant model as either FMI glue serves it (glue.h). */
#include "glue.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static const char *unknown(unsigned vr, char *why, int why_size) {
    snprintf(why, (size_t)why_size, "unknown value reference %u", vr);
    return why;
}

static bool is_input(unsigned vr) { return vr >= VR_V && vr < VR_DRIVER + 3; }
static bool is_parameter(unsigned vr) { return vr >= VR_BETA0_INIT && vr <= VR_ST_JITTER; }

const char *plant_get_real(const Model *m, unsigned vr, double *value, char *why, int why_size) {
    if (vr < 1 || vr >= VR_REAL_END) return unknown(vr, why, why_size);
    *value = m->real[vr];
    return NULL;
}

const char *plant_set_real(Model *m, bool initialized, unsigned vr, double value, char *why, int why_size) {
    char name[48];
    model_variable_name(vr, name, sizeof(name));
    if (!is_input(vr) && !(is_parameter(vr) && !initialized)) {
        snprintf(why, (size_t)why_size, "%s cannot be set %s", name,
                 is_parameter(vr) ? "after initialization" : "(not an input or parameter)");
        return why;
    }
    if (!isfinite(value)) {
        snprintf(why, (size_t)why_size, "%s must be finite, got %g", name, value);
        return why;
    }
    if (vr >= VR_DRIVER && vr < VR_DRIVER + 3 && !(value >= 0.0 && value <= 1.0)) {
        snprintf(why, (size_t)why_size, "%s must be within [0, 1] (a share of i_max), got %g", name, value);
        return why;
    }
    m->real[vr] = value;
    return NULL;
}

const char *plant_get_seed(const Model *m, unsigned vr, int *value, char *why, int why_size) {
    if (vr != VR_SEED) return unknown(vr, why, why_size);
    *value = m->seed;
    return NULL;
}

const char *plant_set_seed(Model *m, unsigned vr, int value, char *why, int why_size) {
    if (vr != VR_SEED) return unknown(vr, why, why_size);
    if (value < 0) {
        snprintf(why, (size_t)why_size, "seed must not be negative, got %d", value);
        return why;
    }
    m->seed = value;
    return NULL;
}

const char *plant_get_boolean(const Model *m, unsigned vr, bool *value, char *why, int why_size) {
    if (vr < VR_SATURATED || vr > VR_ST_VALID) return unknown(vr, why, why_size);
    *value = vr == VR_ST_VALID ? m->st_valid : m->saturated[vr - VR_SATURATED];
    return NULL;
}

const char *plant_initialize(Model *m, double time, char *why, int why_size) {
    char reason[200];
    const char *bad = model_initialize(m, time, reason, sizeof(reason));
    if (!bad) return NULL;
    snprintf(why, (size_t)why_size, "%s %s", bad, reason);
    return why;
}

const char *plant_step(Model *m, double t, double H, bool *lost, char *why, int why_size) {
    char reason[200];
    const char *bad = model_do_step(m, t, H, reason, sizeof(reason));
    if (!bad) return NULL;
    *lost = strcmp(bad, "communicationStepSize") != 0;
    snprintf(why, (size_t)why_size, "%s %s", bad, reason);
    return why;
}

void glue_start(Glue *g) {
    model_set_defaults(&g->model);
    g->time = g->start_time = 0.0;
    g->life.phase = INSTANTIATED;
}

const char *glue_exit_initialization(Glue *g, char *why, int why_size) {
    const char *bad = plant_initialize(&g->model, g->time, why, why_size);
    g->life.phase = bad ? FAILED : STEP_MODE;
    return bad;
}

const char *glue_do_step(Glue *g, double t, double H, char *why, int why_size) {
    if (!isfinite(t) || fabs(t - g->time) > 1e-9 * fmax(1.0, fabs(g->time))) {
        snprintf(why, (size_t)why_size, "currentCommunicationPoint %.17g is not the expected %.17g", t, g->time);
        return why;
    }
    bool lost = false;
    const char *bad = plant_step(&g->model, t, H, &lost, why, why_size);
    if (lost) g->life.phase = FAILED;  /* the state is lost */
    if (!bad) g->time = t + H;
    return bad;
}
