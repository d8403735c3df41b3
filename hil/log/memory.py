"""A recorder that keeps what it hears in memory and writes the MCAP log only when asked: a campaign
keeps the logs its retention policy names (none, the failures, all) and pays the writing (JSON, the E2E
check, decoding, zstd) for those alone. Same interface as RecorderProcess; every frame is counted as it
arrives, so a run's accounting is the same whether or not its log is kept."""

from __future__ import annotations

import io
import time
from collections import Counter
from typing import BinaryIO

import can

from hil.icd.database import sender_of
from hil.log import record
from hil.log.writer import McapWriter


class MemoryRecorder(can.Listener):
    def __init__(self, metadata: dict[str, dict[str, str]] | None = None,
                 attachments: dict[str, bytes] | None = None) -> None:
        self.frames = 0
        self.by_sender: Counter = Counter()
        self._metadata, self._attachments = metadata, attachments
        self._items: list[tuple] = []

    def wait_ready(self) -> None:
        """Nothing to wait for: there is no writer process."""

    def on_message_received(self, msg: can.Message) -> None:
        self._items.append((record.FRAME, record.values(msg), time.time_ns()))
        self.frames += 1
        self.by_sender[sender_of(msg.arbitration_id)] += 1

    def write_truth(self, stamp: float, payload: dict) -> None:
        self._items.append((record.TRUTH_ITEM, stamp, payload))

    def write_record(self, stamp: float, topic: str, payload: dict) -> None:
        self._items.append((record.RECORD, stamp, topic, payload))

    def write_event(self, stamp: float, level: str, source: str, text: str) -> None:
        self._items.append((record.EVENT, stamp, level, source, text))

    def stop(self) -> None:
        """The run is over; what was kept stays until `save` or until this recorder is dropped."""

    def log(self) -> bytes:
        """Everything that was kept, as the MCAP log a RecorderProcess would have written."""
        buffer = _Kept()
        self._save(buffer)
        return buffer.kept

    def _save(self, file: BinaryIO) -> None:
        with McapWriter(file, metadata=self._metadata, attachments=self._attachments) as writer:
            for kind, *item in self._items:
                writer.write_item(kind, *item)


class _Kept(io.BytesIO):
    """A buffer whose content outlives the close a writer ends with."""

    kept = b""

    def close(self) -> None:
        if not self.closed:
            self.kept = self.getvalue()
        super().close()
