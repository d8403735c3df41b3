"""A run's output directory: one run at a time (a lock a second run is refused by), and no artefact of an
earlier run left to mix with this one's."""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path

from hil.errors import BadInputError
from hil.report import PLOTS, TIMING_PLOT

LOCK = ".hil.lock"
ARTEFACTS = ("run.mcap", "summary.json", *PLOTS, TIMING_PLOT)


class OutputError(BadInputError):
    """The output directory cannot take this run."""


@contextlib.contextmanager
def claimed(out_dir: Path, artefacts: tuple[str, ...] = ARTEFACTS) -> Iterator[Path]:
    """Create `out_dir` if need be, lock it for this run, and clear what an earlier run left there (the
    bench's own `artefacts` only; a symbolic link among them is removed, never followed)."""
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise OutputError(f"cannot write the run to {out_dir}: it is not a directory") from None
    except OSError as error:
        raise OutputError(f"cannot write the run to {out_dir}: {error.strerror}") from None
    try:
        handle = os.open(out_dir / LOCK, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
    except OSError as error:
        raise OutputError(f"cannot write the run to {out_dir}: {error.strerror}") from None
    try:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as error:
            if error.errno in (errno.EWOULDBLOCK, errno.EAGAIN):
                raise OutputError(f"{out_dir}: another run is writing there now (it holds {LOCK}); "
                                  "choose another --out") from None
            raise
        for name in artefacts:
            (out_dir / name).unlink(missing_ok=True)
        yield out_dir
    finally:
        os.close(handle)
