/* The plant's own CAN node, for the network FMU: what hil/plant/rig.py does around the plain FMU, in C.
 * Each control cycle (one event mode, then one step) it sends the sensor burst and SYNC, takes the
 * WHEEL_CMD answering that SYNC (every frame checked as hil.icd.codec checks it), and when the event mode
 * ends the wheel driver latches it for the step, or counts a missed command and after `watchdog_cycles`
 * of them holds the wheels at zero volts until a valid command comes again; then RIG_STATUS, sent ahead
 * of the next cycle's sensor frames. */
#ifndef SPACECRAFT_CAN_NODE_H
#define SPACECRAFT_CAN_NODE_H

#include <stdbool.h>
#include <stdint.h>

#include "canframe.h"
#include "lsbus.h"
#include "model.h"

/* The network FMU's own variables (modelDescription.xml of SpacecraftCAN). */
enum {
    VR_CONTROL_PERIOD = 400,   /* Float64 parameter, s */
    VR_WATCHDOG_CYCLES = 401,  /* Int32 parameter */
    VR_RX_DATA = 1001,
    VR_RX_CLOCK = 1002,
    VR_TX_DATA = 1003,
    VR_TX_CLOCK = 1004
};

typedef enum { DRIVER_RUNNING = 0, DRIVER_WATCHDOG = 1 } DriverState;

typedef struct {
    FrameCodec codec;
    LsBusTx tx;
    LsBusReader reader;
    double period;           /* s: one control cycle, one communication step */
    int watchdog_cycles;
    uint32_t cycle;          /* the cycle whose SYNC went out last */
    bool commanded;          /* a valid WHEEL_CMD answered that SYNC */
    double command[3];       /* V */
    int missed;              /* cycles since the last valid command */
    DriverState state;
    unsigned long rejected;  /* frames refused, as RIG_STATUS.rig_rejected counts them */
} CanNode;

void node_start(CanNode *n);  /* defaults: 0.1 s, a watchdog of 3 cycles */
/* The parameters' checks, before the first cycle: NULL, or the bad variable's name with why. */
const char *node_initialize(const CanNode *n, char *why, int why_size);
/* This cycle's sensor frames (a reading beyond the ICD's range sent at the limit), then its SYNC. */
void node_send_sensors(CanNode *n, const Model *m);
/* The wheel driver as the cycle's event mode ends: the command, or the watchdog; V set in the model for
 * the step; RIG_STATUS; the next cycle begins. */
void node_apply(CanNode *n, Model *m);
/* The operations of one Rx_Data binary (lsbus_read): frames checked and taken, malformed ones refused. */
void node_receive(CanNode *n, const uint8_t *data, size_t size);

#endif
