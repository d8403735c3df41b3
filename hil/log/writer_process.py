"""The recorder's writing side in its own OS process. The bus node stays with the bench and hands the
frames over in batches; decoding, JSON, MCAP records and zstd run on the other core.

Nothing is lost on the way: a full pipe makes the bench wait, the writer reports how many frames it
wrote and `stop` checks that against the number handed over. If the bench process dies, the writer
reads to the end of the pipe and finishes the file; it runs in a session of its own, so a Ctrl-C
meant for the bench does not cut it short."""

from __future__ import annotations

import contextlib
import socket
import subprocess
import sys
import threading
import time
from multiprocessing.connection import Connection
from pathlib import Path

import can

from hil.log.writer import Recorder, frame_record, truth_payload

READY = "ready"
POLL_PERIOD = 0.002  # s; on this VM waking a reader costs the writing side ~50 us per write


class RecorderError(RuntimeError):
    """The writer process could not start, died, or wrote fewer frames than it was given."""


def _serve(pipe: Connection) -> None:
    path, metadata, attachments = pipe.recv()
    try:
        recorder = Recorder(path, metadata, {name: Path(p) for name, p in attachments.items()})
    except OSError as error:
        pipe.send(f"cannot write {path}: {error}")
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
            for frame, truth in batch:
                if frame is not None:
                    recorder.write_frame(*frame)
                else:
                    recorder.write_truth_payload(*truth)
    finally:
        recorder.stop()
    with contextlib.suppress(OSError):  # nobody left to tell
        pipe.send(recorder.frames)


class RecorderProcess(can.Listener):
    """Same interface as Recorder (a python-can Listener plus write_truth and stop); the MCAP file is
    written by a child process. One batch goes over per plant-truth record, that is once per cycle."""

    def __init__(self, file: str | Path, metadata: dict[str, str] | None = None,
                 attachments: dict[str, Path] | None = None, timeout: float = 30.0) -> None:
        self.path = Path(file)
        self.frames = 0
        self._timeout = timeout
        self._lock = threading.Lock()
        self._batch: list[tuple] = []
        ours, theirs = socket.socketpair()
        with theirs:  # a fresh interpreter (no FMU handle, thread or bus), in its own session: Ctrl-C
            # reaches the bench alone, which then tells the writer to finish
            self._process = subprocess.Popen([sys.executable, "-m", "hil.log.writer_process", str(theirs.fileno())],
                                             pass_fds=[theirs.fileno()], start_new_session=True)
        self._pipe = Connection(ours.detach())
        self._pipe.send((str(self.path), metadata, {name: str(p) for name, p in (attachments or {}).items()}))
        self._ready = False

    def wait_ready(self) -> None:
        """Block until the writer has opened the file; raises RecorderError saying why it could not."""
        if not self._ready:
            try:
                said = self._pipe.recv() if self._pipe.poll(self._timeout) else "no answer"
            except EOFError:
                said = f"it exited with code {self._process.wait()}"
            if said != READY:
                self._pipe.close()  # nothing to stop
                self._process.kill()
                self._process.wait()
                raise RecorderError(f"the MCAP writer process did not start: {said}")
            self._ready = True

    def on_message_received(self, msg: can.Message) -> None:
        with self._lock:
            self._batch.append((frame_record(msg), None))
            self.frames += 1

    def write_truth(self, time_s: float, sample, voltage_command, external_torque) -> None:
        payload = truth_payload(sample, voltage_command, external_torque)
        with self._lock:
            self._batch.append((None, (time_s, payload)))
            self._hand_over()

    def _hand_over(self) -> None:
        if self._batch:
            self.wait_ready()
            try:
                self._pipe.send(self._batch)
            except OSError as error:
                raise RecorderError(f"the MCAP writer process is gone ({error}); {self.path} ends early") from error
            self._batch = []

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
        if written is None:
            self._process.kill()
        code = self._process.wait()  # the file is finished once it has answered; it only exits now
        if written != self.frames:
            raise RecorderError(f"the MCAP writer wrote {written} of {self.frames} frames to {self.path} "
                                f"(exit code {code})")


if __name__ == "__main__":
    _serve(Connection(int(sys.argv[1])))
