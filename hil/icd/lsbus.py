"""FMI-LS-BUS 1.0 CAN operations, the ICD carried in a co-simulation (network abstraction): python-can
frames as CAN Transmit operations for a network FMU's Rx_Data, and the operations its Tx_Data holds read
back. Little endian; an operation is its op code (u32), its total length (u32, header included), then its arguments."""

from __future__ import annotations

import struct
from dataclasses import dataclass

import can

FORMAT_ERROR, CAN_TRANSMIT, CONFIRM = 0x01, 0x10, 0x20
HEADER = struct.Struct("<II")  # op code, total length
TRANSMIT = struct.Struct("<IIIBBH")  # + id, ide, rtr, data length, then the data
FORMAT_ERROR_HEADER = struct.Struct("<IIH")  # + data length, then the refused operation's bytes


class OperationError(ValueError):
    """Tx_Data that is not a sequence of well-formed operations."""


@dataclass(frozen=True)
class Operation:
    code: int
    body: bytes  # everything after the header


def transmit(message: can.Message) -> bytes:
    """A CAN Transmit operation carrying `message`."""
    data = bytes(message.data)
    return TRANSMIT.pack(CAN_TRANSMIT, TRANSMIT.size + len(data), message.arbitration_id, message.is_extended_id,
                         message.is_remote_frame, len(data)) + data


def confirm(frame_id: int) -> bytes:
    """A Confirm operation: the frame with this id went out on the bus."""
    return struct.pack("<III", CONFIRM, 12, frame_id)


def operations(data: bytes) -> list[Operation]:
    """The operations of a binary, in order; raises OperationError on a length that does not frame one."""
    found, at = [], 0
    while at < len(data):
        if len(data) - at < HEADER.size:
            raise OperationError(f"{len(data) - at} bytes left at offset {at}: shorter than an operation header")
        code, length = HEADER.unpack_from(data, at)
        if not HEADER.size <= length <= len(data) - at:
            raise OperationError(f"operation 0x{code:02X} at offset {at} says {length} bytes, "
                                 f"{len(data) - at} are left")
        found.append(Operation(code, bytes(data[at + HEADER.size: at + length])))
        at += length
    return found


def frame(operation: Operation) -> can.Message:
    """The frame a CAN Transmit operation carries."""
    if operation.code != CAN_TRANSMIT or len(operation.body) < TRANSMIT.size - HEADER.size:
        raise OperationError(f"operation 0x{operation.code:02X} of {len(operation.body)} bytes is not a CAN Transmit")
    frame_id, ide, rtr, size = struct.unpack_from("<IBBH", operation.body)
    data = operation.body[TRANSMIT.size - HEADER.size:]
    if len(data) != size:
        raise OperationError(f"CAN Transmit 0x{frame_id:03X} says {size} data bytes and carries {len(data)}")
    return can.Message(arbitration_id=frame_id, is_extended_id=bool(ide), is_remote_frame=bool(rtr), data=data)


def refused(operation: Operation) -> bytes:
    """What a Format Error quotes: the bytes of the operation it refused."""
    if operation.code != FORMAT_ERROR:
        raise OperationError(f"operation 0x{operation.code:02X} is not a Format Error")
    (size,) = struct.unpack_from("<H", operation.body)
    return operation.body[2: 2 + size]
