/* FMI-LS-BUS 1.0 CAN operations, network abstraction (low cut): what this FMU puts in Tx_Data and reads
 * from Rx_Data. Little endian; every operation starts with its op code (u32) and its total length (u32,
 * header included); several may follow one another in one binary. */
#ifndef SPACECRAFT_LSBUS_H
#define SPACECRAFT_LSBUS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define LSBUS_FORMAT_ERROR 0x01u
#define LSBUS_CAN_TRANSMIT 0x10u
#define LSBUS_CANFD_TRANSMIT 0x11u
#define LSBUS_CANXL_TRANSMIT 0x12u
#define LSBUS_CONFIRM 0x20u
#define LSBUS_ARBITRATION_LOST 0x30u
#define LSBUS_BUS_ERROR 0x31u
#define LSBUS_CONFIGURATION 0x40u
#define LSBUS_STATUS 0x41u
#define LSBUS_WAKEUP 0x42u

#define LSBUS_HEADER 8u            /* op code, length */
#define LSBUS_TRANSMIT_HEADER 16u  /* + id u32, ide u8, rtr u8, data length u16 */
#define LSBUS_CONFIRM_LENGTH 12u   /* + id u32 */
#define LSBUS_ERROR_HEADER 10u     /* + data length u16 */
#define LSBUS_ERROR_DATA_MAX 256u  /* a Format Error quotes at most this much of the operation it refuses */
#define LSBUS_CAN_DATA_MAX 8u      /* classic CAN */
#define LSBUS_TX_CAPACITY 8192u
#define LSBUS_RX_CAPACITY 65536u  /* the largest Rx_Data binary taken */

/* Operations waiting for the next Tx_Clock tick, and the binary last handed out by fmi3GetBinary (valid
 * until the next one). */
typedef struct {
    uint8_t queued[LSBUS_TX_CAPACITY];
    size_t queued_size;
    uint8_t handed[LSBUS_TX_CAPACITY];
    size_t handed_size;
} LsBusTx;  /* an operation that would not fit is dropped (LSBUS_TX_CAPACITY holds over 30 cycles' frames) */

/* Where the reader hands each frame it finds: a well-formed CAN Transmit, or a CAN FD / XL Transmit (fd
 * true: the frame is not classic CAN). Confirms, Format Errors heard and a bus simulation's operations are
 * read past. */
typedef struct {
    void *receiver;
    void (*frame)(void *receiver, uint32_t id, bool extended, bool remote, bool fd, const uint8_t *data,
                  size_t length);
} LsBusReader;

void lsbus_tx_start(LsBusTx *tx);
void lsbus_put_transmit(LsBusTx *tx, uint32_t id, const uint8_t *data, uint16_t length);
void lsbus_put_format_error(LsBusTx *tx, const uint8_t *operation, size_t length);
/* The queued operations moved to the handed-out binary: what fmi3GetBinary(Tx_Data) returns. */
void lsbus_hand_out(LsBusTx *tx, const uint8_t **data, size_t *size);
/* Reads every operation of an Rx_Data binary. A malformed one (length shorter than its header or beyond
 * the binary, a field out of its range, an unknown op code) is answered with a Format Error in `tx`;
 * a length that cannot be trusted ends the reading there (nothing past the binary is ever read). */
void lsbus_read(const LsBusReader *reader, LsBusTx *tx, const uint8_t *data, size_t size);

#endif
