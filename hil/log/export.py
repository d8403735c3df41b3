"""`hil export`: a log's frames in any format python-can writes (ASC, BLF, CSV, SQLite, canutils, TRC,
text, and the plug-ins), chosen by --format or the output's suffix."""

from __future__ import annotations

import inspect
import time
from pathlib import Path

import can
from can.io.logger import MESSAGE_WRITERS, _update_writer_plugins

from hil.log.reader import RunLog
from hil.log.record import LogError


def formats() -> dict[str, type]:
    _update_writer_plugins()
    return {suffix.lstrip("."): writer for suffix, writer in MESSAGE_WRITERS.items()}


def export_target(source: Path, fmt: str | None, out: Path | None) -> tuple[Path, str]:
    """Where the export goes (default beside the source, with the format's suffix) and its format; refused
    before anything is read or written when the format is unknown or the target is the source itself."""
    known = formats()
    suffix = out.suffix.lower().lstrip(".") if out is not None and out.suffix else None
    if fmt is not None and suffix is not None and fmt.lower() != suffix:
        raise LogError(f"--format {fmt} but --out {out} ends in .{suffix}: say one format")
    chosen = (fmt or suffix or "").lower()
    if chosen not in known:
        raise LogError(f"--format: one of {', '.join(sorted(known))} (or an --out with one of those suffixes), "
                       f"got {fmt or out}")
    target = out or source.with_suffix(f".{chosen}")
    if target.exists() and target.resolve() == source.resolve():
        raise LogError(f"{target}: is the log being exported; choose another --out")
    return target, chosen


def export(log: RunLog, target: Path, fmt: str, channel: int = 1) -> None:
    """Write the log's frames to `target` in format `fmt` (from export_target). Channel numbers in formats
    that number channels (ASC, BLF, TRC) are `channel`, not digits read off the recorded bus name. What
    a failed export wrote is removed."""
    writer_class = formats()[fmt]
    options = {}
    default = inspect.signature(writer_class).parameters.get("channel")
    if default is not None and isinstance(default.default, int):
        options["channel"] = channel
    try:
        writer = can.Logger(str(target), **options)
    except (ImportError, NotImplementedError) as error:
        raise LogError(f"cannot write .{fmt} here: {error}") from None
    except OSError as error:
        raise LogError(f"cannot write {target}: {error.strerror}") from None
    try:
        with writer:
            for frame in log.frames:
                if "channel" in options:
                    frame.channel = None  # the format's own numbering, not the bus name's trailing digits
                writer.on_message_received(frame)
            _drained(writer)
    except BaseException:
        target.unlink(missing_ok=True)
        raise


def _drained(writer: object, timeout: float = 60.0) -> None:
    """Wait until a writer that buffers in a thread of its own (python-can's SqliteWriter) has taken every
    frame: stopped with frames still queued, python-can 4.6's SqliteWriter drops them."""
    queue = getattr(writer, "buffer", None)
    end = time.monotonic() + timeout
    while queue is not None and not queue.empty() and time.monotonic() < end:
        time.sleep(0.01)
