"""Reading run.mcap: one pass over the records that survives a file cut short (a killed recorder), and a
python-can MessageReader registered for `.mcap`, so `can.LogReader` and `python -m can.player` read it."""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import can
from can.io.generic import MessageReader
from mcap.exceptions import McapError
from mcap.records import Attachment, Channel, Message, Metadata
from mcap.stream_reader import StreamReader


class LogError(ValueError):
    """A file that is not a run log; the message names it."""


@dataclass
class RunLog:
    frames: list[dict] = field(default_factory=list)  # /can/frames payloads, in order
    truth: list[dict] = field(default_factory=list)  # /plant/state payloads
    topic_counts: Counter = field(default_factory=Counter)
    attachments: dict[str, bytes] = field(default_factory=dict)
    metadata: dict[str, str] = field(default_factory=dict)
    complete: bool = True  # False when the file ends before its footer

    @property
    def duration(self) -> float:
        return self.frames[-1]["timestamp"] - self.frames[0]["timestamp"] if len(self.frames) > 1 else 0.0


def read_run(path: str | Path, topics: tuple[str, ...] = ("/can/frames", "/plant/state")) -> RunLog:
    log = RunLog()
    channels: dict[int, str] = {}
    with open(path, "rb") as stream:
        try:
            for record in StreamReader(stream).records:
                if isinstance(record, Channel):
                    channels[record.id] = record.topic
                elif isinstance(record, Message):
                    topic = channels.get(record.channel_id, "?")
                    log.topic_counts[topic] += 1
                    if topic == "/can/frames" and topic in topics:
                        log.frames.append(json.loads(record.data))
                    elif topic == "/plant/state" and topic in topics:
                        log.truth.append(json.loads(record.data))
                elif isinstance(record, Attachment):
                    log.attachments[record.name] = record.data
                elif isinstance(record, Metadata):
                    log.metadata.update(record.metadata)
        except (McapError, EOFError, ValueError):
            log.complete = False  # cut short: everything before the last whole chunk is kept
    return log


def to_can_message(frame: dict) -> can.Message:
    return can.Message(timestamp=frame["timestamp"], arbitration_id=frame["arbitration_id"],
                       is_extended_id=frame["is_extended_id"], is_fd=frame["is_fd"],
                       is_remote_frame=frame["is_remote_frame"], is_error_frame=frame["is_error_frame"],
                       dlc=frame["dlc"], data=bytes.fromhex(frame["data"]), channel=frame["channel"] or None)


class McapReader(MessageReader):
    """The raw frames of a run.mcap (topic /can/frames) as python-can messages."""

    def __init__(self, file: str | Path, **_python_can_options: object) -> None:
        self._log = read_run(file, topics=("/can/frames",))

    def __iter__(self) -> Iterator[can.Message]:
        return (to_can_message(frame) for frame in self._log.frames)

    def stop(self) -> None:
        """Nothing stays open: the file was read whole on construction."""
