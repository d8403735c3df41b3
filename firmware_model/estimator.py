"""The attitude estimator: from each cycle's sensor frames, the state the firmware acts on (attitude, body
rate, wheel speeds), and whether its rate sensors have gone silent. The attitude and the gyro's bias come
from the gyro-stellar filter (firmware_model.mekf); gyro and tachometers are held over a missing cycle
or two."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from firmware_model.mekf import GyroStellarFilter, SensorBelief, Update
from firmware_model.telecommand import Telecommand


@dataclass(frozen=True)
class Measurement:
    """One control cycle's sensor data; None where no valid frame arrived."""

    time: float
    gyro: np.ndarray | None
    tach: np.ndarray | None
    attitude: np.ndarray | None  # a fresh star-tracker quaternion, scalar first
    telecommands: tuple[Telecommand, ...] = ()  # what the ground sent this cycle (TC_* frames)
    exposure: float | None = None  # s: the fix's time tag, on the cycles' timeline (None: exposed at `time`)


@dataclass(frozen=True)
class Estimate:
    time: float
    attitude: np.ndarray  # inertial (star-tracker) frame to body, scalar first
    omega: np.ndarray  # body rate, rad/s: the gyro less the estimated bias
    Omega: np.ndarray  # wheel speeds relative to the body, rad/s


class FixRefusals:
    """Star-tracker fixes refused in a row for the same reason, one event for them all: the first said as
    it is, the rest counted, their number said when the run ends (a fix taken, or refused for another
    reason): a star tracker refused fix after fix is not an event a fix."""

    def __init__(self) -> None:
        self._run: tuple[str, float, int] | None = None  # reason, since, how many

    def said(self, time: float, reason: str | None = None, first: str = "") -> str | None:
        """What is said of this fix: `reason` None for one taken, else why it was refused (the plural's
        words) and `first` what is said of it when it is the first of its run."""
        parts = []
        run = self._run
        if run is not None and run[0] != reason:
            if run[2] > 1:
                parts.append(f"{run[2]} star-tracker fixes in a row since t={run[1]:.3f} s {run[0]}")
            self._run = run = None
        if reason is not None:
            self._run = (reason, time, 1) if run is None else (reason, run[1], run[2] + 1)
            if run is None:
                parts.append(first)
        return "; ".join(parts) or None


class AttitudeEstimator:
    """The filter started at the first fix, propagated every cycle on the gyro, updated at each fresh fix;
    `fix` holds what this cycle's fix did (None without one)."""

    def __init__(self, period: float, sensor_timeout: int, belief: SensorBelief) -> None:
        self.period, self.sensor_timeout = period, sensor_timeout
        self.missing = 0  # cycles in a row without gyro or tachometers
        self.filter = GyroStellarFilter(belief)
        self.fix: Update | None = None
        self._gyro: np.ndarray | None = None
        self._tach: np.ndarray | None = None
        self._refusals = FixRefusals()

    def said(self, time: float) -> str | None:
        """What this cycle's fix did that an event says: a refusal (by the gate, as too old, for its tag),
        one event for fixes refused in a row for the same reason (FixRefusals)."""
        fix = self.fix
        if fix is None:
            return None
        if fix.accepted:
            return self._refusals.said(time)
        if fix.old:
            return self._refusals.said(time, "refused as older than the filter's history",
                                       f"star-tracker fix refused: {fix.refused}")
        if fix.refused:
            return self._refusals.said(time, "refused for their time tag", f"star-tracker fix refused: {fix.refused}")
        return self._refusals.said(time, "refused by the gate",
                                   f"star-tracker fix refused: chi-square {fix.chi_square:.3g} beyond the gate "
                                   f"{self.filter.belief.gate:.3g}, "
                                   f"{np.degrees(np.linalg.norm(fix.innovation)) * 3600:.1f} arcsec from the "
                                   f"prediction ({self.filter.rejected} refused so far)")

    @property
    def silent(self) -> bool:
        return self.missing >= self.sensor_timeout

    def update(self, m: Measurement) -> Estimate | None:
        """This cycle's estimate, or None while there is none to act on."""
        self.fix = None
        if m.gyro is None or m.tach is None:
            self.missing += 1
        else:
            self.missing = 0
            self._gyro, self._tach = np.asarray(m.gyro, float), np.asarray(m.tach, float)
        if self._gyro is None or self._tach is None or self.silent:
            return None
        f = self.filter
        exposure = m.time if m.exposure is None or not f.belief.time_tagged else m.exposure
        if f.attitude is not None:
            gap = m.time - f.time  # a cycle; longer after the rate sensors were silent
            f.propagate(self._gyro, self.period if abs(gap - self.period) < 1e-9 else gap)
            if m.attitude is not None:
                self.fix = f.update(m.attitude, exposure)
        elif m.attitude is not None and exposure <= m.time:
            f.start(m.attitude, exposure)
            if m.time - exposure > 0:  # a late first fix, carried to now on this gyro sample
                f.propagate(self._gyro, m.time - exposure)
        if f.attitude is None:
            return None
        return Estimate(m.time, f.attitude, f.rate(self._gyro), self._tach)
