"""A log read by its summary section (MCAP's indexes and statistics): what a report needs of a finished
run - its metadata, attachments, events and each topic's message count - without parsing its frames. The
whole file is still checked: the data section against the CRC its DataEnd record carries and the summary
against the footer's, both summed in C over the bytes. None where the summary cannot be trusted or is
not there (a log cut short, damaged, or written without indexes): the full read then says where and why."""

from __future__ import annotations

import io
import zlib
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, BinaryIO

from mcap.opcode import Opcode
from mcap.reader import FOOTER_SIZE, SeekingReader
from mcap.records import Footer
from mcap.stream_reader import MAGIC_SIZE, StreamReader

if TYPE_CHECKING:
    from hil.log.reader import RunLog

DATA_END_BYTES = 1 + 8 + 4  # the DataEnd record before the summary: opcode, length, the data section's CRC
BLOCK_BYTES = 16 * 2**20


def indexed_run(path: Path, keep_events: bool) -> RunLog | None:
    """The log's RunLog from its summary, events decoded where asked for; None where it has none to trust."""
    try:
        with open(path, "rb") as stream:
            return _indexed(stream, path, keep_events)
    except Exception:  # the mcap library raises what it meets; whatever it is, the full read explains it
        return None


def _indexed(stream: BinaryIO, path: Path, keep_events: bool) -> RunLog | None:
    from hil.log.reader import RECORD_LIMIT, RunLog, check_summary, event_decoder, logged_event
    from hil.log.record import EVENTS

    stream.seek(-(FOOTER_SIZE + MAGIC_SIZE), io.SEEK_END)
    footer = next(StreamReader(stream, skip_magic=True, record_size_limit=RECORD_LIMIT).records)
    if not isinstance(footer, Footer) or not footer.summary_start or not footer.summary_crc:
        return None
    check_summary(stream, footer)
    data_end = footer.summary_start - DATA_END_BYTES
    stream.seek(0)
    crc, left = 0, data_end
    while left > 0:  # in blocks: an 8000 s run's log is a quarter of a gigabyte
        block = stream.read(min(left, BLOCK_BYTES))
        if not block:
            return None
        crc, left = zlib.crc32(block, crc), left - len(block)
    record = stream.read(DATA_END_BYTES)
    if len(record) != DATA_END_BYTES or record[0] != Opcode.DATA_END or crc != int.from_bytes(record[9:], "little"):
        return None
    stream.seek(0)
    reader = SeekingReader(stream, record_size_limit=RECORD_LIMIT)
    summary = reader.get_summary()
    if summary is None or summary.statistics is None:
        return None
    log = RunLog(path)
    topics = {channel.id: channel.topic for channel in summary.channels.values()}
    log.topic_counts = Counter({topics[k]: n for k, n in summary.statistics.channel_message_counts.items()})
    for attachment in reader.iter_attachments():
        log.attachments[attachment.name] = attachment.data
        log.media_types[attachment.name] = attachment.media_type
    for metadata in reader.iter_metadata():
        log.records[metadata.name] = dict(metadata.metadata)
        if metadata.name == "run":
            log.metadata.update(metadata.metadata)
    if keep_events and log.topic_counts[EVENTS]:
        decoders: dict[int, Callable[[bytes], Any]] = {}
        for schema, channel, message in reader.iter_messages(topics=[EVENTS], log_time_order=False):
            decoder = decoders.get(channel.id) or decoders.setdefault(
                channel.id, event_decoder(channel, schema, str(path)))
            log.events.append(logged_event(message, decoder))
    return log
