"""The protocol codec: every frame encoded and decoded from the one DBC (packed from a table built out of it,
cantools' encoding to the bit: hil.icd.packing), with an E2E alive counter and CRC-8 SAE J1850 (as in
AUTOSAR E2E profile 1) checked on receive."""

from __future__ import annotations

import copy
import functools
import math
from collections import Counter
from dataclasses import dataclass, field

import can
import cantools

from hil.icd.database import database, frame_ids, payload_signals
from hil.icd.packing import pack, unpack

FRAME_BYTES = 8
COUNTER_MODULO = 16
MAX_COUNTER_JUMP = 8  # a larger jump is taken as a stale (old, replayed) frame


def _crc8_table(polynomial: int) -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ polynomial) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


# Table driven here rather than crccheck's Crc8SaeJ1850 (the same values, tested): that costs 4.5 us a
# CRC against 0.3 us, and every frame is checked three times (bench/bench_codec.py).
_J1850 = _crc8_table(0x1D)


def _crc_update(crc: int, data: bytes) -> int:
    for byte in data:
        crc = _J1850[crc ^ byte]
    return crc


def crc8_j1850(data: bytes) -> int:
    """CRC-8 SAE J1850: polynomial 0x1D, initial value 0xFF, final XOR 0xFF."""
    return _crc_update(0xFF, data) ^ 0xFF


@functools.cache
def _after_id(frame_id: int) -> int:
    return _crc_update(0xFF, frame_id.to_bytes(2, "little"))


def frame_crc(frame_id: int, payload: bytes) -> int:
    """The CRC over the frame id (2 bytes, little endian) and bytes 0-6; the id part is computed once."""
    return _crc_update(_after_id(frame_id), payload[: FRAME_BYTES - 1]) ^ 0xFF


class Frame(can.Message):
    """A can.Message whose deep copy (python-can's virtual bus makes one per receiver) fills the copy's
    slots directly (a Message already checked needs no second pass through its constructor: 0.2 us, not
    1.2) with the data bytes copied, and shares a channel that cannot change (a name, a number or none)
    instead of copying it too: the same copy at a fraction of the cost."""

    __slots__ = ()

    def __deepcopy__(self, memo: dict | None) -> can.Message:
        new = object.__new__(can.Message)
        new.timestamp, new.arbitration_id, new.is_extended_id = self.timestamp, self.arbitration_id, self.is_extended_id
        new.is_remote_frame, new.is_error_frame, new.dlc = self.is_remote_frame, self.is_error_frame, self.dlc
        new.is_fd, new.is_rx, new.bitrate_switch = self.is_fd, self.is_rx, self.bitrate_switch
        new.error_state_indicator, new.data = self.error_state_indicator, bytearray(self.data)
        new.channel = self.channel if isinstance(self.channel, str | int | None) else copy.deepcopy(self.channel, memo)
        return new


@dataclass(frozen=True)
class Decoded:
    name: str
    signals: dict[str, float]
    message: can.Message


@dataclass
class RejectionLog:
    """Frames refused on receive, counted by reason; the last few kept for the report."""

    counts: Counter = field(default_factory=Counter)
    recent: list[str] = field(default_factory=list)

    def add(self, reason: str, message: can.Message) -> None:
        self.counts[reason] += 1
        self.recent = [*self.recent[-19:], f"0x{message.arbitration_id:03X} {message.data.hex()}: {reason}"]

    @property
    def total(self) -> int:
        return sum(self.counts.values())


@dataclass(frozen=True)
class _Layout:
    """What the codec needs of one frame, computed once: its definition, E2E signal names, ranges."""

    definition: cantools.database.can.Message
    counter: str
    crc: str
    ranges: tuple[tuple[str, float, float], ...]


@functools.cache
def _layouts() -> dict[int, _Layout]:
    layouts = {}
    for m in database().messages:
        payload = payload_signals(m)
        ranges = tuple((s.name, float(s.minimum or 0), float(s.maximum or 0)) for s in m.signals if s.name in payload)
        layouts[m.frame_id] = _Layout(m, f"{m.name}_counter", f"{m.name}_crc", ranges)
    return layouts


@functools.cache
def _ids_by_name() -> dict[str, int]:
    return {m.name: m.frame_id for m in database().messages}


class Codec:
    """One node's view of the bus protocol: it stamps counters on what it sends and checks what it
    receives. `node` (RIG or AUTOPILOT) names whose frames these are: an interface that echoes a node's
    own frames back (udp_multicast does) has them skipped, neither decoded nor counted."""

    def __init__(self, node: str | None = None) -> None:
        self._own_ids = frame_ids(node) if node else frozenset()
        self._tx_counter: Counter = Counter()
        self._rx_counter: dict[int, int] = {}
        self.last_encoded: dict[str, can.Message] = {}
        self.rejected = RejectionLog()
        self.clamped: Counter = Counter()  # signal name: values sent at a range limit (encode with clamp)

    def encode(self, name: str, signals: dict[str, float], clamp: bool = False, timestamp: float = 0.0) -> Frame:
        """A frame with the next alive counter and its CRC. Values outside the DBC range raise, or with
        clamp are sent at the range limit and counted in `clamped`."""
        layout = _layouts()[_ids_by_name()[name]]
        values: dict[str, float] = {layout.counter: self._tx_counter[name] % COUNTER_MODULO, layout.crc: 0}
        for signal, minimum, maximum in layout.ranges:
            value = float(signals[signal])
            if not minimum <= value <= maximum:  # what cantools' strict mode checks, once
                if not clamp or math.isnan(value):
                    raise cantools.database.EncodeError(f"{name}: {signal} = {value} is outside "
                                                        f"[{minimum}, {maximum}]")
                value = min(max(value, minimum), maximum)
                self.clamped[signal] += 1
            values[signal] = value
        frame_id = layout.definition.frame_id
        payload = pack(frame_id, values)  # cantools' encoding to the bit, from a table (hil.icd.packing)
        payload = payload[: FRAME_BYTES - 1] + bytes([frame_crc(frame_id, payload)])
        self._tx_counter[name] += 1
        frame = Frame(timestamp=timestamp, arbitration_id=frame_id, data=payload, is_extended_id=False)
        self.last_encoded[name] = frame
        return frame

    def is_own(self, message: can.Message) -> bool:
        return message.arbitration_id in self._own_ids

    def decode(self, message: can.Message) -> Decoded | None:
        """The frame's physical signals, or None: an own frame echoed back, or a frame that must be
        rejected (counted with its reason)."""
        if message.arbitration_id in self._own_ids:
            return None
        decoded = self.explain(message)
        if isinstance(decoded, str):
            self.rejected.add(decoded, message)
            return None
        return decoded

    def explain(self, message: can.Message) -> Decoded | str:
        """The frame's physical signals, or why it must be rejected (not counted)."""
        reason = self.check(message)
        if reason is not None:
            return reason
        layout = _layouts()[message.arbitration_id]
        values = unpack(message.arbitration_id, bytes(message.data))  # as cantools decodes it
        bad = [name for name, minimum, maximum in layout.ranges
               if not (math.isfinite(values[name]) and minimum - 1e-9 <= values[name] <= maximum + 1e-9)]
        if bad:
            return f"out of range: {', '.join(bad)}"
        return Decoded(layout.definition.name, values, message)

    def check(self, message: can.Message) -> str | None:
        """Why the frame must be rejected, or None (its counter is then the latest seen for its id)."""
        if message.is_error_frame or message.is_remote_frame or message.is_extended_id or message.is_fd:
            return "not a classic data frame"
        if message.arbitration_id not in _layouts():
            return "unknown id"
        if len(message.data) != FRAME_BYTES or message.dlc != FRAME_BYTES:
            return f"wrong length {len(message.data)}"
        if message.data[FRAME_BYTES - 1] != frame_crc(message.arbitration_id, bytes(message.data)):
            return "bad CRC"
        counter = message.data[6] >> 4  # the alive counter occupies bits 52-55 of every frame
        last = self._rx_counter.get(message.arbitration_id)
        if last is not None:
            jump = (counter - last) % COUNTER_MODULO
            if jump == 0:
                return "repeated counter"
            if jump > MAX_COUNTER_JUMP:
                return "stale counter"
        self._rx_counter[message.arbitration_id] = counter
        return None
