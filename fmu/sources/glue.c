/* The shared part of the FMI glues (glue.h). A spin lock guards the live-instance table: instances may
 * live in several threads. */
#include "glue.h"

#include <math.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

static void *live[MAX_INSTANCES];
static atomic_flag table_lock = ATOMIC_FLAG_INIT;

static void lock_table(void) {
    while (atomic_flag_test_and_set_explicit(&table_lock, memory_order_acquire)) {
    }
}
static void unlock_table(void) { atomic_flag_clear_explicit(&table_lock, memory_order_release); }

/* Puts `to` in the first slot holding `from`; true if there was one. */
static bool swap(const void *from, void *to) {
    bool done = false;
    lock_table();
    for (int k = 0; k < MAX_INSTANCES && !done; k++)
        if (live[k] == from) {
            live[k] = to;
            done = true;
        }
    unlock_table();
    return done;
}

bool instance_register(void *instance) { return swap(NULL, instance); }

bool instance_forget(void *instance) { return swap(instance, NULL); }

bool instance_is_live(const void *instance) {
    bool found = false;
    lock_table();
    for (int k = 0; k < MAX_INSTANCES && !found; k++) found = live[k] == instance;
    unlock_table();
    return found;
}

void glue_refuse(Glue *g, const char *call, const char *fmt, ...) {
    char why[400], line[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(why, sizeof(why), fmt, ap);
    va_end(ap);
    snprintf(line, sizeof(line), "%s: %s", call, why);
    if (g->say) g->say(g, line);
}

bool glue_allowed(void *instance, const char *call, int phases) {
    if (!instance || !instance_is_live(instance)) return false;
    Glue *g = instance;
    if (g->phase & phases) return true;
    glue_refuse(g, call, "illegal call sequence (not allowed in the current state)");
    g->phase = FAILED;
    return false;
}

void glue_start(Glue *g) {
    model_set_defaults(&g->model);
    g->time = g->start_time = 0.0;
    g->phase = INSTANTIATED;
}

const char *glue_exit_initialization(Glue *g, char *why, int why_size) {
    char reason[200];
    const char *bad = model_initialize(&g->model, g->time, reason, sizeof(reason));
    if (bad) {
        g->phase = FAILED;
        snprintf(why, (size_t)why_size, "%s %s", bad, reason);
        return why;
    }
    g->phase = STEP_MODE;
    return NULL;
}

bool glue_at(const Glue *g, double t) { return isfinite(t) && fabs(t - g->time) <= 1e-9 * fmax(1.0, fabs(g->time)); }

const char *glue_do_step(Glue *g, double t, double H, char *why, int why_size) {
    if (!glue_at(g, t)) {
        snprintf(why, (size_t)why_size, "currentCommunicationPoint %.17g is not the expected %.17g", t, g->time);
        return why;
    }
    char reason[200];
    const char *bad = model_do_step(&g->model, t, H, reason, sizeof(reason));
    if (bad) {
        if (strcmp(bad, "communicationStepSize") != 0) g->phase = FAILED;  /* the state is lost */
        snprintf(why, (size_t)why_size, "%s %s", bad, reason);
        return why;
    }
    g->time = t + H;
    return NULL;
}

static const char *unknown(unsigned vr, char *why, int why_size) {
    snprintf(why, (size_t)why_size, "unknown value reference %u", vr);
    return why;
}

static bool is_input(unsigned vr) { return vr >= VR_V && vr < VR_T_EXT + 3; }
static bool is_parameter(unsigned vr) { return vr >= VR_BETA0_INIT && vr <= VR_H_STEP; }

const char *glue_get_real(const Glue *g, unsigned vr, double *value, char *why, int why_size) {
    if (vr < 1 || vr >= VR_REAL_END) return unknown(vr, why, why_size);
    *value = g->model.real[vr];
    return NULL;
}

const char *glue_set_real(Glue *g, unsigned vr, double value, char *why, int why_size) {
    char name[48];
    model_variable_name(vr, name, sizeof(name));
    if (!is_input(vr) && !(is_parameter(vr) && g->phase != STEP_MODE)) {
        snprintf(why, (size_t)why_size, "%s cannot be set %s", name,
                 is_parameter(vr) ? "after initialization" : "(not an input or parameter)");
        return why;
    }
    if (!isfinite(value)) {
        snprintf(why, (size_t)why_size, "%s must be finite, got %g", name, value);
        return why;
    }
    g->model.real[vr] = value;
    return NULL;
}

const char *glue_get_seed(const Glue *g, unsigned vr, int *value, char *why, int why_size) {
    if (vr != VR_SEED) return unknown(vr, why, why_size);
    *value = g->model.seed;
    return NULL;
}

const char *glue_set_seed(Glue *g, unsigned vr, int value, char *why, int why_size) {
    if (vr != VR_SEED) return unknown(vr, why, why_size);
    if (value < 0) {
        snprintf(why, (size_t)why_size, "seed must not be negative, got %d", value);
        return why;
    }
    g->model.seed = value;
    return NULL;
}

const char *glue_get_boolean(const Glue *g, unsigned vr, bool *value, char *why, int why_size) {
    if (vr < VR_SATURATED || vr > VR_ST_VALID) return unknown(vr, why, why_size);
    *value = vr == VR_ST_VALID ? g->model.st_valid : g->model.saturated[vr - VR_SATURATED];
    return NULL;
}
