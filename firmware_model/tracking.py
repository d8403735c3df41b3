"""Guidance along the active leg: the nominal input and state the plan gives (Eq. 20), the correction that
keeps the body on it (the regulator, the dead-beat re-solve of Eq. 27, or the hold's gains near the end and
at the target, with the LQG hold's state there), and the wheel torques through Eq. 24. No mode logic: the
mode machine says whether it holds and whether a wheel is saturated."""

from __future__ import annotations

import numpy as np

from firmware_model.attitude import reduced_attitude, relative_to_target
from firmware_model.config import AutopilotConfig, Guidance
from firmware_model.hold import HoldFilter
from firmware_model.linearization import to_physical, u_to_torque
from firmware_model.planner import Plan
from firmware_model.regulator import correction, loaded_gain
from firmware_model.terminal import SampledTerminalPlan, discrete_terminal_input

ZERO = np.zeros(3)
ZERO.flags.writeable = False  # shared: nothing may write into it

Nominal = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # u, x1, x2 nominal and the correction


class Tracking:
    def __init__(self, config: AutopilotConfig) -> None:
        self.config = config
        self._regulator = loaded_gain(config.regulator_gains, config.period, config.regulator_bandwidth)
        self._hold = loaded_gain(config.regulator_gains, config.period, config.hold_bandwidth)
        self.hold_filter = None if config.hold_acceleration_density <= 0 else HoldFilter(
            config.period, config.belief.gyro_noise_density, config.belief.st_noise, config.hold_acceleration_density)
        self._kept: tuple[Plan, SampledTerminalPlan] | None = None  # the plan being re-solved, and as it was kept

    def stop_hold(self) -> None:
        if self.hold_filter is not None:
            self.hold_filter.stop()

    def held_state(self, held: HoldFilter, x1: np.ndarray, x2: np.ndarray,
                   fix: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The LQG hold's state (firmware_model.hold), started from the gyro-stellar estimate as HOLD
        begins, then corrected by the gyro's x2 and each accepted fix: x1, x2 and the body rate."""
        if held.x is None:
            held.start(x1, x2)
        else:
            seen = None if fix is None else reduced_attitude(relative_to_target(fix, self.config.target))
            x1, x2 = held.correct(x2, seen)
        return x1, x2, to_physical(x1, x2)[1]

    def guidance(self, time: float, plan: Plan, x1: np.ndarray, x2: np.ndarray, holding: bool,
                 saturated: bool) -> Nominal:
        cfg = self.config
        if holding:
            return ZERO, ZERO, ZERO, correction(self._hold, x1, x2, ZERO, ZERO)
        steps = max(1, round((plan.end - time) / cfg.period))
        last = cfg.guidance == Guidance.DISCRETE and steps * cfg.period <= cfg.terminal_horizon + 1e-9
        if cfg.guidance == Guidance.DISCRETE and plan.resolvable and not last:  # Eq. 27 re-solved from the state
            return discrete_terminal_input(x1, x2, cfg.period, steps), x1, x2, ZERO
        flown = self._as_it_stands(time, plan, x1, x2, steps) if last else plan
        lead = cfg.period / 2 if cfg.zoh_midpoint else 0.0
        x1_nom, x2_nom, _ = flown.state(time)
        _, _, u_nom = flown.state(time + lead)
        if last:  # the hold's gains, not a dead-beat one that grows as 1 / (time to go)^2 on sensor noise
            du = correction(self._hold, x1, x2, x1_nom, x2_nom)
        elif cfg.guidance == Guidance.DISCRETE:  # dead-beat on the deviation from the planned path
            du = discrete_terminal_input(x1 - x1_nom, x2 - x2_nom, cfg.period, steps)
        elif cfg.regulator and not saturated:  # frozen while saturated: no wind-up
            du = correction(self._regulator, x1, x2, x1_nom, x2_nom)
        else:
            du = ZERO
        return u_nom, x1_nom, x2_nom, du

    def _as_it_stands(self, time: float, plan: Plan, x1: np.ndarray, x2: np.ndarray,
                      steps: int) -> Plan | SampledTerminalPlan:
        """The plan for the last terminal_horizon of a leg: a path as planned; a plan the guidance re-solves
        each sample, re-solved once more where the horizon begins and then kept."""
        if not plan.resolvable:
            return plan
        if self._kept is None or self._kept[0] is not plan:
            self._kept = (plan, SampledTerminalPlan(x1, x2, time, self.config.period, steps))
        return self._kept[1]

    def torque(self, x1: np.ndarray, x2: np.ndarray, omega: np.ndarray, u: np.ndarray, h: np.ndarray) -> np.ndarray:
        """Eq. 24, at the state predicted half-way through the sample when zoh_midpoint is set."""
        cfg = self.config
        gamma = x1
        if cfg.zoh_midpoint:
            half = cfg.period / 2
            gamma, omega = to_physical(x1 + x2 * half + u * half**2 / 2, x2 + u * half)
        return u_to_torque(gamma, omega, u, cfg.J, h)
