/* The plant behind its own CAN node as an FMI 3.0 model (fmu_model.h) for the one FMI 3.0 glue:
 * SpacecraftCAN.fmu, an FMI-LS-BUS network FMU. Each control cycle is one event mode (the sensor frames
 * and SYNC wait on Tx_Clock, the bus's operations come in on Rx_Data with Rx_Clock, read in the discrete-
 * state update) and one step of exactly the control period (the wheel driver latches as event mode ends).
 * The node's parameters are its own variables; the wheel voltages are the node's, not inputs. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "can_node.h"
#include "fmu_model.h"
#include "glue.h"

struct FmuModel {
    Model model;
    CanNode node;
    bool rx_clock;                  /* Rx_Clock set active in this event mode */
    uint8_t rx[LSBUS_RX_CAPACITY];  /* the Rx_Data binary last set */
    size_t rx_size;
};

const bool FMU_EVENT_MODE = true;
const char FMU_KIND[] = "co-simulation with a bus terminal";

static bool initialized(Phase phase) { return !(phase & (INSTANTIATED | INIT_MODE)); }

/* A parameter of the node: settable before initialization ends, checked when it does. */
static const char *node_parameter(Phase phase, const char *name, char *why, int why_size) {
    if (!initialized(phase)) return NULL;
    snprintf(why, (size_t)why_size, "%s cannot be set after initialization", name);
    return why;
}

static const char *not_terminal(unsigned vr, const char *what, char *why, int why_size) {
    char name[48];
    fmu_variable_name(vr, name, sizeof(name));
    snprintf(why, (size_t)why_size, "%s is not %s", name, what);
    return why;
}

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
    node_start(&m->node);
    m->rx_clock = false;
    m->rx_size = 0;
    return NULL;
}

const char *fmu_initialize(FmuModel *m, double time, char *why, int why_size) {
    char reason[200];
    const char *bad = node_initialize(&m->node, reason, sizeof(reason));
    if (bad) {
        snprintf(why, (size_t)why_size, "%s %s", bad, reason);
        return why;
    }
    if (plant_initialize(&m->model, time, why, why_size)) return why;
    node_send_sensors(&m->node, &m->model);  /* the first cycle's sensor frames, waiting on Tx_Clock */
    return NULL;
}

const char *fmu_step(FmuModel *m, double t, double H, bool *lost, bool *event, char *why, int why_size) {
    if (fabs(H - m->node.period) > 1e-9 * m->node.period) {
        snprintf(why, (size_t)why_size, "communicationStepSize %.17g is not the control period %.17g: a step of "
                 "the network FMU is one control cycle", H, m->node.period);
        return why;
    }
    if (plant_step(&m->model, t, H, lost, why, why_size)) return why;
    node_send_sensors(&m->node, &m->model);  /* the next cycle's sensor frames and SYNC, behind RIG_STATUS */
    *event = m->node.tx.queued_size > 0;
    return NULL;
}

void fmu_variable_name(unsigned vr, char *out, int size) {
    if (vr == VR_CONTROL_PERIOD || vr == VR_WATCHDOG_CYCLES)
        snprintf(out, (size_t)size, vr == VR_CONTROL_PERIOD ? "control_period" : "watchdog_cycles");
    else
        model_variable_name(vr, out, size);
}

const char *fmu_get_float64(const FmuModel *m, unsigned vr, double *value, char *why, int why_size) {
    if (vr != VR_CONTROL_PERIOD) return plant_get_real(&m->model, vr, value, why, why_size);
    *value = m->node.period;
    return NULL;
}

const char *fmu_set_float64(FmuModel *m, Phase phase, unsigned vr, double value, char *why, int why_size) {
    if (vr == VR_CONTROL_PERIOD) {
        const char *bad = node_parameter(phase, "control_period", why, why_size);
        if (!bad) m->node.period = value;
        return bad;
    }
    if (vr >= VR_V && vr < VR_V + 3) {
        snprintf(why, (size_t)why_size, "V[%u] is not an input of the network FMU: the wheel driver sets it from "
                                        "WHEEL_CMD frames", vr - VR_V + 1);
        return why;
    }
    return plant_set_real(&m->model, initialized(phase), vr, value, why, why_size);
}

const char *fmu_get_int32(const FmuModel *m, unsigned vr, int *value, char *why, int why_size) {
    if (vr != VR_WATCHDOG_CYCLES) return plant_get_seed(&m->model, vr, value, why, why_size);
    *value = m->node.watchdog_cycles;
    return NULL;
}

const char *fmu_set_int32(FmuModel *m, Phase phase, unsigned vr, int value, char *why, int why_size) {
    if (vr != VR_WATCHDOG_CYCLES) return plant_set_seed(&m->model, vr, value, why, why_size);
    const char *bad = node_parameter(phase, "watchdog_cycles", why, why_size);
    if (!bad) m->node.watchdog_cycles = value;
    return bad;
}

const char *fmu_get_boolean(const FmuModel *m, unsigned vr, bool *value, char *why, int why_size) {
    return plant_get_boolean(&m->model, vr, value, why, why_size);
}

/* The bus terminal: Tx_Clock ticks while operations wait, Tx_Data hands them out; Rx_Data and Rx_Clock
 * take the bus's operations. */
const char *fmu_get_clock(FmuModel *m, unsigned vr, bool *value, char *why, int why_size) {
    if (vr != VR_TX_CLOCK) return not_terminal(vr, "Tx_Clock", why, why_size);
    *value = m->node.tx.queued_size > 0;
    return NULL;
}

const char *fmu_set_clock(FmuModel *m, unsigned vr, bool value, char *why, int why_size) {
    if (vr != VR_RX_CLOCK) return not_terminal(vr, "Rx_Clock", why, why_size);
    m->rx_clock = value;
    return NULL;
}

const char *fmu_get_binary(FmuModel *m, unsigned vr, const uint8_t **value, size_t *size, char *why, int why_size) {
    if (vr != VR_TX_DATA) return not_terminal(vr, "Tx_Data", why, why_size);
    lsbus_hand_out(&m->node.tx, value, size);
    return NULL;
}

const char *fmu_set_binary(FmuModel *m, unsigned vr, const uint8_t *value, size_t size, char *why, int why_size) {
    if (vr != VR_RX_DATA) return not_terminal(vr, "Rx_Data", why, why_size);
    if (size > LSBUS_RX_CAPACITY) {
        snprintf(why, (size_t)why_size, "Rx_Data of %zu bytes: at most %u are taken", size, LSBUS_RX_CAPACITY);
        return why;
    }
    if (size > 0) memcpy(m->rx, value, size);
    m->rx_size = size;
    return NULL;
}

/* Rx_Data read when Rx_Clock ticked: frames checked and taken, a malformed operation answered with a Format
 * Error (Tx_Clock then ticks). */
const char *fmu_update_discrete_states(FmuModel *m, char *why, int why_size) {
    (void)why;
    (void)why_size;
    if (m->rx_clock) node_receive(&m->node, m->rx, m->rx_size);
    m->rx_clock = false;
    m->rx_size = 0;
    return NULL;
}

void fmu_enter_step_mode(FmuModel *m) {
    m->rx_clock = false;
    node_apply(&m->node, &m->model);  /* the cycle's event mode is over: the wheel driver latches */
}
