"""Fault injection on the rig side: lost sensor frames, frames a receiver must reject, and a star tracker
that goes out or gives a wrong but well-formed fix."""

from __future__ import annotations

import random
from typing import TYPE_CHECKING

import can
import numpy as np

from hil import quaternion
from hil.icd.codec import Codec
from hil.icd.database import sensor_frames

if TYPE_CHECKING:
    from hil.scenario.schema import Scenario

LOSSY_FRAMES = frozenset(sensor_frames())


def crash_time(s: Scenario) -> float | None:
    """When the scenario crashes the flight computer: `faults.autopilot_crash_at`, or its timeline's crash."""
    return next((e.at for e in s.timeline if e.fault == "crash"), s.faults.autopilot_crash_at)


class FaultInjector:
    def __init__(self, seed: int, frame_loss: float = 0.0, corrupt_every: int = 0,
                 st_outages: tuple[tuple[float, float], ...] = (), st_outliers: tuple[tuple[float, float], ...] = (),
                 loss_windows: tuple[tuple[float, float, float], ...] = (),
                 drivers: tuple[tuple[float, int | None, float], ...] = ()) -> None:
        self._random = random.Random(seed)
        self.frame_loss, self.corrupt_every = frame_loss, corrupt_every
        self.st_outages = st_outages  # (start, duration), s
        self._out: set[int] = set()  # the outages that have begun (and were said)
        self._outliers = sorted(st_outliers)  # (time, angle in deg): the first fix from then on, turned about body x
        self.loss_windows = loss_windows  # (start, end, a sensor frame's chance of loss), s
        self._drivers = sorted(drivers, key=lambda d: d[0])  # (time, wheel or None: all, the share of i_max)

    @classmethod
    def for_scenario(cls, s: Scenario) -> FaultInjector:
        """The scenario's faults, those of `[faults]` and those its timeline begins at their moments."""
        f = s.faults
        outages = [(e.at, e.duration) for e in s.timeline if e.fault == "st_outage" and e.duration]
        outliers = [(e.at, e.angle_deg) for e in s.timeline if e.fault == "st_outlier" and e.angle_deg]
        losses = tuple((e.at, e.at + e.duration, e.probability) for e in s.timeline
                       if e.fault == "frame_loss" and e.duration)
        if f.st_outage is not None:
            outages.insert(0, (f.st_outage.start, f.st_outage.duration))
        if f.st_outlier is not None:
            outliers.insert(0, (f.st_outlier.time, f.st_outlier.angle_deg))
        drivers = tuple((e.at, e.wheel, 0.0 if e.fault == "driver_failure" else float(e.current or 0.0))
                        for e in s.timeline if e.fault in ("driver_degradation", "driver_failure"))
        return cls(s.sensors.seed, f.frame_loss, f.corrupt_every, tuple(outages), tuple(outliers), losses, drivers)

    def drivers_at(self, time: float) -> list[tuple[tuple[int, ...], float, str]]:
        """The wheel drivers that change in the step from `time`: (the wheels, the share of i_max each
        gives from now, what happened)."""
        changes: list[tuple[tuple[int, ...], float, str]] = []
        while self._drivers and self._drivers[0][0] < time + 1e-9:
            _, wheel, share = self._drivers.pop(0)
            said = f"wheel {wheel}'s driver" if wheel else "every wheel's driver"
            said += " failed open: no current" if share == 0 else f" degraded to {share:g} of its current limit"
            changes.append(((wheel,) if wheel else (1, 2, 3), share, said))
        return changes

    def star_tracker(self, time: float, fix: np.ndarray) -> tuple[np.ndarray | None, str | None]:
        """The fix the star tracker gives at `time` (None: it is out), and what was done to it, if anything."""
        for k, (start, duration) in enumerate(self.st_outages):
            if start - 1e-9 <= time < start + duration - 1e-9:
                said = k in self._out
                self._out.add(k)
                return None, None if said else f"star tracker out until t = {start + duration:.3f} s"
        if self._outliers and time >= self._outliers[0][0] - 1e-9:
            angle = self._outliers.pop(0)[1]
            wrong = quaternion.product(quaternion.from_axis_angle((1.0, 0.0, 0.0), angle), fix)
            return wrong, f"star tracker: a wrong fix sent, {angle:g} deg off about the body's x axis"
        return fix, None

    def drop(self, name: str, time: float) -> bool:
        """Is this sensor frame lost: the run's chance of loss, or a window's while it lasts."""
        chance = next((p for start, end, p in self.loss_windows if start - 1e-9 <= time < end - 1e-9), self.frame_loss)
        return name in LOSSY_FRAMES and chance > 0 and self._random.random() < chance

    def bad_frames(self, cycle: int, codec: Codec) -> list[can.Message]:
        """Every corrupt_every-th cycle: a corrupted, a truncated, an unknown and a replayed frame. (A
        replay of a frame that was lost arrives late but genuine, and is rightly accepted.)"""
        if not self.corrupt_every or cycle == 0 or cycle % self.corrupt_every:
            return []
        repeated = codec.last_encoded["GYRO_1"]  # replayed as it was: same counter, valid CRC
        corrupted = bytearray(repeated.data)
        corrupted[2] ^= 0x10
        return [
            can.Message(arbitration_id=repeated.arbitration_id, data=bytes(corrupted), is_extended_id=False),
            can.Message(arbitration_id=repeated.arbitration_id, data=repeated.data[:5], dlc=5, is_extended_id=False),
            can.Message(arbitration_id=0x7FF, data=bytes(8), is_extended_id=False),
            can.Message(arbitration_id=repeated.arbitration_id, data=bytes(repeated.data), is_extended_id=False),
        ]
