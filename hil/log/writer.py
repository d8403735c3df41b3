"""The MCAP log writer, a python-can log format registered for the `.mcap` suffix (so `python -m
can.logger -f x.mcap`, `can.Logger`, logconvert and the size-rotating logger write it). Every frame goes
raw to /can/frames; a frame of the ICD also goes decoded to /can/<MESSAGE> when the E2E checks accept it,
and to /can/rejected with the reason when they do not. The bench adds plant truth (/plant/state), the
attitude as a foxglove.FrameTransform (/plant/attitude) and events as foxglove.Log (/events).

JSON with JSON schemas for the bench's own types; the foxglove-sdk's protobuf schemas for the
well-known ones, so Foxglove plots, lists and draws them; with a live server (hil.log.live) each
message is served as it is written, the same bytes on the same topic. Chunks are small and each is flushed to the
file as soon as it is complete: a killed writer loses at most the chunk being filled.

Append mode: MCAP cannot be appended to in place (its summary and footer end the file), so an append
copies the existing log into a new file beside it, goes on writing there, and replaces the old file
when stopped; killed on the way, the old file is left as it was."""

from __future__ import annotations

import json
import os
import threading
import time
import typing
from collections.abc import Callable, Mapping
from importlib.metadata import version
from pathlib import Path
from typing import Any, BinaryIO

import can
from can.io.generic import BinaryIOMessageWriter
from foxglove.messages import FrameTransform, Log, LogLevel, Quaternion, Timestamp, Vector3
from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.writer import CompressionType, Writer

from hil.icd.codec import Codec, Decoded
from hil.icd.database import database
from hil.log import record
from hil.log.live import LiveServer
from hil.log.reader import Records
from hil.log.record import ATTITUDE, EVENTS, FRAMES, REJECTED, TRUTH, log_time

CHUNK_BYTES = 16 * 1024
MEDIA_TYPES = {".dbc": "text/x-dbc", ".xml": "application/xml", ".toml": "application/toml",
               ".json": "application/json"}
LEVELS = {"info": LogLevel.Info, "warning": LogLevel.Warning, "error": LogLevel.Error}
TRUTH_VECTORS = ("omega", "Omega", "tau", "i_motor", "h_body", "h_inertial", "V_applied", "gyro_bias",
                 "voltage_command", "external_torque")
TRUTH_SCHEMA = {"type": "object", "title": "plant.State", "properties": {
    "time": {"type": "number", "description": "s, simulated"},
    "beta": {"type": "array", "items": {"type": "number"}, "description": "attitude quaternion, scalar first"},
    "gamma": {"type": "array", "items": {"type": "number"}, "description": "reduced attitude relative to the target"},
    **{name: {"type": "array", "items": {"type": "number"}} for name in TRUTH_VECTORS},
    "saturated": {"type": "array", "items": {"type": "boolean"}}}}
_NUMBERS = {"type": "array", "items": {"type": "number"}}
RECORD_SCHEMAS = {  # the bench's other JSON topics: each record's schema
    record.ESTIMATE: {"type": "object", "title": "flight.Estimate", "properties": {
        "time": {"type": "number", "description": "s, simulated: the control cycle the estimate is for"},
        "attitude": {**_NUMBERS, "description": "the estimator's quaternion, inertial to body, scalar first"},
        "bias": {**_NUMBERS, "description": "rad/s, the gyro bias estimated"},
        "attitude_3sigma": {**_NUMBERS, "description": "rad, per body axis"},
        "bias_3sigma": {**_NUMBERS, "description": "rad/s, per axis"},
        "fixes_rejected": {"type": "integer", "description": "star-tracker fixes the gate refused so far"}}},
    record.ESTIMATION_ERROR: {"type": "object", "title": "bench.EstimationError", "properties": {
        "time": {"type": "number", "description": "s, simulated"},
        "attitude": {**_NUMBERS, "description": "rad, the rotation from the estimate to the truth, body axes"},
        "attitude_norm": {"type": "number", "description": "rad"},
        "attitude_3sigma": {**_NUMBERS, "description": "rad, the estimator's own bound, for the plot"},
        "bias": {**_NUMBERS, "description": "rad/s, the true bias less the estimate"},
        "bias_3sigma": {**_NUMBERS, "description": "rad/s"},
        "nees": {"type": "number", "description": "the attitude error's normalised squared size (3 degrees of "
                                                  "freedom, the estimator's per-axis sigmas)"}}},
    record.REQUIREMENT_WINDOWS: {"type": "object", "title": "bench.RequirementWindow", "properties": {
        "id": {"type": "string", "description": "the requirement's number"},
        "text": {"type": "string"},
        "quantity": {"type": "string"},
        "state": {"type": "string", "description": "open (the run entered the window) or closed (it left it)"},
        "start": {"type": "number", "description": "s, simulated"},
        "end": {"type": "number", "description": "s, simulated; the run's end for a window open to it"}}},
}
REJECTED_SCHEMA = {"type": "object", "title": "can.Rejected", "properties": {
    "timestamp": {"type": "number"}, "arbitration_id": {"type": "integer"}, "name": {"type": "string"},
    "reason": {"type": "string"}, "data": {"type": "string", "contentEncoding": "base64"}}}


def _signal_schema(message: Any) -> dict:
    properties = {}
    for s in message.signals:
        whole = not s.is_float and float(s.scale).is_integer() and float(s.offset).is_integer()
        described = " ".join(filter(None, [s.unit and f"[{s.unit}]", s.comment]))
        if s.choices:
            described += " (" + ", ".join(f"{k} {v}" for k, v in s.choices.items()) + ")"
        properties[s.name] = {"type": "integer" if whole else "number", "description": described}
    return {"type": "object", "title": f"can.{message.name}", "properties": properties}


class McapWriter(BinaryIOMessageWriter):
    def __init__(self, file: str | os.PathLike | BinaryIO, append: bool = False,
                 metadata: Mapping[str, Mapping[str, str]] | None = None,
                 attachments: Mapping[str, bytes] | None = None, live: LiveServer | None = None,
                 **_python_can_options: object) -> None:
        self._target: Path | None = None
        self._live = live  # served every message as it is written, when given (hil.log.live)
        self._topics: dict[int, tuple[str, str, str, bytes]] = {}  # a channel's topic, schema name, encoding, schema
        if append and isinstance(file, str | os.PathLike) and Path(file).exists() and Path(file).stat().st_size:
            self._target = Path(file)
            file = self._target.with_name(f".{self._target.name}.appending")
        super().__init__(file, mode="wb")
        self._writer = Writer(typing.cast(BinaryIO, self.file), chunk_size=CHUNK_BYTES,
                              compression=CompressionType.ZSTD, enable_data_crcs=True)  # damage shows on reading
        self._writer.start(profile="", library=f"spacecraft-hil {version('spacecraft-hil')}")
        self._lock = threading.Lock()
        self._channels: dict[str, int] = {}
        self._codec = Codec()
        self._icd_ids = frozenset(m.frame_id for m in database().messages)
        self._stopped = False
        self.frames = 0
        if self._target is not None:
            self._copy(self._target)
        if live is not None:  # a run's events come at its end, too late for a client to subscribe then
            self._foxglove_channel(EVENTS, Log)
        for name, values in (metadata or {"run": {"source": "python-can logger"}}).items():
            self._writer.add_metadata(name, dict(values))
        for name, data in (attachments or {}).items():
            self._writer.add_attachment(log_time=0, create_time=time.time_ns(), name=name,
                                        media_type=MEDIA_TYPES.get(Path(name).suffix, "application/octet-stream"),
                                        data=data)

    def _channel(self, topic: str, schema_name: str, encoding: str, schema: bytes) -> int:
        if topic not in self._channels:
            schema_id = self._writer.register_schema(schema_name, "jsonschema" if encoding == "json" else encoding,
                                                     schema)
            self._channels[topic] = self._writer.register_channel(topic, encoding, schema_id)
            self._topics[self._channels[topic]] = (topic, schema_name, encoding, schema)
            if self._live is not None:
                self._live.advertise(topic, schema_name, encoding, schema)
        return self._channels[topic]

    def _json_channel(self, topic: str, schema: Callable[[], dict]) -> int:
        if topic not in self._channels:
            kind = schema()
            return self._channel(topic, kind["title"], "json", json.dumps(kind).encode())
        return self._channels[topic]

    def _write(self, channel: int, stamp: int, data: bytes, published: int | None = None) -> None:
        self._writer.add_message(channel, log_time=stamp, publish_time=time.time_ns() if published is None
                                 else published, data=data)
        self.file.flush()  # a chunk the writer just completed reaches the disk now, not at the next 8 KB
        if self._live is not None:
            self._live.publish(*self._topics[channel], stamp, data)

    def on_message_received(self, msg: can.Message) -> None:
        self.write_frame(record.values(msg))

    def write_frame(self, values: tuple, published: int | None = None) -> None:
        """One frame given as `record.values(message)`: raw on /can/frames, decoded on its own topic or
        on /can/rejected."""
        frame = record.Values(*values)
        stamp = log_time(frame.timestamp)  # a timestamp that cannot be a log time is refused here
        fields = record.record(frame)
        with self._lock:
            self.frames += 1
            self._write(self._json_channel(FRAMES, lambda: record.SCHEMA), stamp, json.dumps(fields).encode(),
                        published)
            if frame.arbitration_id not in self._icd_ids or frame.is_extended_id:
                return  # not a frame of this ICD: kept raw only
            decoded = self._codec.explain(frame)  # type: ignore[arg-type]
            if isinstance(decoded, Decoded):
                definition = database().get_message_by_name(decoded.name)
                channel = self._json_channel(f"/can/{decoded.name}", lambda: _signal_schema(definition))
                self._write(channel, stamp, json.dumps(decoded.signals).encode(), published)
            else:
                name = database().get_message_by_frame_id(frame.arbitration_id).name
                self._write(self._json_channel(REJECTED, lambda: REJECTED_SCHEMA), stamp, json.dumps({
                    "timestamp": frame.timestamp, "arbitration_id": frame.arbitration_id, "name": name,
                    "reason": decoded, "data": fields["data"]}).encode(), published)

    def write_truth(self, stamp_s: float, payload: dict) -> None:
        """A plant truth record (/plant/state) and the attitude it holds as inertial -> body (/plant/attitude)."""
        stamp = log_time(stamp_s)
        b0, b1, b2, b3 = payload["beta"]
        transform = FrameTransform(timestamp=_timestamp(stamp), parent_frame_id="inertial", child_frame_id="body",
                                   translation=Vector3(x=0.0, y=0.0, z=0.0),
                                   rotation=Quaternion(x=b1, y=b2, z=b3, w=b0))
        with self._lock:
            self._write(self._json_channel(TRUTH, lambda: TRUTH_SCHEMA), stamp, json.dumps(payload).encode())
            self._write(self._foxglove_channel(ATTITUDE, FrameTransform), stamp, transform.encode())

    def write_item(self, kind: int, *item: object) -> None:
        """An item handed over as (kind, *arguments), a kind of hil.log.record."""
        {record.FRAME: self.write_frame, record.TRUTH_ITEM: self.write_truth, record.RECORD: self.write_record,
         record.EVENT: self.write_event}[kind](*item)  # type: ignore[operator]

    def write_record(self, stamp_s: float, topic: str, payload: dict) -> None:
        """A JSON record on one of the bench's topics of RECORD_SCHEMAS."""
        stamp = log_time(stamp_s)
        with self._lock:
            self._write(self._json_channel(topic, lambda: RECORD_SCHEMAS[topic]), stamp, json.dumps(payload).encode())

    def write_event(self, stamp_s: float, level: str, source: str, text: str) -> None:
        """A mode transition, a fault, a watchdog trip: a foxglove.Log on /events."""
        stamp = log_time(stamp_s)
        event = Log(timestamp=_timestamp(stamp), level=LEVELS[level], message=text, name=source)
        with self._lock:
            self._write(self._foxglove_channel(EVENTS, Log), stamp, event.encode())

    def _foxglove_channel(self, topic: str, kind: type) -> int:
        schema = kind.get_schema()  # type: ignore[attr-defined]
        return self._channel(topic, schema.name, schema.encoding, schema.data)

    def _copy(self, path: Path) -> None:
        """The records of an existing log, for append mode; as much as is intact, if it was cut short."""
        schemas: dict[int, Schema] = {}
        channels: dict[int, int] = {}
        for item in Records(path):
            if isinstance(item, Schema):
                schemas[item.id] = item
            elif isinstance(item, Channel) and item.topic not in self._channels:
                schema = schemas.get(item.schema_id)
                encoding = schema.encoding if schema else ""
                schema_id = self._writer.register_schema(schema.name, encoding, schema.data) if schema else 0
                self._channels[item.topic] = self._writer.register_channel(item.topic, item.message_encoding,
                                                                           schema_id, dict(item.metadata))
                channels[item.id] = self._channels[item.topic]
            elif isinstance(item, Channel):
                channels[item.id] = self._channels[item.topic]
            elif isinstance(item, Message) and item.channel_id in channels:
                self._writer.add_message(channels[item.channel_id], item.log_time, item.data, item.publish_time,
                                         item.sequence)
                if channels[item.channel_id] == self._channels.get(FRAMES):
                    self.frames += 1
            elif isinstance(item, Attachment):
                self._writer.add_attachment(item.create_time, item.log_time, item.name, item.media_type, item.data)
            elif isinstance(item, Metadata):
                self._writer.add_metadata(item.name, dict(item.metadata))

    def stop(self) -> None:
        """Finish the file (python-can's Notifier calls this when it stops); safe to call twice."""
        with self._lock:
            if self._stopped:
                return
            self._stopped = True
            try:
                self._writer.finish()
            finally:
                self.file.close()
            if self._target is not None:
                os.replace(self._target.with_name(f".{self._target.name}.appending"), self._target)


def _timestamp(stamp_ns: int) -> Timestamp:
    return Timestamp(sec=stamp_ns // 1_000_000_000, nsec=stamp_ns % 1_000_000_000)


class SizedRotatingMcapLogger(can.SizedRotatingLogger):
    """python-can's size-rotating logger, admitting `.mcap`: python-can 4.6.1 lists the formats it rotates
    in a closed set (`_supported_formats`), so `python -m can.logger -s` refuses every plug-in format,
    whatever the plug-in does. The writer itself is a SizedMessageWriter: this is all it needs."""

    _supported_formats = {*can.SizedRotatingLogger._supported_formats, ".mcap"}
