/* The plant as an FMI 3.0 model (fmu_model.h) for the one FMI 3.0 glue: Spacecraft.fmu, co-simulation
 * without events, its variables those of model.h (glue.h checks them). */
#include <stdio.h>
#include <stdlib.h>

#include "fmu_model.h"
#include "glue.h"

struct FmuModel {
    Model model;
};

const bool FMU_EVENT_MODE = false;
const char FMU_KIND[] = "co-simulation, no events";

static bool initialized(Phase phase) { return !(phase & (INSTANTIATED | INIT_MODE)); }

FmuModel *fmu_new(const char *resource_path, char *why, int why_size) {
    (void)resource_path;
    FmuModel *m = calloc(1, sizeof(FmuModel));
    if (m) fmu_reset(m, why, why_size);
    return m;
}

void fmu_free(FmuModel *m) { free(m); }

const char *fmu_reset(FmuModel *m, char *why, int why_size) {
    (void)why;
    (void)why_size;
    model_set_defaults(&m->model);
    return NULL;
}

const char *fmu_initialize(FmuModel *m, double time, char *why, int why_size) {
    return plant_initialize(&m->model, time, why, why_size);
}

const char *fmu_step(FmuModel *m, double t, double H, bool *lost, bool *event, char *why, int why_size) {
    *event = false;
    return plant_step(&m->model, t, H, lost, why, why_size);
}

void fmu_variable_name(unsigned vr, char *out, int size) { model_variable_name(vr, out, size); }

const char *fmu_get_float64(const FmuModel *m, unsigned vr, double *value, char *why, int why_size) {
    return plant_get_real(&m->model, vr, value, why, why_size);
}

const char *fmu_set_float64(FmuModel *m, Phase phase, unsigned vr, double value, char *why, int why_size) {
    return plant_set_real(&m->model, initialized(phase), vr, value, why, why_size);
}

const char *fmu_get_int32(const FmuModel *m, unsigned vr, int *value, char *why, int why_size) {
    return plant_get_seed(&m->model, vr, value, why, why_size);
}

const char *fmu_set_int32(FmuModel *m, Phase phase, unsigned vr, int value, char *why, int why_size) {
    (void)phase;  /* the seed is set before initialization: the glue's mask says so */
    return plant_set_seed(&m->model, vr, value, why, why_size);
}

const char *fmu_get_boolean(const FmuModel *m, unsigned vr, bool *value, char *why, int why_size) {
    return plant_get_boolean(&m->model, vr, value, why, why_size);
}

/* No event mode: the glue never calls these (FMU_EVENT_MODE false); they say so if anything does. */
static const char *no_events(char *why, int why_size) {
    snprintf(why, (size_t)why_size, "this FMU has no event mode");
    return why;
}

const char *fmu_get_clock(FmuModel *m, unsigned vr, bool *value, char *why, int why_size) {
    (void)m, (void)vr, (void)value;
    return no_events(why, why_size);
}

const char *fmu_set_clock(FmuModel *m, unsigned vr, bool value, char *why, int why_size) {
    (void)m, (void)vr, (void)value;
    return no_events(why, why_size);
}

const char *fmu_get_binary(FmuModel *m, unsigned vr, const uint8_t **value, size_t *size, char *why, int why_size) {
    (void)m, (void)vr, (void)value, (void)size;
    return no_events(why, why_size);
}

const char *fmu_set_binary(FmuModel *m, unsigned vr, const uint8_t *value, size_t size, char *why, int why_size) {
    (void)m, (void)vr, (void)value, (void)size;
    return no_events(why, why_size);
}

const char *fmu_update_discrete_states(FmuModel *m, char *why, int why_size) {
    (void)m;
    return no_events(why, why_size);
}

void fmu_enter_step_mode(FmuModel *m) { (void)m; }
