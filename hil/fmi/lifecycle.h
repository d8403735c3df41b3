/* What every FMU glue here shares, FMI 2.0 and 3.0, the plant's and the flight computer's: the states of
 * the call sequence (one mask of them per function, as in the standard's state machines), refusals said
 * to the importer's logger, and the live-instance table, so that a call on a freed (or never made)
 * instance is refused, not followed. Each glue's instance begins with a Lifecycle. */
#ifndef SPACECRAFT_LIFECYCLE_H
#define SPACECRAFT_LIFECYCLE_H

#include <stdbool.h>

#define MAX_INSTANCES 256

typedef enum { INSTANTIATED = 1, INIT_MODE = 2, STEP_MODE = 4, TERMINATED = 8, FAILED = 16, EVENT_MODE = 32 } Phase;
#define ANY (INSTANTIATED | INIT_MODE | STEP_MODE | TERMINATED | FAILED | EVENT_MODE)

/* `say` hands a refusal to the importer's logger, however the glue's FMI version calls it. */
typedef struct Lifecycle Lifecycle;
struct Lifecycle {
    Phase phase;
    bool logging;
    void (*say)(Lifecycle *life, const char *message);
};

/* "call: why" to the importer's logger. */
void lifecycle_refuse(Lifecycle *life, const char *call, const char *fmt, ...);
/* Is `call` legal for this instance (its first member a Lifecycle) in its state? Not live: false, nothing
 * said (there is nobody to say it to); live but in another state: refused, and the instance left failed. */
bool lifecycle_allowed(void *instance, const char *call, int phases);

bool instance_register(void *instance);  /* false when MAX_INSTANCES are live */
bool instance_forget(void *instance);    /* false when it was not live (freed already) */
bool instance_is_live(const void *instance);

#endif
