"""The co-simulation master: one loop that takes every node of the run through each control cycle in
order. Lock-step runs as fast as the nodes answer; real time paces each cycle to the wall clock."""

from __future__ import annotations

import gc
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from hil.errors import BenchError
from hil.flight.hosts import FlightHost
from hil.plant.plant import PlantSample
from hil.plant.rig import Rig


@dataclass
class Pacing:
    """Lock-step (`period` None): no waiting. Real time: cycle k starts at start + k T, the command is
    taken up to 70 % into the period, and a cycle that starts over half a period late is a deadline miss."""

    period: float | None = None
    scored: bool = True  # False: a lock-step run paced only to be watched (--live), its timing not the run's
    jitter: list[float] = field(default_factory=list)  # s, each cycle's start minus its due time
    deadline_misses: int = 0
    _start: float = 0.0

    def begin(self, cycle: int) -> float | None:
        """Wait for cycle `cycle` to be due; returns the deadline for its command (None in lock-step)."""
        if self.period is None:
            return None
        if cycle == 0:
            self._start = time.perf_counter()
        due = self._start + cycle * self.period
        pause = due - time.perf_counter()
        if pause > 0:
            time.sleep(pause)
        late = time.perf_counter() - due
        if self.scored:
            self.jitter.append(late)
            self.deadline_misses += late > 0.5 * self.period
        return due + 0.7 * self.period


Observer = Callable[[PlantSample, np.ndarray, np.ndarray], None]


@dataclass
class Schedule:
    rig: Rig
    host: FlightHost
    pacing: Pacing
    observe: Observer  # the plant's state at each communication point and the voltages applied from it
    crash_at: float | None = None  # s: the scenario's fault, the flight computer stops dead
    crashed_at: float | None = None  # s: when the scenario's crash happened
    died_at: float | None = None  # s: when the flight computer stopped otherwise
    stop_after_hold: float | None = None  # s: the run ends once the flight computer has held the target this long

    def run(self, cycles: int, progress: Callable[[int], None] | None = None) -> None:
        """The cycles; in real time with the interpreter's cyclic collector off (a collection over the
        run's growing history stalled cycles for tens of ms at 100 Hz; reference counting still frees
        what is not a cycle), and on again when the run ends. Lock-step leaves it as it is."""
        collecting = self.pacing.period is not None and gc.isenabled()
        if collecting:
            gc.collect()
            gc.disable()
        try:
            self._run(cycles, progress)
        except BenchError:
            raise
        except Exception as error:  # the bus or a helper went away under the run
            raise BenchError(f"the run stopped at t = {self.rig.sample.time:.3f} s: {type(error).__name__}: "
                             f"{error}") from error
        finally:
            if collecting:
                gc.enable()

    def _run(self, cycles: int, progress: Callable[[int], None] | None) -> None:
        rig, host = self.rig, self.host
        for k in range(cycles):
            deadline = self.pacing.begin(k)
            rig.collect()  # what came since the last command, to the log ahead of this cycle's frames
            rig.send_sensors(k)
            host.pump()
            rig.apply(rig.await_command(k, deadline))
            self.observe(rig.sample, rig.voltages, rig.external_torque)
            rig.step()
            if not host.alive:
                if self.crashed_at is None and self.died_at is None:
                    self.died_at = rig.sample.time
            elif self.crash_at is not None and rig.sample.time >= self.crash_at:
                host.crash()
                self.crashed_at = rig.sample.time
            if progress:
                progress(k + 1)
            held = rig.report.holding_since
            if self.stop_after_hold is not None and held is not None and rig.sample.time - held >= self.stop_after_hold:
                break
        self.observe(rig.sample, rig.voltages, rig.external_torque)  # the state the run ends in
