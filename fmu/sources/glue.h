/* The plant model (model.h) as either FMI glue serves it, without FMI types: its variables with their
 * checks, its initialization and its step, each saying what is wrong in `why` (NULL when all is well);
 * and the state the FMI 2.0 glue keeps beside them. The call sequence and the live-instance table are
 * every glue's (lifecycle.h). */
#ifndef SPACECRAFT_GLUE_H
#define SPACECRAFT_GLUE_H

#include <stdbool.h>

#include "lifecycle.h"
#include "model.h"

/* The plant's variables by value reference (model.h); `initialized`: a parameter can no longer be set. */
const char *plant_get_real(const Model *m, unsigned vr, double *value, char *why, int why_size);
const char *plant_set_real(Model *m, bool initialized, unsigned vr, double value, char *why, int why_size);
const char *plant_get_seed(const Model *m, unsigned vr, int *value, char *why, int why_size);
const char *plant_set_seed(Model *m, unsigned vr, int value, char *why, int why_size);
const char *plant_get_boolean(const Model *m, unsigned vr, bool *value, char *why, int why_size);
const char *plant_initialize(Model *m, double time, char *why, int why_size);
/* One step of H from t; `lost`: the state is lost (anything but a step size it refused). */
const char *plant_step(Model *m, double t, double H, bool *lost, char *why, int why_size);

/* The FMI 2.0 glue's instance state: its Lifecycle first, so that a live instance's pointer is its own. */
typedef struct Glue Glue;
struct Glue {
    Lifecycle life;
    Model model;
    double time;
    double start_time;
};

void glue_start(Glue *g);  /* instantiated: defaults, time 0 */
const char *glue_exit_initialization(Glue *g, char *why, int why_size);
/* One communication step from t (which must be where the last one ended). */
const char *glue_do_step(Glue *g, double t, double H, char *why, int why_size);

/* In a glue's getter or setter: `access` (a call of value reference k, with a `why` buffer) for each of
 * the n value references; the first refusal ends the call, through the glue's own refuse(). */
#define GLUE_EACH(n, F, access, ok) \
    for (size_t k = 0; k < (n); k++) { \
        char why[200]; \
        const char *bad = (access); \
        if (bad) return refuse(inst, #F, "%s", bad); \
    } \
    return ok

#endif
