"""The request for a run's plots, and the plotter process that draws them (hil.reporting.plots), started
before the run so that it is ready to draw when the run ends."""

from __future__ import annotations

import pickle
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from hil import child_process
from hil.errors import BenchError

if TYPE_CHECKING:  # the CLI imports this module first thing, to start the plotter: it stays light
    import numpy as np

    from hil.judging.score import History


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
    requirements: list[dict] = field(default_factory=list)  # summary.json's verdicts
    series: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)  # each judged quantity's
    mode_names: tuple[str, ...] = ()  # AP_STATUS.mode's value table, by number, for a mode's axis


class Plotter:
    """A plotter process, started before a run so that it is ready to draw when the run ends."""

    def __init__(self) -> None:
        self._process = child_process.start("hil.reporting.plots", stdin=subprocess.PIPE, stderr=subprocess.PIPE)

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
