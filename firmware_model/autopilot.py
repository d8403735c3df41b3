"""The flight software: modes, guidance, the linearising interface and the saturation reset.

Called once per control period with what the sensors said; returns wheel voltages. No I/O."""

from __future__ import annotations

import enum
import functools
from dataclasses import dataclass, field

import numpy as np

from firmware_model.attitude import (
    body_momentum,
    compose,
    inertial_momentum,
    reduced_attitude,
    relative_to_target,
    scalar_part,
)
from firmware_model.linearization import to_physical, to_transformed, torque_to_u, u_to_torque
from firmware_model.path import path_trajectory
from firmware_model.regulator import correction, discrete_terminal_input, regulator_gain
from firmware_model.terminal import CommandGenerator, GuidanceRefusedError, detumble_first, plan_terminal
from firmware_model.trajectory import Trajectory, quintic
from firmware_model.wheels import WheelModel


class Mode(enum.IntEnum):
    ACQUIRE = 0
    SLEW = 1
    HOLD = 2
    SAFE = 3


class Guidance(enum.Enum):
    OPEN_LOOP = "open_loop"  # the paper's command generator, optionally with the regulator
    DISCRETE = "discrete"  # re-solve the terminal problem on the sampled double integrators each sample


@dataclass(frozen=True)
class AutopilotConfig:
    I0: np.ndarray  # the firmware's belief of the system inertia
    wheels: WheelModel
    period: float = 0.1
    target: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    t_final: float = 100.0
    waypoints: tuple[tuple[float, np.ndarray], ...] = ()  # (time, quaternion): path following
    guidance: Guidance = Guidance.OPEN_LOOP
    regulator: bool = False
    regulator_bandwidth: float = 0.3  # rad/s
    hold_bandwidth: float = 0.3  # rad/s
    saturation_reset: bool = True
    fallback: bool = True
    min_gamma0: float = 0.1
    zoh_midpoint: bool = True  # evaluate Eq. 24 half-way through the sample it is held for
    sensor_timeout: int = 3  # cycles without gyro or tachometers before SAFE
    retry_period: float = 1.0  # s between planning attempts after guidance refused

    @functools.cached_property
    def J(self) -> np.ndarray:
        return self.I0 - self.wheels.IA * np.eye(3)  # Eq. 17


@dataclass(frozen=True)
class Measurement:
    """One control cycle's sensor data; None where no valid frame arrived."""

    time: float
    gyro: np.ndarray | None
    tach: np.ndarray | None
    attitude: np.ndarray | None  # a fresh star-tracker quaternion, scalar first


def _zero() -> np.ndarray:
    return np.zeros(3)


@dataclass(kw_only=True)
class Command:
    """What one control step decided: the wheel voltages, and for telemetry the state it acted on."""

    mode: Mode
    replans: int
    t_final: float
    voltages: np.ndarray = field(default_factory=_zero)
    torque: np.ndarray = field(default_factory=_zero)
    saturated: np.ndarray = field(default_factory=lambda: np.zeros(3, dtype=bool))
    x1: np.ndarray = field(default_factory=_zero)
    x2: np.ndarray = field(default_factory=_zero)
    x1_nominal: np.ndarray = field(default_factory=_zero)
    x2_nominal: np.ndarray = field(default_factory=_zero)
    u_nominal: np.ndarray = field(default_factory=_zero)
    u_correction: np.ndarray = field(default_factory=_zero)
    events: list[str] = field(default_factory=list)


ZERO = np.zeros(3)
ZERO.flags.writeable = False  # shared: nothing may write into it
BRAKING_MARGINS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6)  # gamma0 kept during a detumble, tried in turn


class Autopilot:
    def __init__(self, config: AutopilotConfig) -> None:
        self.config = config
        self.mode = Mode.ACQUIRE
        self.replans = 0
        self.t_final = config.t_final
        self.h_inertial: np.ndarray | None = None
        self.attitude: np.ndarray | None = None
        self.nominal: CommandGenerator | Trajectory | None = None
        self.saturated = np.zeros(3, dtype=bool)
        self.events: list[str] = []
        self._last_gyro: np.ndarray | None = None
        self._last_tach: np.ndarray | None = None
        self._missing = 0
        self._next_attempt = -np.inf
        self._regulator = regulator_gain(config.period, config.regulator_bandwidth)
        self._hold = regulator_gain(config.period, config.hold_bandwidth)

    @property
    def _momentum(self) -> np.ndarray:
        assert self.h_inertial is not None, "h^I is measured at acquisition, before any guidance"
        return self.h_inertial

    def _transition(self, mode: Mode, time: float, reason: str) -> None:
        self.events.append(f"t={time:.3f} s {self.mode.name} -> {mode.name}: {reason}")
        self.mode = mode

    def _note(self, time: float, message: str) -> None:
        self.events.append(f"t={time:.3f} s {message}")

    def _idle(self) -> Command:
        return Command(mode=self.mode, replans=self.replans, t_final=self.t_final, saturated=self.saturated.copy(),
                       events=self._take_events())

    def _take_events(self) -> list[str]:
        events, self.events = self.events, []
        return events

    def _propagate_attitude(self, m: Measurement, gyro: np.ndarray) -> None:
        """Star tracker when fresh, else the last estimate carried forward by the gyro (Eq. 9, exact for a
        constant rate)."""
        if m.attitude is not None:
            self.attitude = np.asarray(m.attitude, dtype=float) / np.linalg.norm(m.attitude)
        elif self.attitude is not None:
            angle = np.linalg.norm(gyro) * self.config.period
            axis = gyro / np.linalg.norm(gyro) if angle > 0 else ZERO
            step = np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])
            self.attitude = compose(step, self.attitude)

    def step(self, m: Measurement) -> Command:
        cfg = self.config
        if m.gyro is None or m.tach is None:
            self._missing += 1
        else:
            self._missing = 0
            self._last_gyro, self._last_tach = np.asarray(m.gyro, float), np.asarray(m.tach, float)
        if self._missing >= cfg.sensor_timeout and self.mode != Mode.SAFE:
            self._transition(Mode.SAFE, m.time, f"no valid gyro or tachometer data for {self._missing} cycles")
        if self._last_gyro is None or self._missing >= cfg.sensor_timeout:
            return self._idle()
        gyro, tach = self._last_gyro, self._last_tach
        assert tach is not None  # set with the gyro
        self._propagate_attitude(m, gyro)
        if self.attitude is None:
            return self._idle()
        relative = relative_to_target(self.attitude, cfg.target)
        gamma = reduced_attitude(relative)
        omega = gyro
        if self.mode in (Mode.ACQUIRE, Mode.SAFE):
            if m.time < self._next_attempt or not self._acquire(m.time, gamma, omega, tach):
                return self._idle()
        if scalar_part(gamma) <= 0.2 * cfg.min_gamma0:
            if self.mode != Mode.SAFE:
                self._transition(Mode.SAFE, m.time, f"gamma0 = {scalar_part(gamma):.3g}: the attitude is at the "
                                                    "feedback singularity (Eq. 11)")
            return self._idle()
        x1, x2 = to_transformed(gamma, omega)
        if self.mode == Mode.SLEW and m.time >= self.t_final - 1e-9:
            self._transition(Mode.HOLD, m.time, "target time reached")
        u_nom, x1_nom, x2_nom, du = self._guidance(m.time, x1, x2)
        u = u_nom + du
        tau = self._torque(gamma, omega, u)
        volts, clamped = cfg.wheels.voltage_for_torque(tau, tach, cfg.period)
        if not np.all(np.isfinite(volts)):
            self._transition(Mode.SAFE, m.time, "the control law produced a non-finite voltage")
            return self._idle()
        self._saturation(m.time, clamped, x1, x2, gamma, omega)
        return Command(mode=self.mode, replans=self.replans, t_final=self.t_final, voltages=volts, torque=tau,
                       saturated=clamped, x1=x1, x2=x2, x1_nominal=x1_nom, x2_nominal=x2_nom, u_nominal=u_nom,
                       u_correction=du, events=self._take_events())

    def _acquire(self, time: float, gamma: np.ndarray, omega: np.ndarray, tach: np.ndarray) -> bool:
        cfg = self.config
        self.h_inertial = inertial_momentum(gamma, omega, tach, cfg.I0, cfg.wheels.IA * np.ones(3))  # Eq. 13
        x1, x2 = to_transformed(gamma, omega)
        if self.t_final - time < 2 * cfg.period:
            self.t_final = time + max(10.0, 2 * cfg.period)
            self._note(time, f"target time extended to {self.t_final:.2f} s: no time left after re-acquisition")
        try:
            self.nominal = self._plan(time, x1, x2)
        except GuidanceRefusedError as refusal:
            if self.mode != Mode.SAFE:
                self._transition(Mode.SAFE, time, f"guidance refused: {refusal}")
            self._next_attempt = time + cfg.retry_period  # planning is costly: not every sample
            return False
        h = np.round(self.h_inertial, 5)
        self._transition(Mode.SLEW, time,
                         f"h^I = {h.tolist()} N m s measured; slewing to arrive at {self.t_final:.2f} s")
        return True

    def _plan(self, time: float, x1: np.ndarray, x2: np.ndarray) -> CommandGenerator | Trajectory:
        cfg = self.config
        if cfg.waypoints:
            points = [(t, reduced_attitude(relative_to_target(np.asarray(q, float), cfg.target)))
                      for t, q in cfg.waypoints if t > time]
            return path_trajectory(x1, x2, time, points, self.t_final, cfg.min_gamma0)
        trajectory, report, fallback = plan_terminal(x1, x2, time, self.t_final, cfg.min_gamma0, cfg.fallback)
        if not fallback:
            return CommandGenerator(x1, x2, time, self.t_final)
        why = f"Appendix C rejects the direct slew (gamma0 would fall to {report.min_gamma0:.3g})"
        # braking nearer the singularity leaves more room but needs more torque: take the first margin that fits
        for margin in sorted({cfg.min_gamma0, *(m for m in BRAKING_MARGINS if m >= cfg.min_gamma0)}):
            trajectory = detumble_first(x1, x2, time, self.t_final, margin)
            if self._feasible(trajectory):
                self._note(time, f"{why}; detumbling first, keeping gamma0 >= {margin}")
                return trajectory
        raise GuidanceRefusedError(f"{why}, and no detumble within the wheels' torque and speed limits brakes it")

    def _guidance(self, time: float, x1: np.ndarray, x2: np.ndarray):
        cfg = self.config
        lead = cfg.period / 2 if cfg.zoh_midpoint else 0.0
        if self.mode == Mode.HOLD:
            return ZERO, ZERO, ZERO, correction(self._hold, x1, x2, ZERO, ZERO)
        steps = max(1, round((self.t_final - time) / cfg.period))
        if cfg.guidance == Guidance.DISCRETE and isinstance(self.nominal, CommandGenerator):
            return discrete_terminal_input(x1, x2, cfg.period, steps), x1, x2, ZERO
        x1_nom, x2_nom, _ = self._nominal_state(time)
        _, _, u_nom = self._nominal_state(time + lead)
        if cfg.guidance == Guidance.DISCRETE:  # dead-beat on the deviation from the planned path
            du = discrete_terminal_input(x1 - x1_nom, x2 - x2_nom, cfg.period, steps)
        elif cfg.regulator and not self.saturated.any():  # frozen while saturated: no wind-up
            du = correction(self._regulator, x1, x2, x1_nom, x2_nom)
        else:
            du = ZERO
        return u_nom, x1_nom, x2_nom, du

    def _nominal_state(self, time: float):
        if isinstance(self.nominal, CommandGenerator):
            generator = self.nominal
            if time > generator.time:
                generator.advance(time - generator.time)
            return generator.x1.copy(), generator.x2.copy(), generator.u.copy()
        assert self.nominal is not None  # planned at acquisition, before any guidance
        return self.nominal.state(time)

    def _torque(self, gamma: np.ndarray, omega: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Eq. 24, at the state predicted half-way through the sample when zoh_midpoint is set."""
        cfg = self.config
        if cfg.zoh_midpoint:
            x1, x2 = to_transformed(gamma, omega)
            half = cfg.period / 2
            gamma, omega = to_physical(x1 + x2 * half + u * half**2 / 2, x2 + u * half)
        return u_to_torque(gamma, omega, u, cfg.J, self._momentum)

    def _saturation(self, time: float, clamped: np.ndarray, x1: np.ndarray, x2: np.ndarray, gamma: np.ndarray,
                    omega: np.ndarray) -> None:
        for i in np.flatnonzero(clamped & ~self.saturated):
            self._note(time, f"wheel {i + 1} saturated: the demanded torque exceeds what the driver can deliver")
        leaving = self.saturated.any() and not clamped.any()
        self.saturated = clamped.copy()
        if not leaving or self.mode != Mode.SLEW:
            return
        self._note(time, "wheels out of saturation")
        if self.config.saturation_reset:
            self._reset(time, x1, x2, gamma, omega)

    def _reset(self, time: float, x1: np.ndarray, x2: np.ndarray, gamma: np.ndarray, omega: np.ndarray) -> None:
        """Restart from the measured state with a minimum-jerk profile whose torque starts and ends at
        zero, stretched until the wheels can follow it."""
        cfg = self.config
        start_u = torque_to_u(gamma, omega, ZERO, cfg.J, self._momentum)
        duration = max(self.t_final - time, 4 * cfg.period)
        for _ in range(12):
            plan = Trajectory((quintic(time, time + duration, (x1, x2, start_u), (ZERO, ZERO, ZERO)),))
            if self._feasible(plan):
                break
            duration *= 1.15
        else:
            self._note(time, "no re-plan within the wheel limits found in 12 extensions; flying the longest")
        self.nominal = plan
        self.replans += 1
        if time + duration > self.t_final + 1e-9:
            self._note(time, f"target time extended from {self.t_final:.2f} s to {time + duration:.2f} s "
                             "so that the wheels can follow")
        self.t_final = time + duration
        self._note(time, f"re-planned from the measured state (re-plan {self.replans})")

    def _feasible(self, plan: Trajectory, margin: float = 0.85) -> bool:
        """Would the wheels deliver the plan's torques (Eq. 24) at the speeds the momentum forces on them?"""
        cfg = self.config
        for t in np.linspace(plan.start, plan.end, 80):
            x1, x2, u = plan.state(t)
            if scalar_part(x1) <= cfg.min_gamma0:
                return False
            gamma, omega = to_physical(x1, x2)
            tau = u_to_torque(gamma, omega, u, cfg.J, self._momentum)
            Omega = (body_momentum(gamma, self._momentum) - cfg.I0 @ omega) / cfg.wheels.IA
            if np.any(np.abs(tau) > margin * cfg.wheels.available_torque(Omega, tau)):
                return False
        return True
