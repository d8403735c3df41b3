/* The ICD's frames in C, from a table the build writes out of the one DBC (icd.h, icd.c): a frame packed
 * from physical values with its E2E alive counter and CRC-8 SAE J1850, and a received frame checked, both
 * exactly as hil.icd.codec does (the same rounding, limits and rejection reasons). */
#ifndef SPACECRAFT_CANFRAME_H
#define SPACECRAFT_CANFRAME_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define FRAME_BYTES 8
#define COUNTER_MODULO 16
#define MAX_COUNTER_JUMP 8  /* a larger jump is taken as a stale (old, replayed) frame */
#define ICD_MAX_FRAMES 64
#define ICD_MAX_PAYLOAD 8   /* payload signals of one frame, at most */

/* One payload signal: little endian (Intel) bits start..start+length-1; physical = raw * scale + offset. */
typedef struct {
    uint8_t start, length;
    bool is_signed;
    double scale, offset, minimum, maximum;
} IcdSignal;

/* One frame: its payload signals are ICD_SIGNALS[first .. first + count); every frame carries its alive
 * counter in bits 52-55 and its CRC in byte 7. */
typedef struct {
    uint32_t id;
    uint16_t first, count;
    bool sent_by_rig;
} IcdFrame;

/* One node's view of the protocol: counters of what it sent, the last counter heard per frame. */
typedef struct {
    uint8_t tx_counter[ICD_MAX_FRAMES];
    int rx_counter[ICD_MAX_FRAMES];  /* -1: none heard yet */
    unsigned long clamped;           /* values sent at a range limit */
} FrameCodec;

void frame_codec_start(FrameCodec *c);
/* The index of a frame in ICD_FRAMES by its id, or -1. */
int icd_frame_index(uint32_t id);
/* CRC-8 SAE J1850 (polynomial 0x1D, initial 0xFF, final XOR 0xFF) over the id (2 bytes, little endian)
 * and bytes 0-6. */
uint8_t frame_crc(uint32_t id, const uint8_t data[FRAME_BYTES]);
/* Frame `frame`'s payload from its signals' physical values, in the table's order, with the next counter
 * and the CRC; with `clamp`, a value beyond its range goes out at the limit (counted). */
void frame_pack(FrameCodec *c, int frame, const double values[], bool clamp, uint8_t out[FRAME_BYTES]);
/* Why a received frame (`classic`: a CAN 2.0 data frame with an 11-bit id) must be rejected, or NULL and
 * its payload's physical values in `values` (ICD_MAX_PAYLOAD of them). A frame the codec accepts by its counter becomes the last heard. */
const char *frame_check(FrameCodec *c, uint32_t id, bool classic, const uint8_t *data, size_t length, double values[]);

#endif
