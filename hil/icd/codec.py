"""The protocol codec: every frame encoded and decoded from the one DBC (in C, from each frame's table out
of it, cantools' encoding to the bit: hil.icd.packing), with an E2E alive counter and CRC-8 SAE J1850 (as in
AUTOSAR E2E profile 1) checked on receive."""

from __future__ import annotations

import copy
from collections import Counter
from dataclasses import dataclass, field

import can

from hil.icd.database import frame_ids
from hil.icd.packing import BAD_CRC, FRAME_BYTES, frame_codes

COUNTER_MODULO = 16
MAX_COUNTER_JUMP = 8  # a larger jump is taken as a stale (old, replayed) frame


class Frame(can.Message):
    """A can.Message made and deep-copied (python-can's virtual bus makes a copy per receiver) by filling
    its slots directly: a frame the codec built or a Message already checked needs no pass through
    can.Message's constructor (0.16 us, not 0.37; a copy 0.2 us, not 1.2). The copy has the data bytes
    copied and shares a channel that cannot change (a name, a number or none) instead of copying it too."""

    __slots__ = ()

    @classmethod
    def data_frame(cls, arbitration_id: int, data: bytearray, timestamp: float) -> Frame:
        """A classic data frame with an 11-bit id, as `can.Message(timestamp=..., arbitration_id=...,
        data=..., is_extended_id=False)` makes it (`data` taken, not copied)."""
        new = object.__new__(cls)
        new.timestamp, new.arbitration_id, new.is_extended_id = timestamp, arbitration_id, False
        new.is_remote_frame = new.is_error_frame = new.is_fd = new.bitrate_switch = new.error_state_indicator = False
        new.channel, new.is_rx, new.data, new.dlc = None, True, data, len(data)
        return new

    def __deepcopy__(self, memo: dict | None) -> can.Message:
        new = object.__new__(can.Message)
        new.timestamp, new.arbitration_id, new.is_extended_id = self.timestamp, self.arbitration_id, self.is_extended_id
        new.is_remote_frame, new.is_error_frame, new.dlc = self.is_remote_frame, self.is_error_frame, self.dlc
        new.is_fd, new.is_rx, new.bitrate_switch = self.is_fd, self.is_rx, self.bitrate_switch
        new.error_state_indicator, new.data = self.error_state_indicator, bytearray(self.data)
        new.channel = self.channel if isinstance(self.channel, str | int | None) else copy.deepcopy(self.channel, memo)
        return new


class Decoded:
    """A frame accepted: its name, its signals' physical values and the frame itself (a slotted class, not
    a frozen dataclass: a third of its cost to make, once for every frame received)."""

    __slots__ = ("name", "signals", "message")

    def __init__(self, name: str, signals: dict[str, float], message: can.Message) -> None:
        self.name, self.signals, self.message = name, signals, message

    def __repr__(self) -> str:
        return f"Decoded({self.name!r}, {self.signals!r})"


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
    """One node's view of the bus protocol: it stamps counters on what it sends and checks what it
    receives. `node` (RIG or AUTOPILOT) names whose frames these are: an interface that echoes a node's
    own frames back (udp_multicast does) has them skipped, neither decoded nor counted."""

    def __init__(self, node: str | None = None) -> None:
        self._own_ids = frame_ids(node) if node else frozenset()
        self._codes = frame_codes()
        self._tx_counter: dict[str, int] = {}
        self._rx_counter: dict[int, int] = {}
        self.last_encoded: dict[str, can.Message] = {}
        self.rejected = RejectionLog()
        self.clamped: Counter = Counter()  # signal name: values sent at a range limit (encode with clamp)

    def encode(self, name: str, signals: dict[str, float], clamp: bool = False, timestamp: float = 0.0) -> Frame:
        """A frame with the next alive counter and its CRC. Values outside the DBC range raise, or with
        clamp are sent at the range limit and counted in `clamped`."""
        code = self._codes[name]
        count = self._tx_counter.get(name, 0)
        frame = Frame.data_frame(code.frame_id, code.encode(signals, count % COUNTER_MODULO, clamp, self.clamped),
                                 timestamp)
        self._tx_counter[name] = count + 1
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
        """The frame's physical signals, or why it must be rejected (not counted). A frame that passes
        the E2E checks has its counter taken as the latest seen for its id, even if a value is then out of
        range."""
        if message.is_error_frame or message.is_remote_frame or message.is_extended_id or message.is_fd:
            return "not a classic data frame"
        frame_id, data = message.arbitration_id, message.data
        code = self._codes.get(frame_id)
        if code is None:
            return "unknown id"
        if len(data) != FRAME_BYTES or message.dlc != FRAME_BYTES:
            return f"wrong length {len(data)}"
        values = code.decode(data)  # as cantools decodes it, the CRC checked first
        if values is BAD_CRC:
            return BAD_CRC
        counter = data[6] >> 4  # the alive counter occupies bits 52-55 of every frame
        last = self._rx_counter.get(frame_id)
        if last is not None:
            jump = (counter - last) % COUNTER_MODULO
            if jump == 0:
                return "repeated counter"
            if jump > MAX_COUNTER_JUMP:
                return "stale counter"
        self._rx_counter[frame_id] = counter
        if isinstance(values, str):
            return values
        return Decoded(code.name, values, message)
