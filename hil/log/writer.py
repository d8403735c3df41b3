"""MCAP recorder: a third node on the bus logging every frame raw and decoded, plus plant truth from the rig.
JSON messages with JSON-schema channels, so Foxglove opens the file. It is a python-can MessageWriter,
registered for the `.mcap` suffix, so `python -m can.logger -f run.mcap` writes the same format.

Chunks are small and each is flushed to the file as soon as it is complete, so a killed process loses at
most the chunk being filled."""

from __future__ import annotations

import json
import threading
from pathlib import Path

import can
import cantools
import numpy as np
from can.io.generic import MessageWriter
from mcap.writer import CompressionType, Writer

from hil.icd.codec import DBC_PATH

FRAME_SCHEMA = {"type": "object", "properties": {
    "timestamp": {"type": "number"}, "arbitration_id": {"type": "integer"}, "is_extended_id": {"type": "boolean"},
    "is_fd": {"type": "boolean"}, "is_remote_frame": {"type": "boolean"}, "is_error_frame": {"type": "boolean"},
    "dlc": {"type": "integer"}, "data": {"type": "string", "contentEncoding": "base16"}, "channel": {"type": "string"},
    "sender": {"type": "string"}}}
TRUTH_FIELDS = ("beta", "omega", "Omega", "tau", "i_motor", "h_body", "h_inertial", "V_applied", "voltage_command",
                "external_torque")


CHUNK_BYTES = 16 * 1024


def frame_record(msg: can.Message) -> tuple:
    """What the log keeps of a frame, as a plain tuple (cheap to hand to the writer process)."""
    return (msg.timestamp, msg.arbitration_id, msg.is_extended_id, msg.is_fd, msg.is_remote_frame,
            msg.is_error_frame, msg.dlc, bytes(msg.data), str(msg.channel))


def truth_payload(sample, voltage_command, external_torque) -> dict:
    """The /plant/state message for one plant sample."""
    payload = {"time": sample.time, "saturated": list(sample.saturated),
               "voltage_command": np.asarray(voltage_command, float).tolist(),
               "external_torque": np.asarray(external_torque, float).tolist()}
    for name in TRUTH_FIELDS[:8]:
        payload[name] = np.asarray(getattr(sample, name), float).tolist()
    return payload


class Recorder(MessageWriter):
    def __init__(self, file: str | Path, metadata: dict[str, str] | None = None,
                 attachments: dict[str, Path] | None = None, **_python_can_options: object) -> None:
        self.path = Path(file)
        self._file = open(self.path, "wb")  # noqa: SIM115 (closed in stop)
        self._writer = Writer(self._file, chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="spacecraft-hil")
        self._lock = threading.Lock()
        self.frames = 0
        self.db = cantools.database.load_file(str(DBC_PATH))
        self._senders = {m.frame_id: (m.senders[0] if m.senders else "unknown") for m in self.db.messages}
        self._channels: dict[str, int] = {}
        self._frame_channel = self._channel("/can/frames", "can.Frame", FRAME_SCHEMA)
        self._truth_channel = self._channel("/plant/state", "plant.State", {"type": "object", "properties": {
            "time": {"type": "number"}, **{f: {"type": "array", "items": {"type": "number"}} for f in TRUTH_FIELDS},
            "saturated": {"type": "array", "items": {"type": "boolean"}}}})
        for message in self.db.messages:
            self._channels[message.name] = self._channel(f"/can/{message.name}", f"can.{message.name}", {
                "type": "object", "properties": {s.name: {"type": "number", "description": s.unit or ""}
                                                 for s in message.signals}})
        self._writer.add_metadata("run", metadata or {"source": "python-can logger"})
        for name, attachment in (attachments or {}).items():
            self._writer.add_attachment(log_time=0, create_time=0, name=name, media_type="text/plain",
                                        data=attachment.read_bytes())

    def _channel(self, topic: str, schema_name: str, schema: dict) -> int:
        schema_id = self._writer.register_schema(schema_name, "jsonschema", json.dumps(schema).encode())
        return self._writer.register_channel(topic, "json", schema_id)

    def _write(self, channel: int, time_s: float, payload: dict) -> None:
        stamp = int(time_s * 1e9)
        self._writer.add_message(channel, log_time=stamp, publish_time=stamp, data=json.dumps(payload).encode())
        self._file.flush()  # a chunk the writer just completed reaches the disk now, not at the next 8 KB

    def on_message_received(self, msg: can.Message) -> None:
        self.write_frame(*frame_record(msg))

    def write_frame(self, timestamp: float, arbitration_id: int, is_extended_id: bool, is_fd: bool,
                    is_remote_frame: bool, is_error_frame: bool, dlc: int, data: bytes, channel: str) -> None:
        """One frame, raw on /can/frames and decoded on /can/<MessageName>; the fields of `frame_record`."""
        with self._lock:
            self.frames += 1
            self._write(self._frame_channel, timestamp, {
                "timestamp": timestamp, "arbitration_id": arbitration_id, "is_extended_id": is_extended_id,
                "is_fd": is_fd, "is_remote_frame": is_remote_frame, "is_error_frame": is_error_frame,
                "dlc": dlc, "data": data.hex(), "channel": channel,
                "sender": self._senders.get(arbitration_id, "unknown")})
            try:
                definition = self.db.get_message_by_frame_id(arbitration_id)
                signals = definition.decode(data, decode_choices=False)
            except (KeyError, ValueError, cantools.database.errors.DecodeError):
                return  # logged raw; not decodable
            self._write(self._channels[definition.name], timestamp, {k: float(v) for k, v in signals.items()})

    def write_truth(self, time_s: float, sample, voltage_command, external_torque) -> None:
        self.write_truth_payload(time_s, truth_payload(sample, voltage_command, external_torque))

    def write_truth_payload(self, time_s: float, payload: dict) -> None:
        with self._lock:
            self._write(self._truth_channel, time_s, payload)

    def stop(self) -> None:
        """Finish the file (python-can's Notifier calls this when it stops); safe to call twice."""
        with self._lock:
            if not self._file.closed:
                self._writer.finish()
                self._file.close()
