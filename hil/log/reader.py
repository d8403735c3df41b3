"""Reading run logs, streaming: one pass over an MCAP file's records that stops cleanly where the file is
cut short or damaged (truncation, a flipped byte, a chunk that claims more than any log holds), saying
where and why; the frames as python-can messages (the `.mcap` reader plug-in, so `can.LogReader`,
`python -m can.player` and logconvert read our files); and a summary of a log for `hil inspect`."""

from __future__ import annotations

import json
import logging
import os
import typing
import zlib
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import can
import zstandard
from can.io.generic import BinaryIOMessageReader
from mcap.records import Attachment, Channel, Chunk, Footer, McapRecord, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from hil.log.record import EVENTS, FRAMES, TRUTH, LogError, message

logger = logging.getLogger("can.io.mcap")  # python-can's logger: a damaged log is said where can.LogReader is used

RECORD_LIMIT = 256 * 2**20  # bytes: no record of a run log is anywhere near this; a larger length is damage
CHUNK_LIMIT = 128 * 2**20  # bytes a chunk may claim to hold uncompressed (the bench writes 16 KB chunks)
FOOTER_CRC = 4  # bytes: the footer record ends in its CRC, which covers what comes before it


class Records:
    """The records of an MCAP file in file order, chunks opened; iteration ends early, with `complete`
    False and `problem` saying why, where the file is cut short or damaged."""

    def __init__(self, source: str | os.PathLike | BinaryIO) -> None:
        self.name = str(source) if isinstance(source, str | os.PathLike) else getattr(source, "name", "the log")
        self._source = source
        self.complete = True
        self.problem = ""

    def __iter__(self) -> Iterator[McapRecord]:
        if isinstance(self._source, str | os.PathLike):
            try:
                with open(self._source, "rb") as stream:
                    yield from self._read(stream)
            except FileNotFoundError:
                raise LogError(f"{self.name}: no such file") from None
            except IsADirectoryError:
                raise LogError(f"{self.name}: is a directory, not a log") from None
        else:
            yield from self._read(self._source)

    def _read(self, stream: BinaryIO) -> Iterator[McapRecord]:
        reader = StreamReader(stream, emit_chunks=True, validate_crcs=True, record_size_limit=RECORD_LIMIT)
        seen = 0
        try:
            for record in reader.records:
                seen += 1
                if isinstance(record, Chunk):
                    yield from _opened(record)
                else:
                    if isinstance(record, Footer):
                        check_summary(stream, record)
                    yield record
        except Exception as error:  # the mcap library raises what it meets: struct, EOF, CRC, zstd, ...
            if seen == 0:
                raise LogError(f"{self.name}: not an MCAP file ({_why(error)})") from None
            self.complete, self.problem = False, _why(error)


def check_summary(stream: BinaryIO, footer: Footer) -> None:
    """The summary section (indexes, statistics: what other tools seek by) against the footer's CRC,
    which the streaming reader leaves unchecked."""
    if not footer.summary_start or not footer.summary_crc or not stream.seekable():
        return
    here = stream.tell()
    end = here - FOOTER_CRC  # the stream stands just past the footer record
    stream.seek(footer.summary_start)
    crc = zlib.crc32(stream.read(end - footer.summary_start))
    stream.seek(here)
    if crc != footer.summary_crc:
        raise ValueError("the summary section does not match its CRC")


def _opened(chunk: Chunk) -> list[McapRecord]:
    if chunk.uncompressed_size > CHUNK_LIMIT:
        raise ValueError(f"a chunk claims {chunk.uncompressed_size} bytes uncompressed")
    if chunk.compression == "zstd":  # bounded by the size the chunk declares, checked above
        data = zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size)
        crc = chunk.uncompressed_crc
        if len(data) != chunk.uncompressed_size or (crc and zlib.crc32(data) != crc):
            raise ValueError("a chunk's content does not match its size or CRC")
        chunk = Chunk(compression="", data=data, message_start_time=chunk.message_start_time,
                      message_end_time=chunk.message_end_time, uncompressed_crc=0,
                      uncompressed_size=chunk.uncompressed_size)
    return breakup_chunk(chunk, validate_crc=True)


def _why(error: Exception) -> str:
    text = str(error) or type(error).__name__
    return f"{type(error).__name__}: {text}"[:200]


def frames(source: str | os.PathLike | BinaryIO, records: Records | None = None) -> Iterator[can.Message]:
    """The frames of a log (/can/frames) as python-can messages, in the order they were recorded."""
    stream = records or Records(source)
    channels: set[int] = set()
    for item in stream:
        if isinstance(item, Channel) and item.topic == FRAMES:
            channels.add(item.id)
        elif isinstance(item, Message) and item.channel_id in channels:
            yield _frame(_json(item, stream.name), stream.name)


def _json(item: Message, name: str) -> Any:
    try:
        return json.loads(item.data)
    except ValueError:
        raise LogError(f"{name}: a message on {FRAMES} is not JSON: not a log of this bench") from None


def _frame(fields: Any, name: str) -> can.Message:
    try:
        return message(fields)
    except LogError as error:
        raise LogError(f"{name}: a message on {FRAMES} is {error}") from None


class McapReader(BinaryIOMessageReader):
    """The frames of a `.mcap` log as python-can messages, read as they are iterated."""

    def __init__(self, file: str | os.PathLike | BinaryIO, **_python_can_options: object) -> None:
        super().__init__(file, mode="rb")
        self.records = Records(typing.cast(BinaryIO, self.file))

    def __iter__(self) -> Iterator[can.Message]:
        yield from frames(typing.cast(BinaryIO, self.file), self.records)
        if not self.records.complete:  # the frames before the damage were read: say so, as the hil commands do
            logger.warning("%s is damaged or cut short (%s); the frames before that were read", self.records.name,
                           self.records.problem)


@dataclass(frozen=True)
class LoggedEvent:
    """An event of /events (a foxglove.Log): when it was logged (ns), who said it, how loud, what."""

    log_time: int
    source: str
    level: str
    text: str


@dataclass
class RunLog:
    """What `hil inspect`, replay and the firmware check need of a log."""

    path: Path
    frames: list[can.Message] = field(default_factory=list)  # in recorded order; empty unless asked for
    truth: list[dict] = field(default_factory=list)
    events: list[LoggedEvent] = field(default_factory=list)  # empty unless asked for
    topic_counts: Counter = field(default_factory=Counter)
    attachments: dict[str, bytes] = field(default_factory=dict)
    media_types: dict[str, str] = field(default_factory=dict)
    metadata: dict[str, str] = field(default_factory=dict)  # the "run" record
    records: dict[str, dict[str, str]] = field(default_factory=dict)  # every metadata record, by name
    log_times: list[int] = field(default_factory=lambda: [0, 0])  # first and last frame, ns
    publish_times: list[int] = field(default_factory=lambda: [0, 0])
    senders: Counter = field(default_factory=Counter)
    last: dict[int, can.Message] = field(default_factory=dict)  # the last frame of each id
    complete: bool = True
    problem: str = ""

    @property
    def frame_count(self) -> int:
        return self.topic_counts[FRAMES]

    def span(self, times: list[int]) -> float:
        return (times[1] - times[0]) * 1e-9 if self.frame_count > 1 else 0.0


def read_run(path: str | os.PathLike, keep_frames: bool = True, keep_truth: bool = False,
             keep_events: bool = False, frame_facts: bool = True) -> RunLog:
    """One pass over a log; the frames (and truth, and events) kept only where asked for; without
    `frame_facts` the frames are only counted (no senders, spans or last frames: a report's read). LogError
    if the file is not a log of this bench; a damaged one reads as far as it is intact (`complete` False,
    `problem` why), every chunk's CRC checked either way."""
    if not (keep_frames or keep_truth or frame_facts):  # a report's read: a finished log's summary holds it
        from hil.log.index import indexed_run

        indexed = indexed_run(Path(path), keep_events)
        if indexed is not None:
            return _with_messages(indexed)
    log = RunLog(Path(path))
    stream = Records(path)
    topics: dict[int, str] = {}
    schemas: dict[int, Schema] = {}
    decoders: dict[int, typing.Callable[[bytes], Any]] = {}
    for item in stream:
        if isinstance(item, Schema):
            schemas[item.id] = item
        elif isinstance(item, Channel):
            topics[item.id] = item.topic
            if item.topic == EVENTS and keep_events:
                decoders[item.id] = event_decoder(item, schemas.get(item.schema_id), stream.name)
        elif isinstance(item, Message):
            topic = topics.get(item.channel_id, "?")
            if frame_facts or topic != FRAMES:
                _read_message(log, item, topic, stream.name, keep_frames, keep_truth, decoders.get(item.channel_id))
            else:
                log.topic_counts[topic] += 1
        elif isinstance(item, Attachment):
            log.attachments[item.name] = item.data
            log.media_types[item.name] = item.media_type
        elif isinstance(item, Metadata):
            log.records[item.name] = dict(item.metadata)
            if item.name == "run":
                log.metadata.update(item.metadata)
    log.complete, log.problem = stream.complete, stream.problem
    return _with_messages(log)


def _with_messages(log: RunLog) -> RunLog:
    if not log.frame_count and not log.topic_counts[TRUTH]:
        raise LogError(f"{log.path}: not a run log (no {FRAMES} or {TRUTH} messages)"
                       + (f"; it ends early: {log.problem}" if log.problem else ""))
    return log


def _read_message(log: RunLog, item: Message, topic: str, name: str, keep_frames: bool, keep_truth: bool,
                  decoder: typing.Callable[[bytes], Any] | None) -> None:
    log.topic_counts[topic] += 1
    if topic == FRAMES:
        fields = _json(item, name)
        frame = _frame(fields, name)
        log.last[frame.arbitration_id] = frame
        log.senders[fields.get("sender", "unknown")] += 1
        _span(log.log_times, item.log_time, log.frame_count)
        _span(log.publish_times, item.publish_time, log.frame_count)
        if keep_frames:
            log.frames.append(frame)
    elif topic == TRUTH and keep_truth:
        log.truth.append(_json(item, name))
    elif decoder is not None:
        log.events.append(logged_event(item, decoder))


def logged_event(item: Message, decoder: typing.Callable[[bytes], Any]) -> LoggedEvent:
    """An /events message decoded: its time, source, level (the name the schema gives it) and text."""
    event = decoder(item.data)
    level = event.DESCRIPTOR.fields_by_name["level"].enum_type.values_by_number[event.level].name
    return LoggedEvent(item.log_time, event.name, level.lower(), event.message)


def event_decoder(channel: Channel, schema: Schema | None, name: str) -> typing.Callable[[bytes], Any]:
    """The decoder of /events' foxglove.Log messages, from the schema the log carries (protobuf)."""
    from mcap_protobuf.decoder import DecoderFactory

    decoder = None if schema is None else DecoderFactory().decoder_for(channel.message_encoding, schema)
    if decoder is None:
        raise LogError(f"{name}: {EVENTS} is not foxglove.Log in protobuf ({channel.message_encoding})")
    return decoder


def _span(times: list[int], stamp: int, count: int) -> None:
    if count == 1:
        times[0] = stamp
    times[1] = stamp
