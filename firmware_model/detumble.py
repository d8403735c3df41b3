"""The detumble: the body rate braked as fast as the wheels allow, in body axes, where the linearising
feedback and its singularity play no part: bang-bang within the wheels' torque-speed envelope, linear
near rest. Its prediction in the firmware's own model of the body and the wheels gives the stop time and
state the manoeuvre is planned and announced from."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from firmware_model.wheels import WheelModel
from firmware_model.work import Work

BOTH_WAYS = np.array([np.ones(3), -np.ones(3)])


def braking_torque(omega: np.ndarray, Omega: np.ndarray, J: np.ndarray, wheels: WheelModel, period: float,
                   margin: float) -> np.ndarray:
    """Each wheel against the body rate about its axis with all it can give (margin times the torque its
    driver delivers at its speed): bang-bang, the body's kinetic energy 1/2 omega^T J omega falling as
    fast as the wheels allow, since its rate is -omega . tau (Eq. 3: the gyroscopic term does no work).
    Linear near zero rate, with the gain that would stop an axis in about two periods."""
    up, down = margin * wheels.available_torque(np.stack([Omega, Omega]), BOTH_WAYS)  # one call: both signs
    return np.clip(np.diag(J) / (2.0 * period) * omega, -down, up)


@dataclass(frozen=True)
class Stop:
    """A state of the body and its wheels in the firmware's model: where a detumble predicts the body
    comes to rest, or where a prediction starts."""

    time: float
    attitude: np.ndarray
    omega: np.ndarray
    Omega: np.ndarray


def _rates(y: list[float], tau: list[float], I0: list[list[float]], J_inv: list[list[float]],
           IA: float) -> list[float]:
    """d/dt (beta, omega, Omega) of the body and its wheels under wheel torques tau (Eqs. 1-4, 9), in plain
    floats: the prediction takes a few thousand of these, and numpy's per-call cost on 3-vectors would
    be most of it."""
    b0, b1, b2, b3, w0, w1, w2, W0, W1, W2 = y
    h0 = I0[0][0] * w0 + I0[0][1] * w1 + I0[0][2] * w2 + IA * W0  # Eq. 1
    h1 = I0[1][0] * w0 + I0[1][1] * w1 + I0[1][2] * w2 + IA * W1
    h2 = I0[2][0] * w0 + I0[2][1] * w1 + I0[2][2] * w2 + IA * W2
    r0, r1, r2 = h1 * w2 - h2 * w1 - tau[0], h2 * w0 - h0 * w2 - tau[1], h0 * w1 - h1 * w0 - tau[2]
    d0 = J_inv[0][0] * r0 + J_inv[0][1] * r1 + J_inv[0][2] * r2  # Eq. 4
    d1 = J_inv[1][0] * r0 + J_inv[1][1] * r1 + J_inv[1][2] * r2
    d2 = J_inv[2][0] * r0 + J_inv[2][1] * r1 + J_inv[2][2] * r2
    return [-0.5 * (w0 * b1 + w1 * b2 + w2 * b3),  # Eq. 9
            0.5 * (b0 * w0 + b2 * w2 - b3 * w1), 0.5 * (b0 * w1 + b3 * w0 - b1 * w2),
            0.5 * (b0 * w2 + b1 * w1 - b2 * w0),
            d0, d1, d2, tau[0] / IA - d0, tau[1] / IA - d1, tau[2] / IA - d2]  # Eq. 3


STEPS_PER_UNIT = 4  # RK4 steps of a predicted detumble per unit of background work (about a plan check's cost)
PREDICTION_STEP = 0.1  # s: the prediction's step at least, whatever the control period (at 100 Hz, a tenth the work)


class _Model:
    """The firmware's model of the body and its wheels, stepped in plain floats (see _rates)."""

    def __init__(self, I0: np.ndarray, J: np.ndarray, wheels: WheelModel) -> None:
        self.J_inv, self.inertia, self.IA = np.linalg.inv(J).tolist(), np.asarray(I0).tolist(), wheels.IA

    def step(self, y: list[float], tau: list[float], h: float) -> list[float]:
        """One RK4 step of h seconds with the wheel torques held, the quaternion renormalised."""
        args = (tau, self.inertia, self.J_inv, self.IA)
        k1 = _rates(y, *args)
        k2 = _rates([a + h / 2 * b for a, b in zip(y, k1)], *args)
        k3 = _rates([a + h / 2 * b for a, b in zip(y, k2)], *args)
        k4 = _rates([a + h * b for a, b in zip(y, k3)], *args)
        y = [a + h / 6 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(y, k1, k2, k3, k4)]
        norm = math.sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2] + y[3] * y[3])
        y[:4] = [q / norm for q in y[:4]]
        return y


def _state(stop: Stop) -> list[float]:
    return [float(v) for v in (*stop.attitude, *stop.omega, *stop.Omega)]


def _stop(time: float, y: list[float]) -> Stop:
    return Stop(time, np.array(y[:4]), np.array(y[4:7]), np.array(y[7:10]))


def predict_coast(start: Stop, until: float, I0: np.ndarray, J: np.ndarray, wheels: WheelModel,
                  period: float) -> Work[Stop]:
    """The body and wheels at `until` with zero wheel torque from `start` (the torque-free motion, Eq. 4:
    the momentum precesses through the body), in steps of the control period (at least PREDICTION_STEP)
    and a last shorter one. Background work, as predict_stop's."""
    model, y, time, h, steps = _Model(I0, J, wheels), _state(start), start.time, max(period, PREDICTION_STEP), 0
    while time < until - 1e-9:
        steps += 1
        if steps % STEPS_PER_UNIT == 0:
            yield
        dt = min(h, until - time)
        y, time = model.step(y, [0.0, 0.0, 0.0], dt), time + dt
    return _stop(until, y)


def predict_stop(start: Stop, I0: np.ndarray, J: np.ndarray, wheels: WheelModel, period: float, margin: float,
                 done_rate: float, limit: float) -> Work[Stop | None]:
    """The detumble flown in the firmware's model from `start`, a step of the control period (at least
    PREDICTION_STEP) at a time, the torque held over it, one RK4 step, until |omega| <= done_rate; None if
    it would not be done by `limit`. Background work: a unit every STEPS_PER_UNIT steps."""
    model, y, time, h, steps = _Model(I0, J, wheels), _state(start), start.time, max(period, PREDICTION_STEP), 0
    while math.sqrt(y[4] * y[4] + y[5] * y[5] + y[6] * y[6]) > done_rate:
        if time > limit:
            return None
        steps += 1
        if steps % STEPS_PER_UNIT == 0:
            yield
        tau = braking_torque(np.array(y[4:7]), np.array(y[7:10]), J, wheels, h, margin).tolist()
        y, time = model.step(y, tau, h), time + h
    return _stop(time, y)
