"""The protocol codec: every frame encoded and decoded through cantools from the one DBC, with an
E2E alive counter and CRC-8 SAE J1850 (as in AUTOSAR E2E profile 1) checked on receive."""

from __future__ import annotations

import copy
import functools
import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import can
import cantools

DBC_PATH = Path(__file__).with_name("spacecraft.dbc")
FRAME_BYTES = 8
COUNTER_MODULO = 16
MAX_COUNTER_JUMP = 8  # a larger jump is taken as a stale (old, replayed) frame
E2E_SIGNALS = ("alive_counter", "crc")


def _crc8_table(polynomial: int) -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ polynomial) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


_J1850 = _crc8_table(0x1D)


def _crc_update(crc: int, data: bytes) -> int:
    for byte in data:
        crc = _J1850[crc ^ byte]
    return crc


def crc8_j1850(data: bytes) -> int:
    """CRC-8 SAE J1850: polynomial 0x1D, initial value 0xFF, final XOR 0xFF (table driven)."""
    return _crc_update(0xFF, data) ^ 0xFF


@functools.cache
def _after_id(frame_id: int) -> int:
    return _crc_update(0xFF, frame_id.to_bytes(2, "little"))


def frame_crc(frame_id: int, payload: bytes) -> int:
    """The CRC over the frame id (2 bytes, little endian) and bytes 0-6; the id part is computed once."""
    return _crc_update(_after_id(frame_id), payload[: FRAME_BYTES - 1]) ^ 0xFF


class Frame(can.Message):
    """A can.Message whose deep copy (python-can's virtual bus makes one per receiver) copies the data
    bytes directly instead of through the generic reduce protocol: the same copy at a third of the cost."""

    __slots__ = ()

    def __deepcopy__(self, memo: dict | None) -> can.Message:
        return can.Message(timestamp=self.timestamp, arbitration_id=self.arbitration_id,
                           is_extended_id=self.is_extended_id, is_remote_frame=self.is_remote_frame,
                           is_error_frame=self.is_error_frame, channel=copy.deepcopy(self.channel, memo),
                           dlc=self.dlc, data=bytearray(self.data), is_fd=self.is_fd, is_rx=self.is_rx,
                           bitrate_switch=self.bitrate_switch, error_state_indicator=self.error_state_indicator)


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


class Codec:
    """One node's view of the bus protocol: it stamps counters on what it sends and checks what it receives."""

    def __init__(self, dbc_path: Path = DBC_PATH) -> None:
        self.db = cantools.database.load_file(str(dbc_path))
        self._by_name = {m.name: m for m in self.db.messages}
        self._by_id = {m.frame_id: m for m in self.db.messages}
        self._ranges = {m.frame_id: tuple((s.name, s.minimum, s.maximum) for s in m.signals
                                          if s.name not in E2E_SIGNALS) for m in self.db.messages}
        self._tx_counter: Counter = Counter()
        self._rx_counter: dict[int, int] = {}
        self.last_encoded: dict[str, can.Message] = {}
        self.rejected = RejectionLog()
        self.clamped: Counter = Counter()  # signal name: values sent at a range limit (encode with clamp)

    def sent_by(self, node: str) -> frozenset[int]:
        """The frame ids the DBC gives to `node` (RIG or AUTOPILOT) to send."""
        return frozenset(m.frame_id for m in self.db.messages if node in m.senders)

    def encode(self, name: str, signals: dict[str, float], clamp: bool = False) -> can.Message:
        """A frame with the next alive counter and its CRC. Values outside the DBC range raise, or with
        clamp are sent at the range limit and counted in `clamped`."""
        message = self._by_name[name]
        values = {"alive_counter": self._tx_counter[name] % COUNTER_MODULO, "crc": 0}
        for signal, minimum, maximum in self._ranges[message.frame_id]:
            value = float(signals[signal])
            if not minimum <= value <= maximum:  # what cantools' strict mode checks, once
                if not clamp or math.isnan(value):
                    raise cantools.database.EncodeError(f"{name}: {signal} = {value} is outside "
                                                        f"[{minimum}, {maximum}]")
                value = min(max(value, minimum), maximum)
                self.clamped[signal] += 1
            values[signal] = value
        payload = message.encode(values, scaling=True, padding=False, strict=False)
        payload = payload[: FRAME_BYTES - 1] + bytes([frame_crc(message.frame_id, payload)])
        self._tx_counter[name] += 1
        self.last_encoded[name] = Frame(arbitration_id=message.frame_id, data=payload, is_extended_id=False)
        return self.last_encoded[name]

    def decode(self, message: can.Message) -> Decoded | None:
        """The frame's physical signals, or None (counted with its reason) if it must be rejected."""
        reason = self._check(message)
        if reason is None:
            definition = self._by_id[message.arbitration_id]
            signals = definition.decode(bytes(message.data), decode_choices=False, scaling=True)
            bad = [name for name, minimum, maximum in self._ranges[definition.frame_id]
                   if not (math.isfinite(signals[name]) and minimum - 1e-9 <= signals[name] <= maximum + 1e-9)]
            if not bad:
                return Decoded(definition.name, signals, message)
            reason = f"out of range: {', '.join(bad)}"
        self.rejected.add(reason, message)
        return None

    def _check(self, message: can.Message) -> str | None:
        if message.is_error_frame or message.is_remote_frame or message.is_extended_id:
            return "not a classic data frame"
        if message.arbitration_id not in self._by_id:
            return "unknown id"
        if len(message.data) != FRAME_BYTES or message.dlc != FRAME_BYTES:
            return f"wrong length {len(message.data)}"
        if message.data[FRAME_BYTES - 1] != frame_crc(message.arbitration_id, message.data):
            return "bad CRC"
        counter = message.data[6] >> 4  # alive_counter occupies bits 52-55
        last = self._rx_counter.get(message.arbitration_id)
        if last is not None:
            jump = (counter - last) % COUNTER_MODULO
            if jump == 0:
                return "repeated counter"
            if jump > MAX_COUNTER_JUMP:
                return "stale counter"
        self._rx_counter[message.arbitration_id] = counter
        return None
