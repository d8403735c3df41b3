"""The gyro-stellar attitude filter: a multiplicative extended Kalman filter (Lefferts, Markley and Shuster
1982) of the attitude and the gyro's bias. Its state is the small body-axis rotation from the estimated
attitude to the true one and the error of the bias estimate; the attitude itself is carried as a
quaternion, the error folded into it after each update. Propagated each control cycle on the gyro less
the estimated bias (Eq. 9), its covariance with the gyro's angle and rate random walks (Farrenkopf's
discrete model); updated at each fresh star-tracker fix, a fix inconsistent with the prediction (its
chi-square beyond the gate) refused. A fix arrives late, time-tagged with its exposure: the filter keeps
its last `fix_history` seconds of states and gyro samples, takes the fix at its exposure and propagates
the correction to now through the samples since (re-propagation). Pure: no I/O."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from firmware_model.attitude import compose, conjugate, direction_cosines

ZERO3 = np.zeros((3, 3))
EYE3 = np.eye(3)


@dataclass(frozen=True)
class SensorBelief:
    """What the firmware believes of its sensors (SI units): its filter's tuning, not the plant's truth."""

    gyro_noise_density: float  # rad/s/sqrt(Hz): the angle random walk
    gyro_bias_random_walk: float  # rad/s/sqrt(s): the rate random walk
    st_noise: float  # rad, 1 sigma per axis of a star-tracker fix
    bias_sigma: float  # rad/s, 1 sigma per axis of the turn-on bias (the initial covariance)
    gate: float  # chi-square (3 degrees of freedom) beyond which a fix is refused
    time_tagged: bool = True  # a fix is taken at its exposure (its time tag); False: as of when it arrives
    fix_history: float = 1.0  # s of states kept for late fixes; an older fix is refused

    def process_noise(self, dt: float) -> np.ndarray:
        """Q over one step of dt: the angle and rate random walks integrated (Farrenkopf)."""
        v, u = self.gyro_noise_density ** 2, self.gyro_bias_random_walk ** 2
        return np.block([[(v * dt + u * dt ** 3 / 3.0) * EYE3, -(u * dt ** 2 / 2.0) * EYE3],
                         [-(u * dt ** 2 / 2.0) * EYE3, u * dt * EYE3]])


def rotation(angle_vector: np.ndarray) -> np.ndarray:
    """The quaternion of a rotation by |v| about v (scalar first, the convention of Eq. 6)."""
    angle = float(np.linalg.norm(angle_vector))
    if angle == 0.0:
        return np.array([1.0, 0.0, 0.0, 0.0])
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) / angle * angle_vector])


def attitude_error(measured: np.ndarray, estimated: np.ndarray) -> np.ndarray:
    """The small body-axis rotation (rad) from `estimated` to `measured`: twice the vector part of their
    relative quaternion, on the shorter way round."""
    delta = compose(measured, conjugate(estimated))
    return 2.0 * delta[1:] if delta[0] >= 0 else -2.0 * delta[1:]


TAG_TOLERANCE = 1e-6  # s: a tag this near a step's time is at it (the ICD's time tag is in microseconds)


@dataclass(frozen=True)
class Update:
    """What one star-tracker fix did to the filter."""

    innovation: np.ndarray  # rad, body axes
    chi_square: float  # of the innovation against its covariance
    accepted: bool
    age: float = 0.0  # s, from its exposure to now
    fix_now: np.ndarray | None = None  # the fix carried to now by the gyro's motion since its exposure
    refused: str = ""  # why it was not used, when not by the gate
    old: bool = False  # refused as older than the history kept


@dataclass(frozen=True)
class _Step:
    """One propagation the filter made: the filter as it stood before, the gyro sample and the step."""

    time: float  # at the step's start
    attitude: np.ndarray
    bias: np.ndarray
    covariance: np.ndarray
    last_gyro: np.ndarray | None
    gyro: np.ndarray
    dt: float


class GyroStellarFilter:
    """The attitude (inertial to body, scalar first) and the gyro bias, with their 6 x 6 covariance
    (attitude error first, rad^2; then the bias's, (rad/s)^2). None until the first fix."""

    def __init__(self, belief: SensorBelief) -> None:
        self.belief = belief
        self.attitude: np.ndarray | None = None
        self.bias = np.zeros(3)
        self.covariance = np.zeros((6, 6))
        self.rejected = 0  # fixes the gate refused
        self.time = 0.0  # s: what the state is for
        self._gyro: np.ndarray | None = None  # the last sample propagated on
        self._steps: deque[_Step] = deque()  # the propagations of the last fix_history seconds, oldest first

    def start(self, fix: np.ndarray, time: float = 0.0) -> None:
        """From the first fix, exposed at `time`: the attitude it gives, zero bias; covariance the fix's and
        the turn-on bias's."""
        b = self.belief
        self.attitude = np.asarray(fix, dtype=float) / np.linalg.norm(fix)
        self.bias = np.zeros(3)
        self.covariance = np.diag([b.st_noise ** 2] * 3 + [b.bias_sigma ** 2] * 3)
        self.time = time

    def rate(self, gyro: np.ndarray) -> np.ndarray:
        """The body rate the gyro gives: less the estimated bias."""
        return np.asarray(gyro, dtype=float) - self.bias

    def propagate(self, gyro: np.ndarray, dt: float) -> None:
        """One step of dt ending at this sample: the attitude turned by the mean of the last and this
        bias-corrected sample (Eq. 9, second order in a rate that changes linearly under the wheels' held
        torque), the covariance through the error's transition and the random walks."""
        assert self.attitude is not None
        if self.belief.time_tagged:
            self._steps.append(_Step(self.time, self.attitude, self.bias, self.covariance, self._gyro,
                                     np.asarray(gyro, dtype=float), dt))
            while self._steps and self._steps[0].time < self.time + dt - self.belief.fix_history - TAG_TOLERANCE:
                self._steps.popleft()
        self.time += dt
        rate = self.rate(gyro)
        mean = rate if self._gyro is None else (self.rate(self._gyro) + rate) / 2.0
        self._gyro = np.asarray(gyro, dtype=float)
        step = rotation(mean * dt)  # a turn of a cycle: its scalar part is positive, its vector part gamma
        self.attitude = compose(step, self.attitude)
        self.attitude /= np.linalg.norm(self.attitude)
        transition = np.block([[direction_cosines(step[1:]), -dt * EYE3], [ZERO3, EYE3]])  # Eq. 14
        self.covariance = transition @ self.covariance @ transition.T + self.belief.process_noise(dt)

    def update(self, fix: np.ndarray, exposure: float | None = None) -> Update:
        """A fresh star-tracker fix exposed at `exposure` (None, or a filter that ignores tags: now). At
        now: the Kalman update. Earlier: the filter taken back to the exposure (the step across it split
        there, its gyro sample interpolated), updated, and propagated again to now on the samples it
        had; refused when older than the history kept, or later than now."""
        assert self.attitude is not None
        at = self.time if exposure is None or not self.belief.time_tagged else exposure
        age = self.time - at
        if age <= TAG_TOLERANCE:
            if age < -TAG_TOLERANCE:
                return Update(np.zeros(3), math.nan, False, age, refused=f"time-tagged {-age:.3f} s after now")
            return self._update(fix, age, None)
        steps = list(self._steps)
        first = next((k for k, step in enumerate(steps) if step.time + step.dt > at + TAG_TOLERANCE), None)
        if first is None or steps[first].time > at + TAG_TOLERANCE:
            return Update(np.zeros(3), math.nan, False, age, refused=f"{age:.3f} s old, older than the "
                          f"{self.belief.fix_history:g} s of history the filter keeps", old=True)
        now = self.attitude
        across = steps[first]
        self._restore(across)
        for _ in steps[first:]:
            self._steps.pop()
        before = at - across.time
        if before > TAG_TOLERANCE:  # the sample at the exposure, on the rate's straight line over the step
            share = before / across.dt
            at_exposure = across.gyro if across.last_gyro is None else across.last_gyro + share * (across.gyro -
                                                                                                 across.last_gyro)
            self.propagate(at_exposure, before)
        else:
            before = 0.0
        update = self._update(fix, age, compose(now, conjugate(self.attitude)))
        if across.dt - before > TAG_TOLERANCE:
            self.propagate(across.gyro, across.dt - before)
        for step in steps[first + 1:]:
            self.propagate(step.gyro, step.dt)
        return update

    def _restore(self, step: _Step) -> None:
        self.time, self.attitude, self.bias = step.time, step.attitude, step.bias
        self.covariance, self._gyro = step.covariance, step.last_gyro

    def _update(self, fix: np.ndarray, age: float, carry: np.ndarray | None) -> Update:
        """The Kalman update (Joseph form) by a fix of the state as it stands, the attitude error folded into
        the quaternion and the bias corrected; refused when its chi-square exceeds the gate. `carry`: the
        turn from the fix's time to now, for the fix as it stands now."""
        assert self.attitude is not None
        unit = np.asarray(fix, dtype=float) / np.linalg.norm(fix)
        fix_now = fix if carry is None else compose(carry, unit)
        P, noise = self.covariance, self.belief.st_noise ** 2 * EYE3
        innovation = attitude_error(unit, self.attitude)
        S = P[:3, :3] + noise
        chi_square = float(innovation @ np.linalg.solve(S, innovation))
        if chi_square > self.belief.gate:
            self.rejected += 1
            return Update(innovation, chi_square, False, age, fix_now)
        K = np.linalg.solve(S, P[:3, :]).T  # P H^T S^-1, S symmetric
        correction = K @ innovation
        self.attitude = compose(rotation(correction[:3]), self.attitude)
        self.attitude /= np.linalg.norm(self.attitude)
        self.bias = self.bias + correction[3:]
        A = np.eye(6)
        A[:, :3] -= K
        self.covariance = A @ P @ A.T + K @ noise @ K.T
        return Update(innovation, chi_square, True, age, fix_now)

    @property
    def sigma(self) -> np.ndarray:
        """1 sigma per axis: the attitude's (rad), then the bias's (rad/s)."""
        return np.sqrt(np.diag(self.covariance))
