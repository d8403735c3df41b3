/* What a model supplies to the one FMI 3.0 co-simulation glue (fmi3.c), which knows no model: its state
 * (FmuModel, its own), made and freed, initialized and stepped; its variables by type and value reference
 * (the glue keeps `time`, value reference 0); with event mode, its clocks and binaries and what happens
 * in event mode. A function that can fail returns NULL, or says what is wrong in `why`. */
#ifndef SPACECRAFT_FMU_MODEL_H
#define SPACECRAFT_FMU_MODEL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "lifecycle.h"

typedef struct FmuModel FmuModel;

extern const bool FMU_EVENT_MODE;  /* hasEventMode: clocks, binaries, event mode after initialization */
extern const char FMU_KIND[];      /* what the FMU is, for the calls it refuses ("co-simulation, no events") */

FmuModel *fmu_new(const char *resource_path, char *why, int why_size);  /* NULL: why */
void fmu_free(FmuModel *m);
const char *fmu_reset(FmuModel *m, char *why, int why_size);
/* Leaving initialization mode at `time`. */
const char *fmu_initialize(FmuModel *m, double time, char *why, int why_size);
/* One communication step of H from t; `lost`: the state is lost (the instance fails); `event`: event
 * handling is needed after it. */
const char *fmu_step(FmuModel *m, double t, double H, bool *lost, bool *event, char *why, int why_size);
void fmu_variable_name(unsigned vr, char *out, int size);

/* `phase`: the instance's (a parameter is set before initialization ends). */
const char *fmu_get_float64(const FmuModel *m, unsigned vr, double *value, char *why, int why_size);
const char *fmu_set_float64(FmuModel *m, Phase phase, unsigned vr, double value, char *why, int why_size);
const char *fmu_get_int32(const FmuModel *m, unsigned vr, int *value, char *why, int why_size);
const char *fmu_set_int32(FmuModel *m, Phase phase, unsigned vr, int value, char *why, int why_size);
const char *fmu_get_boolean(const FmuModel *m, unsigned vr, bool *value, char *why, int why_size);

/* Event mode (FMU_EVENT_MODE only): the bus terminal's clocks and binaries, the discrete-state update,
 * and the return to step mode. A binary handed out stays valid until the next call into the model. */
const char *fmu_get_clock(FmuModel *m, unsigned vr, bool *value, char *why, int why_size);
const char *fmu_set_clock(FmuModel *m, unsigned vr, bool value, char *why, int why_size);
const char *fmu_get_binary(FmuModel *m, unsigned vr, const uint8_t **value, size_t *size, char *why, int why_size);
const char *fmu_set_binary(FmuModel *m, unsigned vr, const uint8_t *value, size_t size, char *why, int why_size);
const char *fmu_update_discrete_states(FmuModel *m, char *why, int why_size);
void fmu_enter_step_mode(FmuModel *m);

#endif
