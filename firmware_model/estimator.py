"""The attitude estimator: from each cycle's sensor frames, the state the firmware acts on (attitude, body
rate, wheel speeds), and whether its rate sensors have gone silent."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from firmware_model.attitude import compose


@dataclass(frozen=True)
class Measurement:
    """One control cycle's sensor data; None where no valid frame arrived."""

    time: float
    gyro: np.ndarray | None
    tach: np.ndarray | None
    attitude: np.ndarray | None  # a fresh star-tracker quaternion, scalar first


@dataclass(frozen=True)
class Estimate:
    time: float
    attitude: np.ndarray  # inertial (star-tracker) frame to body, scalar first
    omega: np.ndarray  # body rate, rad/s
    Omega: np.ndarray  # wheel speeds relative to the body, rad/s


class AttitudeEstimator:
    """The star tracker when it has a fresh fix, else the last estimate carried forward by the gyro
    (Eq. 9, exact for a constant rate); gyro and tachometers held over a missing cycle or two."""

    def __init__(self, period: float, sensor_timeout: int) -> None:
        self.period, self.sensor_timeout = period, sensor_timeout
        self.missing = 0  # cycles in a row without gyro or tachometers
        self.attitude: np.ndarray | None = None
        self._gyro: np.ndarray | None = None
        self._tach: np.ndarray | None = None

    @property
    def silent(self) -> bool:
        return self.missing >= self.sensor_timeout

    def update(self, m: Measurement) -> Estimate | None:
        """This cycle's estimate, or None while there is none to act on."""
        if m.gyro is None or m.tach is None:
            self.missing += 1
        else:
            self.missing = 0
            self._gyro, self._tach = np.asarray(m.gyro, float), np.asarray(m.tach, float)
        if self._gyro is None or self._tach is None or self.silent:
            return None
        self._propagate(m.attitude, self._gyro)
        if self.attitude is None:
            return None
        return Estimate(m.time, self.attitude, self._gyro, self._tach)

    def _propagate(self, fix: np.ndarray | None, gyro: np.ndarray) -> None:
        if fix is not None:
            self.attitude = np.asarray(fix, dtype=float) / np.linalg.norm(fix)
        elif self.attitude is not None:
            angle = np.linalg.norm(gyro) * self.period
            axis = gyro / np.linalg.norm(gyro) if angle > 0 else np.zeros(3)
            step = np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])
            self.attitude = compose(step, self.attitude)
