"""Frames packed and unpacked on the hot path in C (hil/icd/framecodec.c, compiled by pip with the
package) from each frame's table, built here out of the DBC at first use: each signal's bit position,
length and sign, its scale and offset as cantools holds them, its range; the E2E alive counter; the CRC's
table and the frame id's part of it. The arithmetic is cantools' own, operation for operation (raw =
round((value - offset) / scale), value = raw * scale + offset), in IEEE doubles as CPython computes them,
ints where cantools gives ints, so the bytes and values are cantools' to the bit. cantools stays the
oracle (tests check every frame of the ICD against it, over each signal's whole range and beyond it) and
what the tools use; its generic path (bitstruct, a dict per pack) is what this replaces where every frame
of every cycle goes through (bench/bench_codec.py)."""

from __future__ import annotations

import functools
from collections import Counter
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import NamedTuple

import cantools
from cantools.database.can import Message, Signal

from hil.icd.database import E2E_SUFFIXES, database

try:
    from hil.icd import _framecodec
except ImportError as error:  # a source tree the package was never installed from
    raise ImportError("hil.icd._framecodec, the codec's C (hil/icd/framecodec.c), is not built: install the "
                      "package with pip (`pip install -e .` in a source tree), which compiles it") from error

FRAME_BYTES = 8
BAD_CRC = "bad CRC"
COUNTER_SHIFT, COUNTER_BITS, CRC_SHIFT = 52, 4, 56  # the E2E fields every frame of the ICD ends with
DECODE_SLACK = 1e-9  # a decoded value within this of its range is in it (the range's own rounding)

Encoder = Callable[[Mapping[str, float], int, bool, Counter], bytearray]
Decoder = Callable[[bytes | bytearray], "dict[str, float] | str"]


def _crc8_table(polynomial: int) -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ polynomial) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


# Table driven rather than crccheck's Crc8SaeJ1850 (the same values, tested): that costs 4 us a CRC
# against 0.2 us here; the C codec reads the same table.
J1850 = _crc8_table(0x1D)


def _crc_update(crc: int, data: bytes) -> int:
    for byte in data:
        crc = J1850[crc ^ byte]
    return crc


def crc8_j1850(data: bytes) -> int:
    """CRC-8 SAE J1850: polynomial 0x1D, initial value 0xFF, final XOR 0xFF."""
    return _crc_update(0xFF, data) ^ 0xFF


def frame_crc(frame_id: int, payload: bytes) -> int:
    """The frame's E2E CRC: CRC-8 SAE J1850 over the frame id (2 bytes, little endian) and bytes 0-6."""
    return crc8_j1850(frame_id.to_bytes(2, "little") + bytes(payload[: FRAME_BYTES - 1]))


@dataclass(frozen=True)
class FrameCode:
    """One frame's code. `encode(signals, counter, clamp, clamped)` is the frame's 8 bytes for physical
    values of its payload signals and the alive counter (0-15), its CRC last; a value outside its DBC
    range raises cantools' EncodeError, or with clamp is sent at the limit and counted in `clamped`.
    `decode(data)` is every signal's value (value tables left as numbers) for the frame's 8 bytes, or the
    reason they are refused: BAD_CRC (this very object), or "out of range: " and the signals."""

    name: str
    frame_id: int
    encode: Encoder
    decode: Decoder


class Field(NamedTuple):
    """One signal in a frame's table, as the C codec reads it."""

    name: str
    start: int  # little endian (Intel) bits start .. start + length - 1
    length: int
    is_signed: bool
    is_integer: bool  # decoded as an int, as cantools decodes a signal coded as its own integer
    is_payload: bool  # one of the sender's values (not E2E): encoded from them, range-checked on decode
    scale: float
    offset: float
    low: float  # the range a value is encoded within
    high: float
    decode_low: float  # the range a decoded value is accepted within (DECODE_SLACK beyond)
    decode_high: float


def _conversion(message: Message, s: Signal) -> tuple[object, object] | None:
    """(scale, offset) as cantools holds them, or None for a signal coded as its own integer."""
    c = s.conversion
    if s.byte_order != "little_endian" or c.is_float:
        raise ValueError(f"{message.name}.{s.name}: the packer takes little-endian integer signals")
    kind = type(c._conversion if hasattr(c, "_conversion") else c).__name__  # a value table's own coding
    if kind == "IdentityConversion":
        return None
    if kind == "LinearConversion":
        return c.scale, c.offset
    raise ValueError(f"{message.name}.{s.name}: the packer takes linear or identity conversions, not {kind}")


def _check_layout(message: Message) -> None:
    """The frame is one the codec packs right: 8 bytes, no multiplexing, the E2E counter and CRC where it
    reads them."""
    if message.length != FRAME_BYTES or message.is_multiplexed():
        raise ValueError(f"{message.name}: the packer takes 8-byte frames without multiplexing")
    counter, crc = (message.get_signal_by_name(message.name + suffix) for suffix in E2E_SUFFIXES)
    if (counter.start, counter.length, crc.start, crc.length) != (COUNTER_SHIFT, COUNTER_BITS, CRC_SHIFT, 8):
        raise ValueError(f"{message.name}: the E2E counter must be bits 52-55 and the CRC bits 56-63")


def fields(message: Message) -> tuple[Field, ...]:
    """The frame's table: each of its signals in the DBC's order (a decoded frame's values in that order)."""
    _check_layout(message)
    e2e = {message.name + suffix for suffix in E2E_SUFFIXES}
    table = []
    for s in message.signals:
        scale, offset = _conversion(message, s) or (1, 0)
        low, high = float(s.minimum or 0), float(s.maximum or 0)
        integer = isinstance(scale, int) and isinstance(offset, int)  # cantools' arithmetic then stays in ints
        table.append(Field(s.name, s.start, s.length, s.is_signed, integer, s.name not in e2e,
                           float(scale), float(offset),  # type: ignore[arg-type]
                           low, high, low - DECODE_SLACK, high + DECODE_SLACK))
    return tuple(table)


def _beyond(frame: str, signal: str, value: float, low: float, high: float, clamp: bool, clamped: Counter) -> float:
    """A value outside its range: refused as cantools' strict mode refuses it, or with clamp the limit."""
    if not clamp or value != value:  # NaN is never clamped
        raise cantools.database.EncodeError(f"{frame}: {signal} = {value} is outside [{low}, {high}]")
    clamped[signal] += 1
    return min(max(value, low), high)


@functools.cache
def frame_codes() -> dict[int | str, FrameCode]:
    """Every frame's code, by frame id and by name, made once."""
    codes: dict[int | str, FrameCode] = {}
    table = bytes(J1850)
    for m in database().messages:
        seed = _crc_update(0xFF, m.frame_id.to_bytes(2, "little"))  # the CRC's state after the id's two bytes
        packer = _framecodec.Packer(m.name, seed, table, fields(m), _beyond, BAD_CRC)
        codes[m.frame_id] = codes[m.name] = FrameCode(m.name, m.frame_id, packer.encode, packer.decode)
    return codes
