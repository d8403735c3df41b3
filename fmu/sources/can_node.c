/* See can_node.h; the frames' layouts come from the DBC through icd.h. */
#include "can_node.h"

#include <math.h>
#include <stdio.h>

#include "icd.h"

static void on_frame(void *receiver, uint32_t id, bool extended, bool remote, bool fd, const uint8_t *data,
                     size_t length);

void node_start(CanNode *n) {
    frame_codec_start(&n->codec);
    lsbus_tx_start(&n->tx);
    n->reader = (LsBusReader){.receiver = n, .frame = on_frame};
    n->period = 0.1;
    n->watchdog_cycles = 3;
    n->cycle = 0;
    n->commanded = false;
    n->missed = 0;
    n->state = DRIVER_RUNNING;
    n->rejected = 0;
}

static uint32_t period_us(const CanNode *n) { return (uint32_t)nearbyint(n->period * 1e6); }

const char *node_initialize(const CanNode *n, char *why, int why_size) {
    const double most = ICD_SIGNALS[ICD_FRAMES[ICD_SYNC].first + ICD_SYNC__period_us].maximum;
    if (!(isfinite(n->period) && n->period > 0 && n->period * 1e6 <= most && period_us(n) >= 1)) {
        snprintf(why, (size_t)why_size, "must be within 1 us and %g us (SYNC.period_us), got %g s", most, n->period);
        return "control_period";
    }
    if (n->watchdog_cycles < 1) {
        snprintf(why, (size_t)why_size, "must be at least 1, got %d", n->watchdog_cycles);
        return "watchdog_cycles";
    }
    return NULL;
}

static void send(CanNode *n, int frame, const double values[], bool clamp) {
    uint8_t data[FRAME_BYTES];
    frame_pack(&n->codec, frame, values, clamp, data);
    lsbus_put_transmit(&n->tx, ICD_FRAMES[frame].id, data, FRAME_BYTES);
}

void node_send_sensors(CanNode *n, const Model *m) {
    const double *r = m->real;
    double v[ICD_MAX_PAYLOAD];
    v[ICD_GYRO_1__rate_x] = r[VR_GYRO];
    v[ICD_GYRO_1__rate_y] = r[VR_GYRO + 1];
    send(n, ICD_GYRO_1, v, true);
    v[ICD_GYRO_2__rate_z] = r[VR_GYRO + 2];
    send(n, ICD_GYRO_2, v, true);
    v[ICD_TACH_1__speed_1] = r[VR_TACH];
    v[ICD_TACH_1__speed_2] = r[VR_TACH + 1];
    send(n, ICD_TACH_1, v, true);
    v[ICD_TACH_2__speed_3] = r[VR_TACH + 2];
    send(n, ICD_TACH_2, v, true);
    if (m->st_valid) {
        v[ICD_ATTITUDE_1__q0] = r[VR_ST_BETA0];
        v[ICD_ATTITUDE_1__q1] = r[VR_ST_BETA];
        send(n, ICD_ATTITUDE_1, v, false);
        v[ICD_ATTITUDE_2__q2] = r[VR_ST_BETA + 1];
        v[ICD_ATTITUDE_2__q3] = r[VR_ST_BETA + 2];
        send(n, ICD_ATTITUDE_2, v, false);
        /* the time tag: the exposure's cycle on SYNC's timeline and the time after it (hil/icd/time_tag.py) */
        double cycle = floor((r[VR_ST_TIME] + 0.5e-6) / n->period);
        v[ICD_ATTITUDE_TAG__exposure_cycle] = cycle;
        v[ICD_ATTITUDE_TAG__exposure_offset] = fmax(0.0, r[VR_ST_TIME] - cycle * n->period);
        send(n, ICD_ATTITUDE_TAG, v, false);
    }
    v[ICD_SYNC__cycle] = n->cycle;
    v[ICD_SYNC__period_us] = period_us(n);
    send(n, ICD_SYNC, v, false);
}

void node_apply(CanNode *n, Model *m) {
    if (n->commanded) {
        n->missed = 0;
        n->state = DRIVER_RUNNING;
    } else if (++n->missed >= n->watchdog_cycles) {
        n->state = DRIVER_WATCHDOG;
    }
    for (int k = 0; k < 3; k++)
        if (n->commanded || n->state == DRIVER_WATCHDOG)
            m->real[VR_V + k] = n->state == DRIVER_WATCHDOG ? 0.0 : n->command[k];
    double v[ICD_MAX_PAYLOAD];
    v[ICD_RIG_STATUS__state] = n->state;
    v[ICD_RIG_STATUS__missed_commands] = n->missed < 255 ? n->missed : 255;
    v[ICD_RIG_STATUS__rig_rejected] = n->rejected < 65535 ? (double)n->rejected : 65535;
    send(n, ICD_RIG_STATUS, v, false);
    n->commanded = false;
    n->cycle++;
}

static void on_frame(void *receiver, uint32_t id, bool extended, bool remote, bool fd, const uint8_t *data,
                     size_t length) {
    CanNode *n = receiver;
    int frame = icd_frame_index(id);
    if (frame >= 0 && ICD_FRAMES[frame].sent_by_rig) return;  /* one of ours, echoed back: not counted */
    double v[ICD_MAX_PAYLOAD];
    if (frame_check(&n->codec, id, !(extended || remote || fd), data, length, v)) {
        n->rejected++;
        return;
    }
    if (frame == ICD_WHEEL_CMD && !n->commanded && (uint32_t)v[ICD_WHEEL_CMD__sync_echo] == n->cycle % 16) {
        for (int k = 0; k < 3; k++) n->command[k] = v[ICD_WHEEL_CMD__voltage_1 + k];
        n->commanded = true;
    }
}

void node_receive(CanNode *n, const uint8_t *data, size_t size) { lsbus_read(&n->reader, &n->tx, data, size); }
