/* See canframe.h. The table (icd.c) is written by the build from hil/icd/spacecraft.dbc. */
#include "canframe.h"

#include <math.h>

#include "icd.h"

#define COUNTER_START 52

void frame_codec_start(FrameCodec *c) {
    for (int k = 0; k < ICD_MAX_FRAMES; k++) {
        c->tx_counter[k] = 0;
        c->rx_counter[k] = -1;
    }
    c->clamped = 0;
}

int icd_frame_index(uint32_t id) {
    for (int k = 0; k < ICD_N_FRAMES; k++)
        if (ICD_FRAMES[k].id == id) return k;
    return -1;
}

static uint8_t crc_update(uint8_t crc, uint8_t byte) {
    crc ^= byte;
    for (int bit = 0; bit < 8; bit++) crc = (uint8_t)(crc & 0x80 ? (crc << 1) ^ 0x1D : crc << 1);
    return crc;
}

uint8_t frame_crc(uint32_t id, const uint8_t data[FRAME_BYTES]) {
    uint8_t crc = crc_update(crc_update(0xFF, (uint8_t)(id & 0xFF)), (uint8_t)((id >> 8) & 0xFF));
    for (int k = 0; k < FRAME_BYTES - 1; k++) crc = crc_update(crc, data[k]);
    return crc ^ 0xFF;
}

static uint64_t mask(unsigned length) { return length >= 64 ? ~0ULL : (1ULL << length) - 1; }

/* cantools' scaled-to-raw: (value - offset) / scale, rounded half to even (Python's round; nearbyint in
 * the default rounding mode). */
static int64_t to_raw(const IcdSignal *s, double value) { return (int64_t)nearbyint((value - s->offset) / s->scale); }

static double to_physical(const IcdSignal *s, uint64_t word) {
    uint64_t bits = (word >> s->start) & mask(s->length);
    int64_t raw = (int64_t)bits;
    if (s->is_signed && (bits >> (s->length - 1)) & 1) raw -= (int64_t)1 << s->length;
    return (double)raw * s->scale + s->offset;
}

void frame_pack(FrameCodec *c, int frame, const double values[], bool clamp, uint8_t out[FRAME_BYTES]) {
    const IcdFrame *f = &ICD_FRAMES[frame];
    uint64_t word = (uint64_t)(c->tx_counter[frame] % COUNTER_MODULO) << COUNTER_START;
    for (unsigned k = 0; k < f->count; k++) {
        const IcdSignal *s = &ICD_SIGNALS[f->first + k];
        double value = values[k];
        if (clamp && !(value >= s->minimum && value <= s->maximum)) {
            value = isnan(value) ? 0.0 : fmin(fmax(value, s->minimum), s->maximum);
            c->clamped++;
        }
        word |= ((uint64_t)to_raw(s, value) & mask(s->length)) << s->start;
    }
    for (int k = 0; k < FRAME_BYTES; k++) out[k] = (uint8_t)(word >> (8 * k));
    out[FRAME_BYTES - 1] = frame_crc(f->id, out);
    c->tx_counter[frame] = (uint8_t)((c->tx_counter[frame] + 1) % COUNTER_MODULO);
}

const char *frame_check(FrameCodec *c, uint32_t id, bool classic, const uint8_t *data, size_t length, double values[]) {
    if (!classic) return "not a classic data frame";
    int frame = icd_frame_index(id);
    if (frame < 0) return "unknown id";
    if (length != FRAME_BYTES) return "wrong length";
    if (data[FRAME_BYTES - 1] != frame_crc(id, data)) return "bad CRC";
    int counter = data[6] >> 4;
    int last = c->rx_counter[frame];
    if (last >= 0) {
        int jump = ((counter - last) % COUNTER_MODULO + COUNTER_MODULO) % COUNTER_MODULO;
        if (jump == 0) return "repeated counter";
        if (jump > MAX_COUNTER_JUMP) return "stale counter";
    }
    c->rx_counter[frame] = counter;
    uint64_t word = 0;
    for (int k = 0; k < FRAME_BYTES; k++) word |= (uint64_t)data[k] << (8 * k);
    const IcdFrame *f = &ICD_FRAMES[frame];
    for (unsigned k = 0; k < f->count; k++) {
        const IcdSignal *s = &ICD_SIGNALS[f->first + k];
        values[k] = to_physical(s, word);
        if (!(isfinite(values[k]) && values[k] >= s->minimum - 1e-9 && values[k] <= s->maximum + 1e-9))
            return "out of range";
    }
    return NULL;
}
