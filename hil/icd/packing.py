"""Frames packed and unpacked on the hot path by code generated from the DBC: for each frame one encode and
one decode function of straight-line integer operations (each signal's bit position, mask and sign, its
scale and offset, its range; the E2E alive counter; the CRC's table look-ups unrolled), written out as
Python source (`source`) and compiled once, at first use. The arithmetic is cantools' own, operation for
operation but those that change no bit (raw = round((value - offset) / scale), value = raw * scale +
offset, its constants as cantools holds them), so the bytes and values are cantools' to the bit.
cantools stays the oracle (tests check every frame of the ICD against it, over each signal's whole
range and beyond it) and what the tools use; its generic path (bitstruct, a dict per pack) is what this
replaces where every frame of every cycle goes through: 2.1 us a frame encoded and decoded against 3.5
(bench/bench_codec.py)."""

from __future__ import annotations

import functools
from collections import Counter
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import cantools
from cantools.database.can import Message, Signal

from hil.icd.database import E2E_SUFFIXES, database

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


# Table driven here rather than crccheck's Crc8SaeJ1850 (the same values, tested): that costs 4 us a CRC
# against 0.2 us, and every frame is checked three times (bench/bench_codec.py).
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


def _crc_source(frame_id: int, data: str) -> str:
    """`frame_crc(frame_id, data)` as one expression of table look-ups, the id's part computed here."""
    expression = str(_crc_update(0xFF, frame_id.to_bytes(2, "little")))
    for i in range(FRAME_BYTES - 1):
        expression = f"T[{expression} ^ {data}[{i}]]"
    return f"{expression} ^ 255"


@dataclass(frozen=True)
class FrameCode:
    """One frame's generated code. `encode(signals, counter, clamp, clamped)` is the frame's 8 bytes for
    physical values of its payload signals and the alive counter, its CRC last; a value outside its DBC
    range raises cantools' EncodeError, or with clamp is sent at the limit and counted in `clamped`.
    `decode(data)` is every signal's value (value tables left as numbers) for the frame's 8 bytes, or the
    reason they are refused: BAD_CRC, or "out of range: " and the signals."""

    name: str
    frame_id: int
    encode: Encoder
    decode: Decoder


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
    """The frame is one the generated code packs right: 8 bytes, no multiplexing, the E2E counter and CRC
    where the codec reads them."""
    if message.length != FRAME_BYTES or message.is_multiplexed():
        raise ValueError(f"{message.name}: the packer takes 8-byte frames without multiplexing")
    counter, crc = (message.get_signal_by_name(message.name + suffix) for suffix in E2E_SUFFIXES)
    if (counter.start, counter.length, crc.start, crc.length) != (COUNTER_SHIFT, COUNTER_BITS, CRC_SHIFT, 8):
        raise ValueError(f"{message.name}: the E2E counter must be bits 52-55 and the CRC bits 56-63")


def source(message: Message) -> str:
    """The Python source of the frame's encode and decode functions."""
    _check_layout(message)
    counter, crc = (message.name + suffix for suffix in E2E_SUFFIXES)
    encode = [f"def encode_{message.name}(signals, counter, clamp, clamped):",
              f"    word = counter << {COUNTER_SHIFT}"]
    decode = [f"def decode_{message.name}(data):",
              f"    if data[7] != {_crc_source(message.frame_id, 'data')}:\n        return BAD_CRC",
              "    word = int.from_bytes(data, 'little')"]
    ranges, names = [], []
    for i, s in enumerate(message.signals):
        conversion = _conversion(message, s)
        mask, shift = (1 << s.length) - 1, s.start
        field = f"word >> {shift} & {mask}" if shift else f"word & {mask}"
        scale, offset = conversion if conversion else (1, 0)
        sign = 1 << (s.length - 1)
        raw = f"(({field}) ^ {sign}) - {sign}" if s.is_signed else field  # two's complement, without a branch
        decode.append(f"    v{i} = {raw if conversion is None else f'({raw}){_scaled(scale, offset)}'}")
        names.append(f"{s.name!r}: v{i}")
        if s.name in (counter, crc):
            continue
        low, high = float(s.minimum or 0), float(s.maximum or 0)
        encode.append(f"    v = float(signals[{s.name!r}])\n"
                      f"    if not {low!r} <= v <= {high!r}:\n"
                      f"        v = _beyond({message.name!r}, {s.name!r}, v, {low!r}, {high!r}, clamp, clamped)")
        raw = "round(v)" if conversion is None else f"round({'v' if offset == 0 else f'(v - {offset!r})'} / {scale!r})"
        encode.append(f"    word |= ({raw} & {mask}) << {shift}" if shift else f"    word |= {raw} & {mask}")
        ranges.append((s.name, f"{low - DECODE_SLACK!r} <= v{i} <= {high + DECODE_SLACK!r}"))
    encode.append(f"    data = bytearray(word.to_bytes(7, 'little'))\n"
                  f"    data.append({_crc_source(message.frame_id, 'data')})\n"
                  f"    return data")
    decode.append(f"    if {' and '.join(check for _, check in ranges) or 'True'}:")
    decode.append(f"        return {{{', '.join(names)}}}")
    decode.append("    return 'out of range: ' + ', '.join(name for name, inside in ("
                  + "".join(f"({name!r}, {check}), " for name, check in ranges) + ") if not inside)")
    return "\n".join(encode + [""] + decode) + "\n"


def _scaled(scale: object, offset: object) -> str:
    """`raw * scale + offset` as source, without the operations that change no bit: an offset of 0 to a
    product that cannot be -0.0 (a positive scale: an integer 0 times it is +0.0), a scale of 1."""
    product = "" if scale == 1 else f" * {scale!r}"
    return product if offset == 0 and scale > 0 else f"{product} + {offset!r}"  # type: ignore[operator]


def _beyond(frame: str, signal: str, value: float, low: float, high: float, clamp: bool, clamped: Counter) -> float:
    """A value outside its range: refused as cantools' strict mode refuses it, or with clamp the limit."""
    if not clamp or value != value:  # NaN is never clamped
        raise cantools.database.EncodeError(f"{frame}: {signal} = {value} is outside [{low}, {high}]")
    clamped[signal] += 1
    return min(max(value, low), high)


@functools.cache
def frame_codes() -> dict[int | str, FrameCode]:
    """Every frame's code, by frame id and by name, generated and compiled once."""
    codes: dict[int | str, FrameCode] = {}
    for m in database().messages:
        namespace: dict[str, object] = {"_beyond": _beyond, "T": J1850, "BAD_CRC": BAD_CRC}
        exec(compile(source(m), f"<{m.name} from spacecraft.dbc>", "exec"), namespace)  # noqa: S102 - our own source
        code = FrameCode(m.name, m.frame_id, namespace[f"encode_{m.name}"], namespace[f"decode_{m.name}"])  # type: ignore[arg-type]
        codes[m.frame_id] = codes[m.name] = code
    return codes
