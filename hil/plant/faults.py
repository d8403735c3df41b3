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


class FaultInjector:
    def __init__(self, seed: int, frame_loss: float = 0.0, corrupt_every: int = 0,
                 st_outage: tuple[float, float] | None = None, st_outlier: tuple[float, float] | None = None) -> None:
        self._random = random.Random(seed)
        self.frame_loss, self.corrupt_every = frame_loss, corrupt_every
        self.st_outage = st_outage  # (start, duration), s
        self._out = False  # the outage has begun (and was said)
        self._outlier = st_outlier  # (time, angle in deg): the first fix from then on, turned about body x

    @classmethod
    def for_scenario(cls, s: Scenario) -> FaultInjector:
        f = s.faults
        return cls(s.sensors.seed, f.frame_loss, f.corrupt_every,
                   None if f.st_outage is None else (f.st_outage.start, f.st_outage.duration),
                   None if f.st_outlier is None else (f.st_outlier.time, f.st_outlier.angle_deg))

    def star_tracker(self, time: float, fix: np.ndarray) -> tuple[np.ndarray | None, str | None]:
        """The fix the star tracker gives at `time` (None: it is out), and what was done to it, if anything."""
        if self.st_outage is not None:
            start, duration = self.st_outage
            if start - 1e-9 <= time < start + duration - 1e-9:
                said, self._out = self._out, True
                return None, None if said else f"star tracker out until t = {start + duration:.3f} s"
        if self._outlier is not None and time >= self._outlier[0] - 1e-9:
            angle = self._outlier[1]
            self._outlier = None
            wrong = quaternion.product(quaternion.from_axis_angle((1.0, 0.0, 0.0), angle), fix)
            return wrong, f"star tracker: a wrong fix sent, {angle:g} deg off about the body's x axis"
        return fix, None

    def drop(self, name: str) -> bool:
        return name in LOSSY_FRAMES and self.frame_loss > 0 and self._random.random() < self.frame_loss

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
