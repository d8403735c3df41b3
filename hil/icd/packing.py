"""Frames packed and unpacked on the hot path with integer operations, from a table built once from the
DBC: each signal's bit position, width and sign, its scale and offset, converted as cantools converts
them (so the rounding is cantools' to the bit). cantools stays the oracle (tests check
every frame of the ICD against it, over each signal's whole range) and what the tools use; its generic
path (bitstruct, a dict per pack) is what this replaces where every frame of every cycle goes through."""

from __future__ import annotations

import functools
from collections.abc import Mapping

from hil.icd.database import database

FRAME_BYTES = 8


# A signal's packing: (name, bit position, mask, sign bit or 0, scale, offset), scale None for a signal coded
# as its own integer (cantools' identity conversion: raw = round(value)). The arithmetic is cantools' own,
# operation for operation: raw = round((value - offset) / scale), value = raw * scale + offset.
Field = tuple[str, int, int, int, float | None, float]


@functools.cache
def fields(frame_id: int) -> tuple[Field, ...]:
    """The frame's signals as packing fields; the ICD's frames are classic, little-endian, integer-coded and
    not multiplexed, their conversions linear or the identity (anything else is refused here rather than
    packed wrong)."""
    message = database().get_message_by_frame_id(frame_id)
    if message.length != FRAME_BYTES or message.is_multiplexed():
        raise ValueError(f"{message.name}: the packer takes 8-byte frames without multiplexing")
    table = []
    for s in message.signals:
        c = s.conversion
        if s.byte_order != "little_endian" or c.is_float:
            raise ValueError(f"{message.name}.{s.name}: the packer takes little-endian integer signals")
        kind = type(c._conversion if hasattr(c, "_conversion") else c).__name__  # a value table's own coding
        if kind == "IdentityConversion":
            scale = None
        elif kind == "LinearConversion":
            scale = float(c.scale)
        else:
            raise ValueError(f"{message.name}.{s.name}: the packer takes linear or identity conversions, not {kind}")
        table.append((s.name, s.start, (1 << s.length) - 1, 1 << (s.length - 1) if s.is_signed else 0, scale,
                      c.offset))
    return tuple(table)


def pack(frame_id: int, values: Mapping[str, float]) -> bytes:
    """The frame's 8 bytes for physical values of every signal (within their ranges: the caller checks)."""
    word = 0
    for name, shift, mask, _, scale, offset in fields(frame_id):
        raw = round(values[name]) if scale is None else round((values[name] - offset) / scale)
        word |= (raw & mask) << shift
    return word.to_bytes(FRAME_BYTES, "little")


def unpack(frame_id: int, data: bytes) -> dict[str, float]:
    """Every signal's physical value, as cantools decodes it (value tables left as numbers)."""
    word = int.from_bytes(data, "little")
    values: dict[str, float] = {}
    for name, shift, mask, sign, scale, offset in fields(frame_id):
        raw = (word >> shift) & mask
        if raw & sign:
            raw -= sign << 1
        values[name] = raw if scale is None else raw * scale + offset
    return values
