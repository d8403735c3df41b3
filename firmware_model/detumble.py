"""The detumble: the body rate braked as fast as the wheels allow, in body axes, where the linearising
feedback and its singularity play no part: bang-bang within the wheels' torque-speed envelope, linear
near rest. Its prediction in the firmware's own model of the body and the wheels gives the stop time and
state the manoeuvre is planned and announced from."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from firmware_model.attitude import cross
from firmware_model.wheels import WheelModel

ONES = np.ones(3)


def braking_torque(omega: np.ndarray, Omega: np.ndarray, J: np.ndarray, wheels: WheelModel, period: float,
                   margin: float) -> np.ndarray:
    """Each wheel against the body rate about its axis with all it can give (margin times the torque its
    driver delivers at its speed): bang-bang, the body's kinetic energy 1/2 omega^T J omega falling as
    fast as the wheels allow, since its rate is -omega . tau (Eq. 3: the gyroscopic term does no work).
    Linear near zero rate, with the gain that would stop an axis in about two periods."""
    up, down = margin * wheels.available_torque(Omega, ONES), margin * wheels.available_torque(Omega, -ONES)
    return np.clip(np.diag(J) / (2.0 * period) * omega, -down, up)


@dataclass(frozen=True)
class Stop:
    """Where a detumble predicts the body comes to rest."""

    time: float
    attitude: np.ndarray
    omega: np.ndarray
    Omega: np.ndarray


def _rates(y: np.ndarray, tau: np.ndarray, I0: np.ndarray, J_inv: np.ndarray, IA: float) -> np.ndarray:
    """d/dt (beta, omega, Omega) of the body and its wheels under wheel torques tau (Eqs. 1-4, 9)."""
    beta, w, W = y[:4], y[4:7], y[7:10]
    w_dot = J_inv @ (cross(I0 @ w + IA * W, w) - tau)
    beta_dot = np.concatenate([[-0.5 * w @ beta[1:]], 0.5 * (beta[0] * w + cross(beta[1:], w))])
    return np.concatenate([beta_dot, w_dot, tau / IA - w_dot])


def predict_stop(time: float, attitude: np.ndarray, omega: np.ndarray, Omega: np.ndarray, I0: np.ndarray,
                 J: np.ndarray, wheels: WheelModel, period: float, margin: float, done_rate: float,
                 limit: float) -> Stop | None:
    """The detumble flown in the firmware's model, one control period at a time (the torque held, one RK4
    step), until |omega| <= done_rate; None if it would not be done by `limit`."""
    J_inv, IA, h = np.linalg.inv(J), wheels.IA, period
    y = np.concatenate([attitude, omega, Omega]).astype(float)
    while np.linalg.norm(y[4:7]) > done_rate:
        if time > limit:
            return None
        tau = braking_torque(y[4:7], y[7:10], J, wheels, period, margin)
        k1 = _rates(y, tau, I0, J_inv, IA)
        k2 = _rates(y + h / 2 * k1, tau, I0, J_inv, IA)
        k3 = _rates(y + h / 2 * k2, tau, I0, J_inv, IA)
        k4 = _rates(y + h * k3, tau, I0, J_inv, IA)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        y[:4] /= np.linalg.norm(y[:4])
        time += period
    return Stop(time, y[:4], y[4:7], y[7:10])
