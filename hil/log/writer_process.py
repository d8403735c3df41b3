"""The recorder's writing side in its own OS process. The listening side stays with the bench (on the rig's
interface) and hands the frames over in batches; decoding, JSON, MCAP records and zstd run on the other
core.

Nothing is lost on the way: a full pipe makes the bench wait, the writer reports how many frames it
wrote and `stop` checks that against the number handed over. If the bench process dies, the writer
reads to the end of the pipe and finishes the file; it runs in a process group of its own, so a
Ctrl-C meant for the bench does not cut it short."""

from __future__ import annotations

import contextlib
import socket
import sys
import threading
import time
from collections import Counter
from multiprocessing.connection import Connection
from pathlib import Path

import can

from hil import child_process
from hil.errors import BenchError
from hil.icd.database import sender_of
from hil.log import record

READY = "ready"
POLL_PERIOD = 0.002  # s; on this VM waking a reader costs the writing side ~50 us per write
# s of wall time between hand-overs at most: once per cycle in real time (a cycle is 10 ms or more), about
# every 14th cycle of a lock-step run (a send through the socket and the writer's wake-up cost 15-30 us each)
HAND_OVER_PERIOD = 0.01


class RecorderError(BenchError):
    """The writer process could not start, died, or wrote fewer frames than it was given."""


def _serve(pipe: Connection) -> None:
    from hil.log.live import LiveServer
    from hil.log.writer import McapWriter  # the bench side need not import the MCAP and foxglove libraries

    path, metadata, attachments, live_at = pipe.recv()
    live = None
    if live_at is not None:
        try:
            live = LiveServer(*live_at)
        except Exception as error:  # the SDK's own error type: the address it could not serve
            pipe.send(f"cannot serve the live view on {live_at[0]}:{live_at[1]}: {error}")
            return
    try:
        writer = McapWriter(path, metadata=metadata, attachments=attachments, live=live)
    except OSError as error:
        if live is not None:
            live.stop()
        pipe.send(f"cannot write {path}: {error.strerror or error}")
        return
    pipe.send(READY)
    try:
        while True:
            if not pipe.poll(0):  # sleep rather than wait in a read, so that the bench's write wakes nobody
                time.sleep(POLL_PERIOD)
                continue
            try:
                batch = pipe.recv()
            except EOFError:  # the bench is gone: finish what arrived
                break
            if batch is None:
                break
            for kind, *item in batch:
                writer.write_item(kind, *item)
    finally:
        writer.stop()
        if live is not None:
            live.stop()  # the port is free before the bench hears the count
    with contextlib.suppress(OSError):  # nobody left to tell
        pipe.send(writer.frames)


class RecorderProcess(can.Listener):
    """The recorder's listening side: a python-can Listener whose frames, with plant truth and events, go
    to an MCAP writer in a child process, in a batch at the first plant-truth record (once per cycle) at least
    HAND_OVER_PERIOD after the last: a run killed outright loses at most that much wall time of its log."""

    def __init__(self, file: str | Path, metadata: dict[str, dict[str, str]] | None = None,
                 attachments: dict[str, bytes] | None = None, timeout: float = 30.0,
                 live: tuple[str, int] | None = None) -> None:
        self.path = Path(file)
        self.frames = 0
        self.by_sender: Counter = Counter()
        self._timeout = timeout
        self._lock = threading.Lock()
        self._batch: list[tuple] = []
        self._handed_over = 0.0  # time.perf_counter() of the last hand-over
        ours, theirs = socket.socketpair()
        with theirs:  # a fresh interpreter (no FMU handle, thread or bus)
            self._process = child_process.start("hil.log.writer_process", [str(theirs.fileno())],
                                                pass_fds=[theirs.fileno()])
        self._pipe = Connection(ours.detach())
        self._pipe.send((str(self.path), metadata, attachments or {}, live))  # live: serve it there too
        self._ready = False

    def wait_ready(self) -> None:
        """Block until the writer has opened the file; raises RecorderError saying why it could not."""
        if not self._ready:
            try:
                said = self._pipe.recv() if self._pipe.poll(self._timeout) else "no answer"
            except (EOFError, OSError):
                said = f"it exited with code {self._process.wait()}"
            if said != READY:
                self._pipe.close()  # nothing to stop
                child_process.stop(self._process)
                raise RecorderError(f"the MCAP writer process did not start: {said}")
            self._ready = True

    def on_message_received(self, msg: can.Message) -> None:
        with self._lock:
            self._batch.append((record.FRAME, record.values(msg), time.time_ns()))
            self.frames += 1
            self.by_sender[sender_of(msg.arbitration_id)] += 1

    def write_truth(self, stamp: float, payload: dict) -> None:
        with self._lock:
            self._batch.append((record.TRUTH_ITEM, stamp, payload))
            if time.perf_counter() - self._handed_over >= HAND_OVER_PERIOD:
                self._hand_over()

    def write_record(self, stamp: float, topic: str, payload: dict) -> None:
        with self._lock:
            self._batch.append((record.RECORD, stamp, topic, payload))

    def write_event(self, stamp: float, level: str, source: str, text: str) -> None:
        with self._lock:
            self._batch.append((record.EVENT, stamp, level, source, text))

    def _hand_over(self) -> None:
        if self._batch:
            self.wait_ready()
            try:
                self._pipe.send(self._batch)
            except OSError as error:
                raise RecorderError(f"the MCAP writer process is gone ({error}); {self.path} ends at its last "
                                    "complete chunk") from error
            self._batch = []
            self._handed_over = time.perf_counter()

    def stop(self) -> None:
        """Hand over what is left, let the writer finish the file, and check it wrote every frame."""
        with self._lock:
            if self._pipe.closed:
                return
            written = None
            with contextlib.suppress(OSError, EOFError, RecorderError):  # a writer already gone wrote nothing more
                self.wait_ready()
                self._hand_over()
                self._pipe.send(None)
                written = self._pipe.recv() if self._pipe.poll(self._timeout) else None
            self._pipe.close()
        code = child_process.stop(self._process, timeout=0.0 if written is None else 5.0)
        if written != self.frames:
            raise RecorderError(f"the MCAP writer wrote {written} of {self.frames} frames to {self.path} "
                                f"(exit code {code})")


if __name__ == "__main__":
    _serve(Connection(int(sys.argv[1])))
