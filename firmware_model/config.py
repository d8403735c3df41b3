"""What the flight software is loaded with: its belief of the body and its wheels, the manoeuvre, and the
settings of its guidance, planner and mode machine."""

from __future__ import annotations

import enum
import functools
from dataclasses import dataclass, field

import numpy as np

from firmware_model.mekf import SensorBelief
from firmware_model.wheels import WheelModel

ARCSEC = np.pi / (180.0 * 3600.0)  # rad
# The filter's tuning when nothing else is loaded: the bench's ideal sensors as the ICD carries them. The
# star tracker's quaternion is quantised at 1e-7 per component (0.012 arcsec per axis); the gyro, at
# 1e-7 rad/s, is ideal, but the propagation over a cycle of a turning body is not: its model error (3e-5
# rad a cycle for the envelope's fastest tumbles, 0.35 rad/s braked at full torque) is carried as an
# angle random walk of 1e-3 rad/s/sqrt(Hz), so each fix is trusted over the propagated attitude, as the
# firmware did before it had a filter (the same terminal errors to every digit), and none is refused. A
# small bias allowed for (1e-7 rad/s, walking 1e-9 rad/s/sqrt(s)); a fix refused beyond the chi-square
# (3 degrees of freedom) that a consistent one exceeds once in 10^4. Flight sensors need their own
# belief (`[estimator]`).
DEFAULT_BELIEF = SensorBelief(gyro_noise_density=1e-3, gyro_bias_random_walk=1e-9, st_noise=0.012 * ARCSEC,
                              bias_sigma=1e-7, gate=21.1075)


class Guidance(enum.Enum):
    OPEN_LOOP = "open_loop"  # the paper's command generator, optionally with the regulator
    DISCRETE = "discrete"  # re-solve the terminal problem on the sampled double integrators each sample


@dataclass(frozen=True)
class AutopilotConfig:
    I0: np.ndarray  # the firmware's belief of the system inertia
    wheels: WheelModel
    belief: SensorBelief = DEFAULT_BELIEF  # of the sensors: the estimator's tuning
    period: float = 0.1
    target: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    t_final: float = 100.0  # the requested arrival; the planner moves it later when the wheels cannot meet it
    latest_arrival: float = 1000.0  # s: what telemetry can announce: no plan ends later
    # s: no plan ends later but SAFE's retries from rest, which take any route to latest_arrival (a slow route
    # beats none; a faster one is looked for first, by SAFE's coasting retries)
    planning_horizon: float = 1000.0
    waypoints: tuple[tuple[float, np.ndarray], ...] = ()  # (time, quaternion): path following
    guidance: Guidance = Guidance.OPEN_LOOP
    regulator: bool = False
    regulator_bandwidth: float = 0.3  # rad/s
    hold_bandwidth: float = 1.0  # rad/s
    # the regulator gains (firmware_model.regulator) the software is loaded with, by (period, bandwidth):
    # computed on the ground; one not loaded is computed as the software starts
    regulator_gains: dict[tuple[float, float], np.ndarray] = field(default_factory=dict)
    # rad/s^2/sqrt(Hz): the unmodelled angular acceleration the LQG hold believes in (firmware_model.hold); 0: the
    # hold is fed the gyro-stellar estimate as it is
    hold_acceleration_density: float = 0.0
    terminal_horizon: float = 3.0  # s: the last stretch of a plan flown as it stands, with the hold's gains
    saturation_reset: bool = True
    reset_interval: float = 1.0  # s: while a wheel stays saturated, a re-plan at most this often
    fallback: bool = True  # a detumble first, or a path through an intermediate attitude, when the direct slew fails
    min_gamma0: float = 0.1
    detumbled_rate: float = 1e-3  # rad/s: a detumble ends below this body rate
    arrival_attitude: float = 1e-3  # rad: at the planned arrival, HOLD within this of the target, else re-plan
    arrival_rate: float = 1e-3  # rad/s: and with the body rate within this
    zoh_midpoint: bool = True  # evaluate Eq. 24 half-way through the sample it is held for
    sensor_timeout: int = 3  # cycles without gyro or tachometers before SAFE
    retry_period: float = 1.0  # s between planning attempts after guidance refused
    # s: a retry from SAFE of a tumbling start coasts (zero wheel torque) this long, planning meanwhile, before its
    # detumble brakes: each retry then brakes from another place along the tumble's precession
    coast_lead: float = 10.0
    safe_coast_limit: float = 200.0  # s: SAFE's coasting retries of a tumbling start end this long after it began
    safe_retry_period: float = 60.0  # s between SAFE's retries from rest, the first as soon as it is at rest
    safe_hold_bandwidth: float = 0.2  # rad/s: SAFE's hold of the attitude it came to rest in
    step_budget_share: float = 0.2  # of the period a control step may take (the execution-time monitor's budget)
    planning_unit_cost: float = 0.6e-3  # s a unit of background planning is taken to cost (measured: 0.1-1.0 ms)
    planning_time: float = 4e-3  # s of a step planning may take, and at most half the step's budget
    plan_deadline: float = 1.0  # s: a plan not made by then is late (an event, and an overrun)

    @property
    def step_budget(self) -> float:
        """s: what one control step may take of the flight computer's time."""
        return self.step_budget_share * self.period

    @property
    def planning_slice(self) -> int:
        """Units of planning work per control step, what fits in its share of the step at the units'
        assumed cost (at least one). A count fixed by the configuration, never a clock: in lock-step a plan
        takes effect at the same cycle on any machine."""
        return max(1, int(min(self.planning_time, self.step_budget / 2) / self.planning_unit_cost))

    @functools.cached_property
    def J(self) -> np.ndarray:
        return self.I0 - self.wheels.IA * np.eye(3)  # Eq. 17
