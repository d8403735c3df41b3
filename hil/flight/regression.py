"""The firmware regression check: feed a fresh autopilot node the rig-side frames of a recorded run, in
order, and compare every frame it sends with the recorded autopilot frames, bit for bit (all but the
frames that measure the machine: the execution-time monitor's, which differ run to run)."""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass

import can
import cantools

from hil.flight.config import autopilot_config
from hil.flight.node import AutopilotNode
from hil.icd.bus import close_bus, drain, virtual_config
from hil.icd.database import AUTOPILOT, database, frame_ids, machine_frame_ids
from hil.log.reader import RunLog
from hil.log.record import LogError
from hil.scenario.messages import ScenarioError
from hil.scenario.schema import Scenario, parse_scenario


@dataclass(frozen=True)
class Difference:
    index: int  # position among the autopilot's frames
    time: float  # s since the first recorded frame
    frame: str
    signal: str
    recorded: object
    replayed: object

    def __str__(self) -> str:
        return (f"first difference at t = {self.time:.3f} s, autopilot frame #{self.index} {self.frame}: "
                f"{self.signal} recorded {self.recorded}, replayed {self.replayed}")


def _describe(recorded: can.Message | None, replayed: can.Message | None) -> tuple[str, object, object]:
    """The first signal in which two frames differ, decoded through the DBC."""
    if recorded is None or replayed is None:
        return "frame", "none" if recorded is None else recorded, "none" if replayed is None else replayed
    if recorded.arbitration_id != replayed.arbitration_id:
        return "arbitration id", hex(recorded.arbitration_id), hex(replayed.arbitration_id)
    try:
        definition = database().get_message_by_frame_id(recorded.arbitration_id)
        a = definition.decode(bytes(recorded.data), decode_choices=False)
        b = definition.decode(bytes(replayed.data), decode_choices=False)
        for signal in definition.signals:
            if a[signal.name] != b[signal.name]:  # type: ignore[call-overload]
                return signal.name, a[signal.name], b[signal.name]  # type: ignore[call-overload]
    except (KeyError, ValueError, cantools.database.errors.DecodeError):
        pass
    return "data", bytes(recorded.data).hex(), bytes(replayed.data).hex()


def _layout(db: cantools.database.can.Database) -> set[tuple]:
    """What frames mean on the wire: ids, names and every signal's bits and scaling."""
    return {(m.frame_id, m.name, m.length, tuple((s.name, s.start, s.length, s.byte_order, s.is_signed, s.scale,
                                                   s.offset) for s in m.signals)) for m in db.messages}


def recorded_scenario(log: RunLog) -> Scenario:
    """The scenario the run was flown with, from the log's attachments."""
    try:
        if "scenario.json" in log.attachments:
            data = json.loads(log.attachments["scenario.json"])
        elif "scenario.toml" in log.attachments:
            data = tomllib.loads(log.attachments["scenario.toml"].decode("utf-8"))
            data.setdefault("name", log.metadata.get("scenario", "recorded"))
        else:
            raise ScenarioError(f"{log.path}: the log has no scenario attachment to configure the firmware from")
    except (ValueError, UnicodeDecodeError) as error:
        raise LogError(f"{log.path}: its scenario attachment is not readable ({type(error).__name__})") from None
    return parse_scenario(data, f"{log.path} (its scenario attachment)")


def _check_icd(log: RunLog) -> None:
    if "spacecraft.dbc" not in log.attachments:
        return
    try:
        recorded_icd = cantools.database.load_string(log.attachments["spacecraft.dbc"].decode(), database_format="dbc")
        # the same where the recording has frames: an ICD that only gained frames since (the telecommands) still
        # means on the wire what the recorded frames meant
        same = _layout(recorded_icd) <= _layout(database())  # type: ignore[arg-type]
    except Exception as error:  # cantools raises many kinds on a damaged DBC
        raise LogError(f"{log.path}: its spacecraft.dbc attachment is not a readable DBC ({type(error).__name__})") \
            from None
    if not same:
        raise LogError(f"{log.path}: recorded with another ICD (its spacecraft.dbc lays frames out differently from "
                       "this bench's, beyond the frames added since); check it with the bench version that recorded it")


def check_firmware(log: RunLog, on_bus: list[can.Message] | None = None) -> tuple[int, Difference | None]:
    """Returns (autopilot frames compared, first difference or None). Stops where the recorded autopilot did.
    A log with no autopilot frames is refused: there is nothing to compare. `on_bus`, when given, gets
    every frame of the check as the bus carried it: each recorded input, then the fresh autopilot's
    answers, stamped with the time of the recorded frame each stands for (its execution-time frames with
    the input's)."""
    scenario = recorded_scenario(log)
    _check_icd(log)
    autopilot, machine = frame_ids(AUTOPILOT), machine_frame_ids()
    recorded = [f for f in log.frames if f.arbitration_id in autopilot - machine]
    if not recorded:
        raise LogError(f"{log.path}: holds no autopilot frames, so there is nothing to check the firmware against")
    inputs = [f for f in log.frames if f.arbitration_id not in autopilot]
    config = virtual_config()
    node_bus, feeder = can.Bus(**config), can.Bus(**config)
    node = AutopilotNode(node_bus, autopilot_config(scenario))
    t0 = log.frames[0].timestamp
    compared = 0
    try:
        for fed, frame in enumerate(inputs):
            if compared >= len(recorded):
                if on_bus is not None:  # the rig's side after the recorded autopilot's last frame, as recorded
                    on_bus.extend(inputs[fed:])
                break
            feeder.send(frame)
            if on_bus is not None:
                on_bus.append(frame)
            drain(node_bus, node.handle)
            while compared < len(recorded) and (reply := feeder.recv(timeout=0)) is not None:
                if reply.arbitration_id in machine:
                    if on_bus is not None:
                        on_bus.append(_stamped(reply, frame.timestamp))
                    continue
                want = recorded[compared]
                if on_bus is not None:
                    on_bus.append(_stamped(reply, want.timestamp))
                if (reply.arbitration_id, bytes(reply.data)) != (want.arbitration_id, bytes(want.data)):
                    name = database().get_message_by_frame_id(want.arbitration_id).name
                    signal, a, b = _describe(want, reply)
                    return compared, Difference(compared, want.timestamp - t0, name, signal, a, b)
                compared += 1
    finally:
        close_bus(node_bus)
        close_bus(feeder)
    if compared < len(recorded):
        signal, a, b = _describe(recorded[compared], None)
        return compared, Difference(compared, recorded[compared].timestamp - t0, "?", signal, a, b)
    return compared, None


def _stamped(frame: can.Message, timestamp: float) -> can.Message:
    return can.Message(timestamp=timestamp, arbitration_id=frame.arbitration_id, is_extended_id=frame.is_extended_id,
                       dlc=frame.dlc, data=bytes(frame.data), channel=frame.channel)


def replayed_log(log: RunLog, on_bus: list[can.Message]) -> bytes:
    """The check as a log `hil compare` reads beside the recording: the frames of the check as the bus
    carried them, the recording's plant truth (the rig's side is the recording's), metadata and
    attachments."""
    from hil.log.memory import MemoryRecorder

    recorder = MemoryRecorder(log.records, log.attachments)
    for frame in on_bus:
        recorder.on_message_received(frame)
    epoch = int(log.metadata.get("epoch_ns", "0")) / 1e9
    for payload in log.truth:
        recorder.write_truth(epoch + payload["time"], payload)
    return recorder.log()
