"""SAFE: the body brought to rest first, its momentum moved into the wheels, then the attitude it reached
held at rest; the manoeuvre tried again from there, on a stated cadence, each try an event.

Damping is the detumble's braking law (each wheel against the body rate about its axis, within the torque
its driver gives at its speed, never past its speed limit): the body's kinetic energy 1/2 omega^T J omega
only falls, since its rate is -omega . tau (Eqs. 3-4: the gyroscopic term does no work). The inertial
momentum is conserved, so the body comes to rest only where the wheels can store it; where they cannot,
the body is left as slow as the wheels allow and SAFE says so with the numbers. The hold at rest is a PD in
body axes about the attitude reached (no feedback linearisation, so no singularity, Eq. 11). No SAFE
command is ever zero volts: on a voltage-driven motor that is a brake (a current -k_m Omega / R through
the winding) that drains the wheels' momentum into the body; zero torque is the back-EMF voltage."""

from __future__ import annotations

import enum
import math

import numpy as np

from firmware_model.attitude import cross, reduced_attitude, relative_to_target
from firmware_model.detumble import BOTH_WAYS, braking_torque
from firmware_model.wheels import WheelModel

REST_RATE = 5e-5  # rad/s: below this the body is at rest and its attitude is held
HOLD_LOST = 2 * REST_RATE  # rad/s: a hold that lets the body turn this fast gives way to damping for good
SPEED_MARGIN = 0.95  # of Omega_max: no SAFE torque speeds a wheel beyond it (the planner's margin)
BOUND_MARGIN = 1.5  # on the damping time a bound states: the wheels' torque falls with their speed
HOLD_DAMPING = 1.0  # the hold's damping ratio


class Phase(enum.Enum):
    DAMPING = "damping"  # the body rate braked into the wheels (to rest, or until a coast is provably slow)
    COASTING = "coasting"  # a tumbling start's retries: zero wheel torque, each retry braking from elsewhere
    RESTING = "resting"  # at rest, the attitude reached held


def coast_rate_bound(omega: np.ndarray, J: np.ndarray) -> float:
    """rad/s: the fastest the body can turn in a coast from here. With zero wheel torque its kinetic energy
    1/2 omega^T J omega is conserved (its rate is -omega . tau, Eqs. 3-4), so |omega| never exceeds
    sqrt(omega^T J omega / lambda_min(J)), however long the coast and however the momentum precesses."""
    return math.sqrt(float(omega @ J @ omega) / float(np.min(np.linalg.eigvalsh(J))))


def rest_bound(omega: np.ndarray, Omega: np.ndarray, J: np.ndarray, wheels: WheelModel,
               margin: float) -> float | None:
    """s: how long damping from here takes at most: the kinetic energy falls at least as fast as the least
    torque a wheel gives either way (tau) times |omega| (>= sqrt(2 E / lambda_max(J))), so it is gone within
    sqrt(lambda_max omega^T J omega) / (margin tau), with BOUND_MARGIN for the torque the wheels lose as
    they speed up. None when a wheel can give no torque one way (it is at its limit: no bound holds)."""
    least = float(np.min(wheels.available_torque(np.stack([Omega, Omega]), BOTH_WAYS)))
    if least <= 0.0:
        return None
    largest = float(np.max(np.linalg.eigvalsh(J)))
    return BOUND_MARGIN * math.sqrt(largest * float(omega @ J @ omega)) / (margin * least)


def within_speed_margin(tau: np.ndarray, Omega: np.ndarray, wheels: WheelModel) -> np.ndarray:
    """The torques with none left that would speed a wheel past SPEED_MARGIN of its limit (Eq. 3: a wheel
    speeds up in the sign of its torque)."""
    return np.where((np.abs(Omega) >= SPEED_MARGIN * wheels.Omega_max) & (tau * Omega > 0), 0.0, tau)


def hold_torque(attitude: np.ndarray, held: np.ndarray, omega: np.ndarray, Omega: np.ndarray, I0: np.ndarray,
                J: np.ndarray, wheels: WheelModel, bandwidth: float, margin: float) -> np.ndarray:
    """The held attitude kept at rest: the body's angular acceleration asked -wn^2 theta - 2 zeta wn omega,
    theta = 2 gamma the small rotation from the held attitude (Eq. 11, gamma' = omega / 2 near it), through
    J omega' = h x omega - tau (Eq. 4), h = I0 omega + IA Omega (Eq. 1); each wheel within its margin."""
    theta = 2.0 * reduced_attitude(relative_to_target(attitude, held))
    h = I0 @ omega + wheels.IA * Omega
    tau = cross(h, omega) + J @ (bandwidth**2 * theta + 2.0 * HOLD_DAMPING * bandwidth * omega)
    up, down = margin * wheels.available_torque(np.stack([Omega, Omega]), BOTH_WAYS)
    return within_speed_margin(np.clip(tau, -down, up), Omega, wheels)


class SafeMode:
    """What SAFE does from the moment it is entered: its phase, the attitude it holds, its retries."""

    def __init__(self, time: float, omega: np.ndarray, Omega: np.ndarray, J: np.ndarray, wheels: WheelModel,
                 margin: float, coast_limit: float | None) -> None:
        """`coast_limit`: coast (zero wheel torque) for retries once no coast can turn the body faster
        than this (damping first until then); None: damp to rest."""
        self.phase = Phase.DAMPING
        self.coast_limit = coast_limit
        self.coast_since: float | None = None
        self.bound = rest_bound(omega, Omega, J, wheels, margin)
        self.damping_since = time
        self.held: np.ndarray | None = None
        self.retries = 0
        self.next_retry = -math.inf
        self.short_of_rest_said = False
        self.hold_lost: float | None = None  # when the hold gave way to damping (a wheel at its margin)
        self.hold_lost_said = False

    def coastable(self, omega: np.ndarray, J: np.ndarray) -> bool:
        """Damping for a coast, and no coast from here can turn the body faster than the limit."""
        return self.phase == Phase.DAMPING and self.coast_limit is not None and \
            coast_rate_bound(omega, J) <= self.coast_limit

    def coast(self, time: float) -> None:
        self.phase, self.coast_since = Phase.COASTING, time

    def damp(self, time: float, omega: np.ndarray, Omega: np.ndarray, J: np.ndarray, wheels: WheelModel,
             margin: float) -> None:
        """Stop coasting: damping to rest from now on, with a bound of its own."""
        self.phase, self.coast_limit = Phase.DAMPING, None
        self.damping_since = time
        self.bound = rest_bound(omega, Omega, J, wheels, margin)

    def torque(self, time: float, attitude: np.ndarray, omega: np.ndarray, Omega: np.ndarray, I0: np.ndarray,
               J: np.ndarray, wheels: WheelModel, period: float, margin: float, bandwidth: float) -> np.ndarray:
        if self.phase == Phase.COASTING:
            return np.zeros(3)
        rate = float(np.linalg.norm(omega))
        if self.phase == Phase.DAMPING and rate <= REST_RATE and self.hold_lost is None:
            self.phase, self.held = Phase.RESTING, np.array(attitude, dtype=float)
        if self.phase == Phase.RESTING and rate > HOLD_LOST:
            self.phase, self.hold_lost = Phase.DAMPING, time
        if self.phase == Phase.DAMPING:
            return within_speed_margin(braking_torque(omega, Omega, J, wheels, period, margin), Omega, wheels)
        assert self.held is not None
        return hold_torque(attitude, self.held, omega, Omega, I0, J, wheels, bandwidth, margin)

    def overdue(self, time: float) -> bool:
        """Damping to rest past its bound (or with none) without reaching rest, not yet said."""
        if self.phase != Phase.DAMPING or self.coast_limit is not None or self.short_of_rest_said or \
                self.hold_lost is not None:
            return False
        return self.bound is None or time > self.damping_since + self.bound
