/* What the FMI 2.0 and FMI 3.0 glues share, without FMI types: the instances that are live, the call
 * sequence's states, and variable access with its checks. Each glue keeps its own types, masks and
 * logging; a function here that can fail returns NULL, or says what is wrong in `why`. */
#ifndef SPACECRAFT_GLUE_H
#define SPACECRAFT_GLUE_H

#include <stdbool.h>

#include "model.h"

#define MAX_INSTANCES 256

typedef enum { INSTANTIATED = 1, INIT_MODE = 2, STEP_MODE = 4, TERMINATED = 8, FAILED = 16, EVENT_MODE = 32 } Phase;
#define ANY (INSTANTIATED | INIT_MODE | STEP_MODE | TERMINATED | FAILED | EVENT_MODE)

/* The state of an instance either glue keeps beside its own callbacks: the first member of each glue's
 * instance, so that a live instance's pointer is its Glue's. `say` hands a refusal to the importer's
 * logger, however that glue's FMI version calls it. */
typedef struct Glue Glue;
struct Glue {
    Model model;
    Phase phase;
    double time;
    double start_time;
    bool logging;
    void (*say)(Glue *g, const char *message);
};

/* "call: why" to the importer's logger. */
void glue_refuse(Glue *g, const char *call, const char *fmt, ...);
/* Is `call` legal for this instance in its state? Not live: false, nothing said (there is nobody to
 * say it to); live but in another state: refused, and the instance is left failed. */
bool glue_allowed(void *instance, const char *call, int phases);

/* The live-instance table: a call on a freed (or never made) instance is refused, not followed. */
bool instance_register(void *instance);  /* false when MAX_INSTANCES are live */
bool instance_forget(void *instance);    /* false when it was not live (freed already) */
bool instance_is_live(const void *instance);

void glue_start(Glue *g);  /* instantiated: defaults, time 0 */
const char *glue_exit_initialization(Glue *g, char *why, int why_size);
/* Is t where the last communication step ended? */
bool glue_at(const Glue *g, double t);
/* One communication step from t (which must be where the last one ended). */
const char *glue_do_step(Glue *g, double t, double H, char *why, int why_size);

/* Variable access by value reference (model.h); `time` is the glue's own business. */
const char *glue_get_real(const Glue *g, unsigned vr, double *value, char *why, int why_size);
const char *glue_set_real(Glue *g, unsigned vr, double value, char *why, int why_size);
const char *glue_get_seed(const Glue *g, unsigned vr, int *value, char *why, int why_size);
const char *glue_set_seed(Glue *g, unsigned vr, int value, char *why, int why_size);
const char *glue_get_boolean(const Glue *g, unsigned vr, bool *value, char *why, int why_size);

/* In a glue's getter or setter: `access` (a glue_* call of value reference k, with a `why` buffer) for each
 * of the n value references; the first refusal ends the call, through the glue's own refuse(). */
#define GLUE_EACH(n, F, access, ok) \
    for (size_t k = 0; k < (n); k++) { \
        char why[200]; \
        const char *bad = (access); \
        if (bad) return refuse(inst, #F, "%s", bad); \
    } \
    return ok

#endif
