/* A CAN node to the contract of the FMI-LS-BUS guide's demo node (the one fmu-manipulation-toolbox's
 * node-to-node example runs), written here as a model of the one FMI 3.0 glue (hil/fmi/fmi3.c): a CAN
 * Transmit of id 1 every 0.3 s, Tx_Clock active once per activation, and the frames it hears counted
 * (`received`). tests/test_container.py runs two of them in fmucontainer. */
#include <stdio.h>
#include <stdlib.h>

#include "fmu_model.h"
#include "lsbus.h"

enum { VR_RECEIVED = 1, VR_RX_DATA = 1001, VR_RX_CLOCK = 1002, VR_TX_DATA = 1003, VR_TX_CLOCK = 1004 };
#define INTERVAL 0.3

struct FmuModel {
    LsBusTx tx;
    LsBusReader reader;
    uint8_t rx[LSBUS_RX_CAPACITY];
    size_t rx_size;
    bool rx_clock, tx_clock;
    double next;  /* the next transmission */
    int received;
};

const bool FMU_EVENT_MODE = true;
const char FMU_KIND[] = "a test CAN node's: co-simulation, a bus terminal and a count";

static const char *none(char *why, int why_size, const char *what, unsigned vr) {
    snprintf(why, (size_t)why_size, "value reference %u is no %s of this FMU", vr, what);
    return why;
}

static void heard(void *receiver, uint32_t id, bool extended, bool remote, bool fd, const uint8_t *data,
                  size_t length) {
    (void)id, (void)extended, (void)remote, (void)fd, (void)data, (void)length;
    ((FmuModel *)receiver)->received++;
}

static void start(FmuModel *m) {
    lsbus_tx_start(&m->tx);
    m->reader = (LsBusReader){.receiver = m, .frame = heard};
    m->rx_size = 0;
    m->rx_clock = m->tx_clock = false;
    m->next = INTERVAL;
    m->received = 0;
}

FmuModel *fmu_new(const char *resource_path, char *why, int why_size) {
    (void)resource_path;
    FmuModel *m = calloc(1, sizeof(FmuModel));
    if (!m) snprintf(why, (size_t)why_size, "out of memory");
    else start(m);
    return m;
}

void fmu_free(FmuModel *m) { free(m); }

const char *fmu_reset(FmuModel *m, char *why, int why_size) {
    (void)why, (void)why_size;
    start(m);
    return NULL;
}

const char *fmu_initialize(FmuModel *m, double time, char *why, int why_size) {
    (void)why, (void)why_size;
    m->next = time + INTERVAL;
    return NULL;
}

const char *fmu_step(FmuModel *m, double t, double H, bool *lost, bool *event, char *why, int why_size) {
    (void)why, (void)why_size;
    static const uint8_t payload[4] = {1, 2, 3, 4};
    for (; m->next <= t + H + 1e-9; m->next += INTERVAL) lsbus_put_transmit(&m->tx, 1, payload, sizeof payload);
    *lost = false;
    *event = m->tx_clock = m->tx.queued_size > 0;
    return NULL;
}

void fmu_variable_name(unsigned vr, char *out, int size) {
    snprintf(out, (size_t)size, "%s", vr == VR_RECEIVED ? "received" : "a value reference of the terminal");
}

const char *fmu_get_float64(const FmuModel *m, unsigned vr, double *value, char *why, int why_size) {
    (void)m, (void)value;
    return none(why, why_size, "Float64", vr);
}

const char *fmu_set_float64(FmuModel *m, Phase phase, unsigned vr, double value, char *why, int why_size) {
    (void)m, (void)phase, (void)value;
    return none(why, why_size, "settable Float64", vr);
}

const char *fmu_get_int32(const FmuModel *m, unsigned vr, int *value, char *why, int why_size) {
    if (vr != VR_RECEIVED) return none(why, why_size, "Int32", vr);
    *value = m->received;
    return NULL;
}

const char *fmu_set_int32(FmuModel *m, Phase phase, unsigned vr, int value, char *why, int why_size) {
    (void)m, (void)phase, (void)value;
    return none(why, why_size, "settable Int32", vr);
}

const char *fmu_get_boolean(const FmuModel *m, unsigned vr, bool *value, char *why, int why_size) {
    (void)m, (void)value;
    return none(why, why_size, "Boolean", vr);
}

const char *fmu_get_clock(FmuModel *m, unsigned vr, bool *value, char *why, int why_size) {
    if (vr != VR_TX_CLOCK) return none(why, why_size, "output clock", vr);
    *value = m->tx_clock;
    m->tx_clock = false;  /* active once per activation, as the demo node's */
    return NULL;
}

const char *fmu_set_clock(FmuModel *m, unsigned vr, bool value, char *why, int why_size) {
    if (vr != VR_RX_CLOCK) return none(why, why_size, "input clock", vr);
    m->rx_clock = value;
    return NULL;
}

const char *fmu_get_binary(FmuModel *m, unsigned vr, const uint8_t **value, size_t *size, char *why, int why_size) {
    if (vr != VR_TX_DATA) return none(why, why_size, "Binary output", vr);
    lsbus_hand_out(&m->tx, value, size);
    return NULL;
}

const char *fmu_set_binary(FmuModel *m, unsigned vr, const uint8_t *value, size_t size, char *why, int why_size) {
    if (vr != VR_RX_DATA) return none(why, why_size, "Binary input", vr);
    if (size > sizeof m->rx) {
        snprintf(why, (size_t)why_size, "Rx_Data of %zu bytes, more than the %zu this node takes", size, sizeof m->rx);
        return why;
    }
    for (size_t k = 0; k < size; k++) m->rx[k] = value[k];
    m->rx_size = size;
    return NULL;
}

const char *fmu_update_discrete_states(FmuModel *m, char *why, int why_size) {
    (void)why, (void)why_size;
    if (m->rx_clock) lsbus_read(&m->reader, &m->tx, m->rx, m->rx_size);
    m->rx_clock = false;
    m->rx_size = 0;
    return NULL;
}

void fmu_enter_step_mode(FmuModel *m) { (void)m; }
