/* See lsbus.h. */
#include "lsbus.h"

#include <string.h>

static uint32_t u32(const uint8_t *p) {
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
static uint16_t u16(const uint8_t *p) { return (uint16_t)(p[0] | p[1] << 8); }
static void put_u32(uint8_t *p, uint32_t v) {
    for (int k = 0; k < 4; k++) p[k] = (uint8_t)(v >> (8 * k));
}
static void put_u16(uint8_t *p, uint16_t v) {
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

void lsbus_tx_start(LsBusTx *tx) {
    tx->queued_size = tx->handed_size = 0;
}

/* Room for an operation of `length` bytes at the end of the queue, its header written; NULL if it does
 * not fit. */
static uint8_t *append(LsBusTx *tx, uint32_t op, size_t length) {
    if (length > LSBUS_TX_CAPACITY - tx->queued_size) return NULL;
    uint8_t *p = tx->queued + tx->queued_size;
    put_u32(p, op);
    put_u32(p + 4, (uint32_t)length);
    tx->queued_size += length;
    return p;
}

void lsbus_put_transmit(LsBusTx *tx, uint32_t id, const uint8_t *data, uint16_t length) {
    uint8_t *p = append(tx, LSBUS_CAN_TRANSMIT, LSBUS_TRANSMIT_HEADER + length);
    if (!p) return;
    put_u32(p + 8, id);
    p[12] = id > 0x7FF;  /* Ide */
    p[13] = 0;           /* Rtr */
    put_u16(p + 14, length);
    memcpy(p + LSBUS_TRANSMIT_HEADER, data, length);
}

void lsbus_put_format_error(LsBusTx *tx, const uint8_t *operation, size_t length) {
    if (length > LSBUS_ERROR_DATA_MAX) length = LSBUS_ERROR_DATA_MAX;
    uint8_t *p = append(tx, LSBUS_FORMAT_ERROR, LSBUS_ERROR_HEADER + length);
    if (!p) return;
    put_u16(p + 8, (uint16_t)length);
    memcpy(p + LSBUS_ERROR_HEADER, operation, length);
}

void lsbus_hand_out(LsBusTx *tx, const uint8_t **data, size_t *size) {
    memcpy(tx->handed, tx->queued, tx->queued_size);
    tx->handed_size = tx->queued_size;
    tx->queued_size = 0;
    *data = tx->handed;
    *size = tx->handed_size;
}

/* Is a well-framed operation (its length inside the binary) malformed in its content? */
static bool malformed(const LsBusReader *r, const uint8_t *op, uint32_t code, uint32_t length) {
    switch (code) {
    case LSBUS_CAN_TRANSMIT: {
        if (length < LSBUS_TRANSMIT_HEADER) return true;
        uint16_t n = u16(op + 14);
        if (n > LSBUS_CAN_DATA_MAX || length != LSBUS_TRANSMIT_HEADER + n || op[12] > 1 || op[13] > 1) return true;
        r->frame(r->receiver, u32(op + 8), op[12], op[13], false, op + LSBUS_TRANSMIT_HEADER, n);
        return false;
    }
    case LSBUS_CANFD_TRANSMIT:
    case LSBUS_CANXL_TRANSMIT:
        if (length < LSBUS_TRANSMIT_HEADER) return true;
        r->frame(r->receiver, u32(op + 8), op[12], false, true, NULL, 0);  /* not classic CAN: refused as a frame */
        return false;
    case LSBUS_CONFIRM:  /* this node waits for none */
        return length != LSBUS_CONFIRM_LENGTH;
    case LSBUS_FORMAT_ERROR:  /* the other side refused one of ours: never answered (no ping-pong) */
    case LSBUS_ARBITRATION_LOST:
    case LSBUS_BUS_ERROR:
    case LSBUS_CONFIGURATION:
    case LSBUS_STATUS:
    case LSBUS_WAKEUP:  /* a bus simulation's: nothing for this node to do */
        return false;
    default:
        return true;
    }
}

void lsbus_read(const LsBusReader *reader, LsBusTx *tx, const uint8_t *data, size_t size) {
    size_t at = 0;
    while (at < size) {
        const uint8_t *op = data + at;
        size_t left = size - at;
        uint32_t length = left >= LSBUS_HEADER ? u32(op + 4) : 0;
        if (left < LSBUS_HEADER || length < LSBUS_HEADER || length > left) {
            lsbus_put_format_error(tx, op, left);  /* the length cannot be trusted: nothing after it either */
            return;
        }
        if (malformed(reader, op, u32(op), length)) lsbus_put_format_error(tx, op, length);
        at += length;
    }
}
