"""The flight software's mode machine: ACQUIRE, then DETUMBLE when the planner brakes the tumble first,
SLEW along the planned legs, HOLD at the target; SAFE when it cannot go on. Each cycle: the estimator's
state, the guidance along the active leg, the linearising interface (Eq. 24) and the wheel voltages; the
planner when a manoeuvre is to be made or remade. Called once per control period; no I/O."""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from firmware_model.attitude import inertial_momentum, reduced_attitude, relative_to_target, rotation_angle, scalar_part
from firmware_model.config import AutopilotConfig, Guidance
from firmware_model.detumble import braking_torque
from firmware_model.estimator import AttitudeEstimator, Estimate, Measurement
from firmware_model.hold import HoldFilter
from firmware_model.linearization import to_physical, to_transformed, u_to_torque
from firmware_model.planner import TORQUE_MARGIN, Flight, Leg, Plan, Planner, StorageExceededError
from firmware_model.regulator import correction, regulator_gain
from firmware_model.safe import Phase, SafeMode, coast_rate_bound
from firmware_model.terminal import GuidanceRefusedError, SampledTerminalPlan, discrete_terminal_input
from firmware_model.work import Task, Work

__all__ = ["Autopilot", "AutopilotConfig", "Command", "Guidance", "Measurement", "Mode"]


class Mode(enum.IntEnum):
    ACQUIRE = 0
    SLEW = 1
    HOLD = 2
    SAFE = 3
    DETUMBLE = 4


def _zero() -> np.ndarray:
    return np.zeros(3)


@dataclass(kw_only=True)
class Command:
    """What one control step decided: the wheel voltages, and for telemetry the state it acted on."""

    mode: Mode
    replans: int
    t_final: float  # the planned arrival
    arrival_moved: bool = False  # the planned arrival is later than the one requested
    planning: bool = False  # a plan is being made in the background; the step flew the wait's command
    late_plans: int = 0  # plans not made by plan_deadline after they were asked for, so far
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
LEARNED_MARGIN = 0.8  # each re-plan after a saturation asks this much less of the wheels than the last
LOWEST_MARGIN = 0.3
STORAGE_CHANGE = 1e-3  # a storage refusal is tried again once an external torque changed |h| by this fraction


class Waiting(enum.Enum):
    """What the mode machine flies while a plan is made."""

    COAST = "zero wheel torque"
    BRAKE = "braking on"
    SAFE = "SAFE's damping or hold at rest"


@dataclass
class Planning:
    """A plan being made in the background, a bounded slice of it each control step."""

    task: Task[Flight]
    asked: float  # s
    why: str
    taken_up: Callable[[Estimate, Flight], None]  # what the mode machine does with it once made
    waiting: Waiting
    requested: float  # the arrival asked for
    retry: bool = False  # SAFE trying again: its start and its refusal are SAFE's own events
    late: bool = False


class Autopilot:
    def __init__(self, config: AutopilotConfig) -> None:
        self.config = config
        self.estimator = AttitudeEstimator(config.period, config.sensor_timeout, config.belief)
        self.planner = Planner(config)
        self.mode = Mode.ACQUIRE
        self.replans = 0
        self.t_final = config.t_final
        self.h_inertial: np.ndarray | None = None  # in the target's frame (Eq. 13), measured at acquisition
        self.legs: tuple[Leg, ...] = ()
        self.saturated = np.zeros(3, dtype=bool)
        self._last_clamped = np.full(3, -np.inf)  # when each wheel was last saturated
        self.events: list[str] = []
        self._next_reset = -np.inf  # re-plans while saturated or off target: no more often than reset_interval
        self._margin = TORQUE_MARGIN  # of the wheels' torque the plans use; lowered when they gave less
        self._regulator = regulator_gain(config.period, config.regulator_bandwidth)
        self._hold = regulator_gain(config.period, config.hold_bandwidth)
        self._hold_filter = None if config.hold_acceleration_density <= 0 else HoldFilter(
            config.period, config.belief.gyro_noise_density, config.belief.st_noise, config.hold_acceleration_density)
        self._fix: np.ndarray | None = None  # this cycle's star-tracker fix, if the filter accepted it
        self._kept: tuple[Plan, SampledTerminalPlan] | None = None  # the plan being re-solved, and as it was kept
        self._unstorable: np.ndarray | None = None  # the momentum a storage refusal was for: no retry while it holds
        self.planning: Planning | None = None
        self.planning_units = 0  # units of planning work done in the last step (at most config.planning_slice)
        self.late_plans = 0
        self._brake_at = -np.inf  # a detumble coasts until then
        self.safe_mode: SafeMode | None = None  # SAFE's state, from its first estimate in SAFE
        self._Omega = np.zeros(3)  # the wheel speeds last estimated: zero torque without a fresh estimate
        self._start_rate: float | None = None  # |omega| at the first estimate: SAFE never coasts faster
        self._reacquire = False  # SAFE was entered blind: plan again at the first estimate
        self._safe_after = Mode.ACQUIRE  # the mode SAFE was entered from

    @property
    def _momentum(self) -> np.ndarray:
        assert self.h_inertial is not None, "h^I is measured at acquisition, before any guidance"
        return self.h_inertial

    def _transition(self, mode: Mode, time: float, reason: str) -> None:
        self.events.append(f"t={time:.3f} s {self.mode.name} -> {mode.name}: {reason}")
        self.mode = mode
        if self._hold_filter is not None and mode != Mode.HOLD:
            self._hold_filter.stop()

    def _note(self, time: float, message: str) -> None:
        self.events.append(f"t={time:.3f} s {message}")

    def _command(self, **values: object) -> Command:
        events, self.events = self.events, []
        return Command(mode=self.mode, replans=self.replans, t_final=self.t_final,
                       arrival_moved=self.t_final > self.config.t_final + 1e-6, saturated=self.saturated.copy(),
                       planning=self.planning is not None, late_plans=self.late_plans, events=events,
                       **values)  # type: ignore[arg-type]

    def _enter_safe(self, time: float, reason: str) -> None:
        if self.mode != Mode.SAFE:
            self._safe_after = self.mode
            self._transition(Mode.SAFE, time, reason)
            self.safe_mode = None

    def _blind_safe(self, time: float, reason: str) -> Command:
        """SAFE entered with no estimate to act on: zero wheel torque at the wheel speeds last estimated."""
        self._enter_safe(time, reason)
        self._reacquire = True  # nothing was refused: the manoeuvre is planned again once the sensors are back
        cfg = self.config
        volts, _ = cfg.wheels.voltage_for_torque(ZERO, self._Omega, cfg.period)
        return self._command(voltages=volts)

    def step(self, m: Measurement) -> Command:
        self.planning_units = 0
        estimate = self.estimator.update(m)
        fix = self.estimator.fix
        self._fix = m.attitude if fix is not None and fix.accepted else None
        if fix is not None and not fix.accepted:
            self._note(m.time, f"star-tracker fix refused: chi-square {fix.chi_square:.3g} beyond the gate "
                               f"{self.config.belief.gate:.3g}, {np.degrees(np.linalg.norm(fix.innovation)) * 3600:.1f}"
                               f" arcsec from the prediction ({self.estimator.filter.rejected} refused so far)")
        if self.estimator.silent:
            return self._blind_safe(m.time, f"no valid gyro or tachometer data for {self.estimator.missing} cycles")
        if estimate is None:
            return self._command()
        self._Omega = estimate.Omega
        if self._start_rate is None:
            self._start_rate = float(np.linalg.norm(estimate.omega))
        if self.planning is not None:
            self._work_on_plan(estimate)
            if self.planning is not None:
                return self._wait(estimate)
        if self.mode == Mode.ACQUIRE and not self._acquire(estimate) and self.planning is not None:
            return self._wait(estimate)
        return self._fly(estimate)

    def _fly(self, e: Estimate) -> Command:
        """The step of the mode the machine is in now (a step that changed it flies the new one: never a
        cycle of zero volts, which brakes the wheels)."""
        if self.mode == Mode.SAFE:
            return self._in_safe(e)
        if self.mode == Mode.DETUMBLE:
            return self._detumble(e)
        return self._slew(e)

    def _acquire(self, e: Estimate, brake_at: float | None = None, waiting: Waiting | None = None) -> bool:
        """Plan the manoeuvre from the estimated state (the first time, or as SAFE's retry): True when the
        plan was made in this step and taken up."""
        cfg = self.config
        gamma = reduced_attitude(relative_to_target(e.attitude, cfg.target))
        self.h_inertial = inertial_momentum(gamma, e.omega, e.Omega, cfg.I0, cfg.wheels.IA * np.ones(3))  # Eq. 13
        requested, extended = self.t_final, ""
        if requested - e.time < 2 * cfg.period:
            requested = e.time + max(10.0, 2 * cfg.period)
            extended = f" (target time extended to {requested:.2f} s: no time left after re-acquisition)"

        def acquired(e: Estimate, flight: Flight) -> None:
            h = np.round(self._momentum, 5)
            first = "braking the tumble, then " if flight.detumble else ""
            if flight.brake_at is not None:
                self._brake_at = flight.brake_at
                first = f"coasting until t = {flight.brake_at:.2f} s, braking the tumble, then "
            self._transition(Mode.DETUMBLE if flight.detumble else Mode.SLEW, e.time,
                             f"h^I = {h.tolist()} N m s measured; {first}slewing to arrive at {self.t_final:.2f} s"
                             + extended)

        tumbling = bool(np.linalg.norm(e.omega) > cfg.detumbled_rate)  # braking is what a plan for it starts with
        if waiting is None:
            waiting = Waiting.BRAKE if tumbling and brake_at is None else Waiting.COAST
        self._plan(e, self.planner.planning(e, self._momentum, requested, margin=self._margin, brake_at=brake_at),
                   requested, "the manoeuvre", acquired, waiting)
        return self.planning is None and self.mode in (Mode.SLEW, Mode.DETUMBLE)

    def _unstorable_still(self) -> bool:
        """The momentum is what the wheels could not store: planning again would be refused again."""
        if self._unstorable is None or self.h_inertial is None:
            return False
        return bool(np.linalg.norm(self.h_inertial - self._unstorable) <= STORAGE_CHANGE * np.linalg.norm(
            self._unstorable))

    def _in_safe(self, e: Estimate) -> Command:
        """SAFE's step: its law (coasting while a tumbling start's retries brake from further along the tumble,
        else damping into the wheels, then the hold at rest), and its retries when they are due."""
        cfg = self.config
        safe = self.safe_mode
        if safe is None:
            safe = self.safe_mode = self._begin_safe(e)
        if safe.overdue(e.time):
            safe.short_of_rest_said = True
            bound = "no bound holds" if safe.bound is None else f"its bound {safe.bound:.1f} s"
            self._note(e.time, f"SAFE: not at rest {e.time - safe.damping_since:.1f} s into damping ({bound}): "
                               f"|omega| = {np.linalg.norm(e.omega):.3g} rad/s with the wheels at "
                               f"{np.round(e.Omega, 1).tolist()} rad/s of {cfg.wheels.Omega_max:.0f}: they cannot "
                               "store the body's momentum here; damping goes on at the wheels' margin")
        if safe.coastable(e.omega, cfg.J):
            safe.coast(e.time)
            safe.next_retry = e.time
            self._note(e.time, f"SAFE: coasting from now (zero wheel torque): no coast can turn the body faster "
                               f"than {coast_rate_bound(e.omega, cfg.J):.3g} rad/s, its kinetic energy kept, and it "
                               f"turned at {safe.coast_limit:.3g} rad/s at the start; a retry every "
                               f"{cfg.retry_period:g} s, each braking from further along the tumble, for "
                               f"{cfg.safe_coast_limit:g} s at most")
        tau = safe.torque(e.time, e.attitude, e.omega, e.Omega, cfg.I0, cfg.J, cfg.wheels, cfg.period, self._margin,
                          cfg.safe_hold_bandwidth)
        if safe.hold_lost is not None and not safe.hold_lost_said:
            safe.hold_lost_said = True
            self._note(e.time, f"SAFE: the hold lets the body turn at {np.linalg.norm(e.omega):.3g} rad/s, a wheel at "
                               f"the margin of its speed ({np.round(e.Omega, 1).tolist()} rad/s of "
                               f"{cfg.wheels.Omega_max:.0f}): the wheels cannot store the body's momentum here; "
                               "damping from now on, as near rest as they allow; no retry")
        if safe.phase == Phase.RESTING and safe.next_retry == -np.inf:
            safe.next_retry = e.time
            self._note(e.time, f"SAFE: at rest (|omega| = {np.linalg.norm(e.omega):.2g} rad/s) "
                               f"{e.time - safe.damping_since:.1f} s after damping began, holding the attitude "
                               f"reached; the momentum in the wheels, at {np.round(e.Omega, 1).tolist()} rad/s; "
                               + self._retries_said())
        if self._reacquire:
            self._reacquire = False
            safe.retries += 1
            self._note(e.time, f"SAFE retry {safe.retries}: the sensors are back: planning the manoeuvre from the "
                               "measured state")
            if self._acquire(e):
                return self._fly(e)
        elif e.time >= safe.next_retry and safe.phase != Phase.DAMPING and not self._unstorable_still():
            safe.retries += 1
            coasting = safe.phase == Phase.COASTING
            brake_at = e.time + cfg.coast_lead if coasting else None
            self._note(e.time, f"SAFE retry {safe.retries}: planning the manoeuvre "
                               + (f"while coasting, to brake at t = {brake_at:.2f} s" if coasting else "from rest"))
            if self._acquire(e, brake_at, Waiting.COAST if coasting else Waiting.SAFE):
                return self._fly(e)
        if self.planning is not None:
            return self._wait(e)
        return self._body_axes(e, tau)

    def _begin_safe(self, e: Estimate) -> SafeMode:
        """SAFE's state from its first estimate: a tumbling start whose first plan was refused damps until no
        coast can turn the body faster than it turned at the start, then coasts while its retries brake
        from further along the tumble (safe_coast_limit at most); anything else damps to rest."""
        cfg = self.config
        tumbling = bool(np.linalg.norm(e.omega) > cfg.detumbled_rate)
        # only a plan with its fallback brakes after a coast
        coast = tumbling and self._safe_after == Mode.ACQUIRE and cfg.fallback and cfg.coast_lead > 0 and \
            cfg.safe_coast_limit > 0 and self._unstorable is None
        safe = SafeMode(e.time, e.omega, e.Omega, cfg.J, cfg.wheels, self._margin,
                        self._start_rate if coast else None)
        if coast and not safe.coastable(e.omega, cfg.J):
            self._note(e.time, f"SAFE: damping the body rate (|omega| = {np.linalg.norm(e.omega):.3g} rad/s) into the "
                               f"wheels until no coast can turn it faster than {safe.coast_limit:.3g} rad/s, as it "
                               "turned at the start; then coasting while retries brake from further along the tumble")
        elif not coast:
            self._say_damping(e, safe)
        return safe

    def _say_damping(self, e: Estimate, safe: SafeMode) -> None:
        bound = "no bound: a wheel gives no torque one way at its speed" if safe.bound is None else \
            f"at rest within {safe.bound:.1f} s"
        self._note(e.time, f"SAFE: damping the body rate (|omega| = {np.linalg.norm(e.omega):.3g} rad/s) into the "
                           f"wheels, {bound}; then holding the attitude reached; " + self._retries_said())

    def _retries_said(self) -> str:
        if self._unstorable is not None:
            return ("no retry: the wheels cannot store the momentum at rest at the target until an external torque "
                    "changes it")
        return f"retrying from rest every {self.config.safe_retry_period:g} s"

    def _retry_refused(self, e: Estimate, error: Exception) -> None:
        """A SAFE retry refused: the next one while coasting, or damping from now, or the next from rest."""
        cfg, safe = self.config, self.safe_mode
        assert safe is not None
        if isinstance(error, StorageExceededError):
            self._unstorable = error.momentum
            self._note(e.time, f"SAFE retry {safe.retries} refused: {error}; no retry until an external torque "
                               "changes the momentum")
            if safe.phase == Phase.COASTING:
                safe.damp(e.time, e.omega, e.Omega, cfg.J, cfg.wheels, self._margin)
                self._say_damping(e, safe)
            return
        coasting_on = safe.phase == Phase.COASTING and safe.coast_since is not None and \
            e.time + cfg.retry_period <= safe.coast_since + cfg.safe_coast_limit
        self._note(e.time, f"SAFE retry {safe.retries} refused: {error}")
        if coasting_on:
            safe.next_retry = e.time + cfg.retry_period
        elif safe.phase == Phase.COASTING:
            safe.damp(e.time, e.omega, e.Omega, cfg.J, cfg.wheels, self._margin)
            safe.next_retry = -np.inf  # the first retry from rest, as soon as at rest
            self._say_damping(e, safe)
        else:
            safe.next_retry = e.time + cfg.safe_retry_period

    def _plan(self, e: Estimate, work: Work[Flight], requested: float, why: str,
              taken_up: Callable[[Estimate, Flight], None], waiting: Waiting) -> None:
        """Start making a plan in the background, and do this step's slice of it."""
        self.planning = Planning(Task(work), e.time, why, taken_up, waiting, requested, retry=self.mode == Mode.SAFE)
        self._work_on_plan(e)
        if self.planning is not None and not self.planning.retry:
            self._note(e.time, f"planning {why} in the background; {waiting.value} meanwhile")

    def _work_on_plan(self, e: Estimate) -> None:
        """This step's slice of the plan under way (config.planning_slice units: a count, not a clock); once
        made, taken up (its arrival announced when it moved); refused: SAFE, to be tried again after
        retry_period. Not made by plan_deadline: late, said once and counted."""
        planning, cfg = self.planning, self.config
        assert planning is not None
        self.planning_units += planning.task.advance(cfg.planning_slice - self.planning_units)
        task = planning.task
        if not task.done:
            if not planning.late and not planning.retry and e.time - planning.asked > cfg.plan_deadline + 1e-9:
                planning.late = True
                self.late_plans += 1
                self._note(e.time, f"plan of {planning.why} late: not made {e.time - planning.asked:.2f} s after it "
                                   f"was asked for ({task.units} units of work so far)")
            return
        self.planning = None
        if e.time > planning.asked + 1e-9 and not (planning.retry and task.error is not None):
            self._note(e.time, f"{planning.why} planned in {e.time - planning.asked:.2f} s ({task.units} units of "
                               "work)")
        if isinstance(task.error, GuidanceRefusedError):
            if planning.retry:
                self._retry_refused(e, task.error)
                return
            self._enter_safe(e.time, f"guidance refused: {task.error}")
            if isinstance(task.error, StorageExceededError):
                self._unstorable = task.error.momentum
            return
        if task.error is not None:
            raise task.error
        flight = task.result
        assert flight is not None
        if flight.brake_at is not None and flight.brake_at < e.time - 1e-9:  # the stop it predicts is gone
            late = GuidanceRefusedError(f"the plan was made {e.time - flight.brake_at:.2f} s after its detumble was "
                                        "to start braking")
            if planning.retry:
                self._retry_refused(e, late)
            else:
                self._enter_safe(e.time, f"guidance refused: {late}")
            return
        self._unstorable = None
        self.legs = flight.legs
        if flight.arrival > planning.requested + 1e-6:
            self._note(e.time, f"arrival moved from {planning.requested:.2f} s to {flight.arrival:.2f} s: {flight.why}")
        self.t_final = flight.arrival
        planning.taken_up(e, flight)

    def _wait(self, e: Estimate) -> Command:
        """What is flown while a plan is being made: braking, for a tumbling start and after a detumble
        (what the plan will begin with: its detumble is predicted from the state it was asked in, and
        flown from then); zero wheel torque otherwise (the body keeps its momentum and the wheels theirs:
        nothing changes that the plan did not count on, and the guidance takes up the little drift)."""
        cfg = self.config
        assert self.planning is not None
        if self.planning.waiting == Waiting.BRAKE:
            return self._body_axes(e, braking_torque(e.omega, e.Omega, cfg.J, cfg.wheels, cfg.period, self._margin))
        if self.planning.waiting == Waiting.SAFE and self.safe_mode is not None:
            return self._body_axes(e, self.safe_mode.torque(e.time, e.attitude, e.omega, e.Omega, cfg.I0, cfg.J,
                                                            cfg.wheels, cfg.period, self._margin,
                                                            cfg.safe_hold_bandwidth))
        return self._body_axes(e, ZERO)

    def _body_axes(self, e: Estimate, tau: np.ndarray, saturation: bool = False) -> Command:
        """The wheel torques asked in body axes (braking, or none) as voltages, with the transformed state
        for telemetry; with `saturation`, a wheel the driver clamps is handled as in a slew."""
        cfg = self.config
        volts, clamped = cfg.wheels.voltage_for_torque(tau, e.Omega, cfg.period)
        if saturation:
            self._saturation(e, clamped)
        x1, x2 = to_transformed(reduced_attitude(relative_to_target(e.attitude, cfg.target)), e.omega)
        return self._command(voltages=volts, torque=tau, x1=x1, x2=x2)

    def _detumble(self, e: Estimate) -> Command:
        cfg = self.config
        if e.time < self._brake_at - 1e-9:
            return self._body_axes(e, ZERO)
        if np.linalg.norm(e.omega) <= cfg.detumbled_rate:
            def detumbled(e: Estimate, flight: Flight) -> None:
                self._transition(Mode.SLEW, e.time, f"detumbled (|omega| = {np.linalg.norm(e.omega):.3g} rad/s); "
                                                    f"slewing to arrive at {self.t_final:.2f} s")

            self._plan(e, self.planner.planning(e, self._momentum, self.t_final, margin=self._margin, detumble=False),
                       self.t_final, "the slew from the stop", detumbled, Waiting.BRAKE)
            if self.planning is not None:
                return self._wait(e)
            return self._fly(e)
        return self._body_axes(e, braking_torque(e.omega, e.Omega, cfg.J, cfg.wheels, cfg.period, self._margin),
                               saturation=True)

    def _leg(self, time: float) -> Leg:
        return next((leg for leg in self.legs if time < leg.end - 1e-9), self.legs[-1])

    def _slew(self, e: Estimate) -> Command:
        cfg = self.config
        if self.mode == Mode.SLEW and e.time >= self.t_final - 1e-9:
            self._arrive(e)
            if self.planning is not None:
                return self._wait(e)
            if self.mode not in (Mode.SLEW, Mode.HOLD):
                return self._fly(e)
        leg = self._leg(e.time)
        frame, h = (cfg.target, self._momentum) if self.mode == Mode.HOLD else (leg.frame, leg.h)
        gamma = reduced_attitude(relative_to_target(e.attitude, frame))
        if scalar_part(gamma) <= 0.2 * cfg.min_gamma0:
            self._enter_safe(e.time, f"gamma0 = {scalar_part(gamma):.3g}: the attitude is at the feedback "
                                     "singularity (Eq. 11)")
            return self._in_safe(e)
        x1, x2 = to_transformed(gamma, e.omega)
        omega, held = e.omega, self._hold_filter if self.mode == Mode.HOLD else None
        if held is not None:
            x1, x2, omega = self._held_state(held, x1, x2)
        u_nom, x1_nom, x2_nom, du = self._guidance(e.time, leg.plan, x1, x2)
        tau = self._torque(x1, x2, omega, u_nom + du, h)
        if held is not None:
            held.predict(u_nom + du)
        volts, clamped = cfg.wheels.voltage_for_torque(tau, e.Omega, cfg.period)
        if not math.isfinite(float(volts.sum())):
            self._enter_safe(e.time, "the control law produced a non-finite voltage")
            return self._in_safe(e)
        self._saturation(e, clamped)
        return self._command(voltages=volts, torque=tau, x1=x1, x2=x2, x1_nominal=x1_nom, x2_nominal=x2_nom,
                             u_nominal=u_nom, u_correction=du)

    def _held_state(self, held: HoldFilter, x1: np.ndarray,
                    x2: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The LQG hold's state (firmware_model.hold), started from the gyro-stellar estimate as HOLD
        begins, then corrected by the gyro's x2 and each accepted fix: x1, x2 and the body rate."""
        if held.x is None:
            held.start(x1, x2)
        else:
            fix = None if self._fix is None else reduced_attitude(relative_to_target(self._fix, self.config.target))
            x1, x2 = held.correct(x2, fix)
        return x1, x2, to_physical(x1, x2)[1]

    def _arrived(self, e: Estimate) -> bool:
        cfg = self.config
        return bool(rotation_angle(relative_to_target(e.attitude, cfg.target)) <= cfg.arrival_attitude
                    and np.linalg.norm(e.omega) <= cfg.arrival_rate)

    def _arrive(self, e: Estimate) -> None:
        """At the planned arrival: HOLD at the target, or, if it is not there, a re-plan: never HOLD off it."""
        error = rotation_angle(relative_to_target(e.attitude, self.config.target))
        rate = float(np.linalg.norm(e.omega))
        if self._arrived(e):
            self._transition(Mode.HOLD, e.time, f"at the target: {error:.3g} rad, {rate:.3g} rad/s")
        elif e.time >= self._next_reset:
            self._replan(e, f"at the planned arrival {error:.3g} rad and {rate:.3g} rad/s from the target",
                         e.time)

    def _guidance(self, time: float, plan: Plan, x1: np.ndarray, x2: np.ndarray):
        cfg = self.config
        if self.mode == Mode.HOLD:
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
        elif cfg.regulator and not self.saturated.any():  # frozen while saturated: no wind-up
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

    def _torque(self, x1: np.ndarray, x2: np.ndarray, omega: np.ndarray, u: np.ndarray, h: np.ndarray) -> np.ndarray:
        """Eq. 24, at the state predicted half-way through the sample when zoh_midpoint is set."""
        cfg = self.config
        gamma = x1
        if cfg.zoh_midpoint:
            half = cfg.period / 2
            gamma, omega = to_physical(x1 + x2 * half + u * half**2 / 2, x2 + u * half)
        return u_to_torque(gamma, omega, u, cfg.J, h)

    def _saturation(self, e: Estimate, clamped: np.ndarray) -> None:
        """The paper's reset: while a wheel is saturated, the manoeuvre re-planned from the saturated
        state, at most once every reset_interval, each time asking less of the wheels. A wheel's saturation
        is news when it had been free of it for a reset_interval (a regulator frozen while saturated lets
        a wheel in and out of it cycle by cycle)."""
        if not clamped.any() and not self.saturated.any():
            return
        quiet = e.time - self._last_clamped > self.config.reset_interval  # free of saturation that long
        for i in np.flatnonzero(clamped & quiet):
            self._note(e.time, f"wheel {i + 1} saturated: the demanded torque exceeds what the driver can deliver")
        self._last_clamped[clamped] = e.time
        self.saturated = clamped.copy()
        if clamped.any() and self.mode == Mode.SLEW and self.config.saturation_reset and e.time >= self._next_reset \
                and not self._arrived(e):  # a saturation there is noise in the last steps, not a lost plan
            self._margin = max(LOWEST_MARGIN, self._margin * LEARNED_MARGIN)
            wheels = ", ".join(str(i + 1) for i in np.flatnonzero(clamped))
            self._replan(e, f"wheel {wheels} saturated", self.t_final)

    def _replan(self, e: Estimate, reason: str, requested: float) -> None:
        self._next_reset = e.time + self.config.reset_interval

        def replanned(e: Estimate, flight: Flight) -> None:
            self.replans += 1
            self._note(e.time, f"{reason}: re-planned from the measured state (re-plan {self.replans}, arriving at "
                               f"{self.t_final:.2f} s)")
            if flight.detumble:
                self._transition(Mode.DETUMBLE, e.time, "braking the tumble first")

        requested = max(requested, e.time)
        self._plan(e, self.planner.planning(e, self._momentum, requested, smooth=True, margin=self._margin),
                   requested, "a re-plan", replanned, Waiting.COAST)
