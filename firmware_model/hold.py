"""The hold's own estimate of the state: an LQG hold. Near the target each axis is the double integrator
of Eq. 21 (x1 = gamma, x2 = its rate), and the hold knows the input it commands; a Kalman filter on
those dynamics, corrected every cycle by the bias-corrected gyro and at each star-tracker fix the
gyro-stellar filter accepted, knows the body's rate better than a gyro sample does, so the hold does not
fly the gyro's noise into the wheels (docs/architecture.md derives the limit a gyro-fed hold meets).
What it believes of the unmodelled acceleration (inertia error, a late driver, disturbances) sets how
far it trusts its model over its sensors. Pure: no I/O."""

from __future__ import annotations

import numpy as np

from firmware_model.regulator import double_integrator


class HoldFilter:
    """One 2-state filter per axis; the three share a covariance (the same noises on each axis)."""

    def __init__(self, period: float, gyro_noise_density: float, st_noise: float,
                 acceleration_density: float) -> None:
        A, B = double_integrator(period)
        self.A, self.B = A, B[:, 0]
        q = acceleration_density ** 2 / 4.0  # on x2, about omega / 2 near the target (Eq. 22)
        self.Q = q * np.array([[period ** 3 / 3.0, period ** 2 / 2.0], [period ** 2 / 2.0, period]])
        self.r_rate = (gyro_noise_density / 2.0) ** 2 / period  # a gyro sample's noise, averaged over the cycle
        self.r_fix = (st_noise / 2.0) ** 2
        self.x: np.ndarray | None = None  # (2, 3): x1 and x2 of the three axes; None until started
        self.P = np.zeros((2, 2))

    def start(self, x1: np.ndarray, x2: np.ndarray) -> None:
        """From the gyro-stellar estimate as the hold begins, with a fix's and a gyro sample's uncertainty."""
        self.x = np.stack([x1, x2]).astype(float)
        self.P = np.diag([self.r_fix, self.r_rate])

    def stop(self) -> None:
        self.x = None

    def correct(self, x2_gyro: np.ndarray, x1_fix: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """This cycle's measurements taken in, one scalar update each (the rate, then the fix); the state."""
        assert self.x is not None, "started as the hold begins"
        self._update(1, x2_gyro, self.r_rate)
        if x1_fix is not None:
            self._update(0, x1_fix, self.r_fix)
        return self.x[0].copy(), self.x[1].copy()

    def _update(self, row: int, measured: np.ndarray, r: float) -> None:
        assert self.x is not None
        gain = self.P[:, row] / (self.P[row, row] + r)
        self.x = self.x + np.outer(gain, measured - self.x[row])
        self.P = self.P - np.outer(gain, self.P[row, :])
        self.P = (self.P + self.P.T) / 2.0

    def predict(self, u: np.ndarray) -> None:
        """Over the cycle under the input the hold commanded."""
        assert self.x is not None
        self.x = self.A @ self.x + np.outer(self.B, u)
        self.P = self.A @ self.P @ self.A.T + self.Q
