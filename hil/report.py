"""What a run leaves beside its log: summary.json, written so that no reader sees half of it, and the
request for its plots (hil.plots draws them, here or in a plotter process started with the run)."""

from __future__ import annotations

import json
import os
import pickle
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from hil import child_process
from hil.errors import BenchError

if TYPE_CHECKING:  # the CLI imports this module first thing, to start the plotter: it stays light
    import numpy as np

    from hil.score import History

PLOTS = ("fig_d1_gamma.png", "fig_d2_omega.png", "fig_d3_torque.png", "wheel_speeds.png", "wheel_voltages.png")
TIMING_PLOT = "timing.png"
ESTIMATION_PLOT = "estimation.png"
UMASK = os.umask(0o022)
os.umask(UMASK)


def write_atomically(path: Path, data: bytes) -> None:
    """Write to a temporary name beside `path`, then rename over it: a reader never sees half a file, and a
    symbolic link at `path` is replaced, never followed."""
    try:
        handle, partial = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    except OSError as error:  # named by the path asked for, never by the temporary name
        raise OSError(error.errno, error.strerror, str(path)) from None
    try:
        with os.fdopen(handle, "wb") as file:
            file.write(data)
        os.chmod(partial, 0o666 & ~UMASK)  # as open() would have made it, not mkstemp's owner-only
        os.replace(partial, path)
    except BaseException:
        Path(partial).unlink(missing_ok=True)
        raise


def write_summary(summary: dict, out_dir: Path) -> Path:
    path = out_dir / "summary.json"
    write_atomically(path, (json.dumps(summary, indent=2) + "\n").encode())
    return path


@dataclass(frozen=True)
class Request:
    """What to draw, where."""

    history: History
    target: np.ndarray
    out_dir: Path
    title: str
    period: float
    jitter: list[float]
    latencies: list[float]


class Plotter:
    """A plotter process, started before a run so that it is ready to draw when the run ends."""

    def __init__(self) -> None:
        self._process = child_process.start("hil.plots", stdin=subprocess.PIPE, stderr=subprocess.PIPE)

    def send(self, request: Request) -> None:
        """Hand over what to draw; the drawing goes on while the caller does other things."""
        assert self._process.stdin is not None
        try:
            self._process.stdin.write(pickle.dumps(request))
            self._process.stdin.close()
        except OSError as error:
            raise BenchError(f"the plotter process is gone: {error}") from error

    def finish(self, timeout: float = 60.0) -> None:
        """Wait for the plots; raises BenchError saying why there are none."""
        assert self._process.stderr is not None
        try:
            err = self._process.stderr.read()
            code = self._process.wait(timeout=timeout)
        except subprocess.TimeoutExpired as error:
            raise BenchError("the plotter process took more than a minute") from error
        finally:
            child_process.stop(self._process)
        if code != 0:
            raise BenchError(f"the plotter process failed: {err.decode(errors='replace').strip()[-500:]}")

    def close(self) -> None:
        child_process.stop(self._process)
