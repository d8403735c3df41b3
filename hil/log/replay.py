"""Replay of a recorded run: frames back onto a bus with their timing, and the firmware regression
check that feeds a fresh autopilot the recorded inputs and compares its commands bit for bit."""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import can
import cantools

from hil.flight.node import AutopilotNode, autopilot_config
from hil.icd.codec import DBC_PATH
from hil.log.reader import LogError, RunLog, to_can_message
from hil.scenario import ScenarioError, load_scenario


def play(frames: Iterable[dict], bus: can.BusABC, speed: float | None = 1.0,
         progress: Callable[[int], None] | None = None) -> int:
    """Send frames with their recorded spacing divided by `speed` (None: as fast as possible)."""
    sent = 0
    start = first = None
    for frame in frames:
        message = to_can_message(frame)
        if speed is not None:
            if start is None:
                start, first = time.perf_counter(), message.timestamp
            pause = start + (message.timestamp - first) / speed - time.perf_counter()
            if pause > 0:
                time.sleep(pause)
        bus.send(message)
        sent += 1
        if progress:
            progress(sent)
    return sent


@dataclass(frozen=True)
class Difference:
    index: int  # position among the autopilot's command frames
    time: float  # s since the first recorded frame
    frame: str
    signal: str
    recorded: object
    replayed: object

    def __str__(self) -> str:
        return (f"first difference at t = {self.time:.3f} s, autopilot frame #{self.index} {self.frame}: "
                f"{self.signal} recorded {self.recorded}, replayed {self.replayed}")


def _describe(db: cantools.database.Database, recorded: can.Message | None, replayed: can.Message | None):
    """The first signal in which two frames differ, decoded through the DBC."""
    if recorded is None or replayed is None:
        return "frame", "none" if recorded is None else recorded, "none" if replayed is None else replayed
    if recorded.arbitration_id != replayed.arbitration_id:
        return "arbitration id", hex(recorded.arbitration_id), hex(replayed.arbitration_id)
    try:
        definition = db.get_message_by_frame_id(recorded.arbitration_id)
        a = definition.decode(bytes(recorded.data), decode_choices=False)
        b = definition.decode(bytes(replayed.data), decode_choices=False)
        for signal in definition.signals:
            if a[signal.name] != b[signal.name]:
                return signal.name, a[signal.name], b[signal.name]
    except (KeyError, ValueError, cantools.database.errors.DecodeError):
        pass
    return "data", bytes(recorded.data).hex(), bytes(replayed.data).hex()


def _layout(db: cantools.database.Database) -> set[tuple]:
    """What frames mean on the wire: ids, names and every signal's bits and scaling."""
    return {(m.frame_id, m.name, m.length, tuple((s.name, s.start, s.length, s.byte_order, s.is_signed, s.scale,
                                                   s.offset) for s in m.signals)) for m in db.messages}


def check_firmware(log: RunLog) -> tuple[int, Difference | None]:
    """Feed the recorded rig-side frames, in order, to a fresh autopilot node configured from the
    scenario attached to the log; compare each frame it sends with the recorded autopilot frames.
    Returns (frames compared, first difference or None). Stops where the recording's autopilot did."""
    if "scenario.toml" not in log.attachments:
        raise ScenarioError("the log has no scenario.toml attachment to configure the firmware from")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scenario.toml"
        path.write_bytes(log.attachments["scenario.toml"])
        scenario = load_scenario(path)
    db = cantools.database.load_file(str(DBC_PATH))
    if "spacecraft.dbc" in log.attachments:
        recorded_icd = cantools.database.load_string(log.attachments["spacecraft.dbc"].decode(), database_format="dbc")
        if _layout(recorded_icd) != _layout(db):
            raise LogError("the log was recorded with another ICD (its spacecraft.dbc lays frames out differently "
                           "from this bench's hil/spacecraft.dbc); check it with the bench version that recorded it")
    recorded = [f for f in log.frames if f["sender"] == "AUTOPILOT"]
    inputs = [f for f in log.frames if f["sender"] != "AUTOPILOT"]
    channel = f"check-firmware-{id(log)}"
    node_bus = can.Bus(interface="virtual", channel=channel)
    feeder = can.Bus(interface="virtual", channel=channel)
    node = AutopilotNode(node_bus, autopilot_config(scenario))
    t0 = log.frames[0]["timestamp"] if log.frames else 0.0
    compared = 0
    try:
        for frame in inputs:
            if compared >= len(recorded):
                break
            feeder.send(to_can_message(frame))
            node.handle(node_bus.recv(timeout=1.0))
            while compared < len(recorded) and (reply := feeder.recv(timeout=0)) is not None:
                want = to_can_message(recorded[compared])
                if (reply.arbitration_id, bytes(reply.data)) != (want.arbitration_id, bytes(want.data)):
                    name = db.get_message_by_frame_id(want.arbitration_id).name
                    signal, a, b = _describe(db, want, reply)
                    return compared, Difference(compared, recorded[compared]["timestamp"] - t0, name, signal, a, b)
                compared += 1
    finally:
        node_bus.shutdown()
        feeder.shutdown()
    if compared < len(recorded):
        signal, a, b = _describe(db, to_can_message(recorded[compared]), None)
        return compared, Difference(compared, recorded[compared]["timestamp"] - t0, "?", signal, a, b)
    return compared, None
