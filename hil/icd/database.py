"""The interface control document, `spacecraft.dbc`, loaded once: who sends which frame each control
cycle, the protocol frames the nodes act on, and what the frames cost the bus."""

from __future__ import annotations

import functools
import typing
from importlib.resources import files
from pathlib import Path

import cantools
from cantools.database.can import Database, Message

DBC_PATH = Path(str(files("hil.icd") / "spacecraft.dbc"))
RIG, AUTOPILOT, GROUND = "RIG", "AUTOPILOT", "GROUND"
SYNC, RIG_STATUS, WHEEL_CMD, AP_STATUS, AP_TIMING = "SYNC", "RIG_STATUS", "WHEEL_CMD", "AP_STATUS", "AP_TIMING"
ONLY_WITH_A_FIX = "CyclicIfActive"  # GenMsgSendType of the frames sent only when the star tracker sampled
ON_EVENT = "OnEvent"  # GenMsgSendType of the frames sent when something happens (telecommands and their answers)
TELECOMMANDS = ("TC_SLEW_1", "TC_SLEW_2", "TC_MODE")
TC_ACK = "TC_ACK"
E2E_SUFFIXES = ("_counter", "_crc")
# An 8-byte classic frame with an 11-bit id: 44 bits of framing + 64 of data, worst-case bit stuffing of the
# 98 bits that are stuffed, and the 3-bit interframe space.
FRAME_BITS_WORST = 8 * 8 + 44 + (34 + 8 * 8 - 1) // 4 + 3


@functools.cache
def database() -> Database:
    db = cantools.database.load_file(str(DBC_PATH))
    assert isinstance(db, Database)
    return db


def message(name: str) -> Message:
    return database().get_message_by_name(name)


@functools.cache
def mode_numbers() -> dict[str, int]:
    """The flight modes by name, as AP_STATUS.mode numbers them in the ICD's value table."""
    choices = message(AP_STATUS).get_signal_by_name("mode").choices
    return {str(text): int(value) for value, text in (choices or {}).items()}


@functools.cache
def answer_results() -> dict[str, int]:
    """A telecommand's answers by name, as TC_ACK.result numbers them in the ICD's value table."""
    choices = message(TC_ACK).get_signal_by_name("result").choices
    return {str(text): int(value) for value, text in (choices or {}).items()}


def mode_number(name: str) -> int:
    """The AP_STATUS.mode value of a flight mode."""
    return mode_numbers()[name]


def sent_by(node: str) -> tuple[Message, ...]:
    """The frames the ICD gives `node` (RIG, AUTOPILOT or GROUND) to send, in DBC order."""
    return tuple(m for m in database().messages if node in m.senders)


def frame_ids(node: str) -> frozenset[int]:
    return frozenset(m.frame_id for m in sent_by(node))


@functools.cache
def machine_frame_ids() -> frozenset[int]:
    """Frames whose content measures the machine (the execution-time monitor): the same run on another
    machine, or again, differs there; runs are compared bit for bit on every other frame."""
    return frozenset(m.frame_id for m in database().messages
                     if m.dbc is not None and "MeasuresTheMachine" in m.dbc.attributes
                     and m.dbc.attributes["MeasuresTheMachine"].value)


def sender_of(frame_id: int) -> str:
    """The node the ICD gives a frame id to, or "unknown"."""
    return _senders().get(frame_id, "unknown")


@functools.cache
def _senders() -> dict[int, str]:
    return {m.frame_id: m.senders[0] for m in database().messages if m.senders}


def sensor_frames() -> tuple[str, ...]:
    """What the rig sends before SYNC each cycle: the sensor readings the autopilot acts on."""
    return tuple(m.name for m in sent_by(RIG) if m.name not in (SYNC, RIG_STATUS))


def frames_per_cycle(node: str, star_tracker_fix: bool) -> int:
    """Frames `node` sends in every control cycle; the attitude frames only in a cycle with a fresh fix (a
    frame sent on an event, a telecommand's answer, is not counted)."""
    return sum(1 for m in sent_by(node)
               if m.send_type != ON_EVENT and (star_tracker_fix or m.send_type != ONLY_WITH_A_FIX))


def signals(m: Message, data: bytes) -> dict[str, float]:
    """A frame's signals decoded, scaled, as numbers (the value tables' names left for display)."""
    return typing.cast(dict[str, float], m.decode(data, decode_choices=False, scaling=True))


def payload_signals(m: Message) -> tuple[str, ...]:
    """The signals a frame carries for its receiver: all but its E2E counter and CRC."""
    return tuple(s.name for s in m.signals if not s.name.endswith(E2E_SUFFIXES))


def frame_seconds(bitrate: int) -> float:
    """How long one worst-case frame occupies the bus."""
    return FRAME_BITS_WORST / bitrate


def bus_load_percent(frames: int, seconds: float, bitrate: int) -> float:
    """Share of the bus the frames take over `seconds`, counting each at worst-case stuffing."""
    return 100.0 * frames * frame_seconds(bitrate) / seconds if seconds > 0 else 0.0
