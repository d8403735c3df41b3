"""The flight software's mode machine: ACQUIRE, then DETUMBLE when the planner brakes the tumble first,
SLEW along the planned legs, HOLD at the target; SAFE when it cannot go on. Each cycle: the estimator's
state, then the handler of the mode it is in (HANDLERS), which returns the command, or a transition that
the machine applies before flying the new mode at once, or nothing while a plan is made in the
background (the wait's command is flown). Guidance along the leg (firmware_model.tracking) and the reset
policy for saturated wheels (firmware_model.saturation) are apart from the mode logic. Called once per
control period; no I/O."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from firmware_model.attitude import inertial_momentum, reduced_attitude, relative_to_target, rotation_angle, scalar_part
from firmware_model.commanding import Commanding
from firmware_model.config import AutopilotConfig, Guidance
from firmware_model.detumble import braking_torque
from firmware_model.estimator import AttitudeEstimator, Estimate, Measurement
from firmware_model.linearization import to_transformed
from firmware_model.modes import Commanded, Mode, Planning, Purpose, Transition, Waiting
from firmware_model.planner import Flight, Leg, Planner, StorageExceededError
from firmware_model.safe_handler import SafeHandler
from firmware_model.saturation import SaturationPolicy
from firmware_model.telecommand import Answer, Result
from firmware_model.terminal import GuidanceRefusedError
from firmware_model.tracking import ZERO, Tracking
from firmware_model.work import Task, Work

__all__ = ["Autopilot", "AutopilotConfig", "Command", "Guidance", "Measurement", "Mode"]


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
    answers: list[Answer] = field(default_factory=list)  # TC_ACK: this cycle's telecommands answered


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
        self.events: list[str] = []
        self.saturation = SaturationPolicy(config.reset_interval)
        self.tracking = Tracking(config)
        self._fix: np.ndarray | None = None  # this cycle's star-tracker fix, if the filter accepted it
        self.planning: Planning | None = None
        self.planning_units = 0  # units of planning work done in the last step (at most config.planning_slice)
        self.late_plans = 0
        self._brake_at = -np.inf  # a detumble coasts until then
        self.safe = SafeHandler(config)
        self.commanding = Commanding()
        self.answers: list[Answer] = []
        self._Omega = np.zeros(3)  # the wheel speeds last estimated: zero torque without a fresh estimate

    @property
    def _momentum(self) -> np.ndarray:
        assert self.h_inertial is not None, "h^I is measured at acquisition, before any guidance"
        return self.h_inertial

    def _apply(self, transition: Transition | None, time: float) -> None:
        """A transition a step decided, said as an event; SAFE remembers the mode it was entered from and
        begins afresh (nothing when already in SAFE)."""
        if transition is None or (transition.mode == Mode.SAFE and self.mode == Mode.SAFE):
            return
        if transition.mode == Mode.SAFE:
            self.safe.entered(self.mode)
        self.events.append(f"t={time:.3f} s {self.mode.name} -> {transition.mode.name}: {transition.reason}")
        self.mode = transition.mode
        if transition.mode != Mode.HOLD:
            self.tracking.stop_hold()

    def note(self, time: float, message: str) -> None:
        self.events.append(f"t={time:.3f} s {message}")

    def retarget(self, config: AutopilotConfig) -> None:
        """The manoeuvre in force (its target and arrival) as a telecommand changed it, or restored."""
        self.config = self.planner.config = self.tracking.config = self.safe.config = config

    def _command(self, **values: object) -> Command:
        events, self.events = self.events, []
        answers, self.answers = self.answers, []
        return Command(mode=self.mode, replans=self.replans, t_final=self.t_final,
                       arrival_moved=self.t_final > self.config.t_final + 1e-6,
                       saturated=self.saturation.saturated.copy(),
                       planning=self.planning is not None, late_plans=self.late_plans, events=events,
                       answers=answers,
                       **values)  # type: ignore[arg-type]

    def _blind_safe(self, time: float, reason: str) -> Command:
        """SAFE entered with no estimate to act on: zero wheel torque at the wheel speeds last estimated."""
        self._apply(Transition(Mode.SAFE, reason), time)
        self.safe.reacquire = True  # nothing was refused: the manoeuvre is planned again once the sensors are back
        cfg = self.config
        volts, _ = cfg.wheels.voltage_for_torque(ZERO, self._Omega, cfg.period)
        return self._command(voltages=volts)

    def step(self, m: Measurement) -> Command:
        self.planning_units = 0
        estimate = self.estimator.update(m)
        fix = self.estimator.fix
        self._fix = fix.fix_now if fix is not None and fix.accepted else None
        if (said := self.estimator.said(m.time)) is not None:
            self.note(m.time, said)
        if self.estimator.silent or estimate is None:
            for tc in m.telecommands:
                self.commanding.take(self, tc, None, m.time)
        if self.estimator.silent:
            return self._blind_safe(m.time, f"no valid gyro or tachometer data for {self.estimator.missing} cycles")
        if estimate is None:
            return self._command()
        self._Omega = estimate.Omega
        if self.safe.start_rate is None:
            self.safe.start_rate = float(np.linalg.norm(estimate.omega))
        under_way = self.planning
        for tc in m.telecommands:  # answered in this cycle, before the plan under way takes its slice
            self._apply(self.commanding.take(self, tc, estimate, m.time), m.time)
        if self.planning is not None and self.planning is under_way:
            self._apply(self._work_on_plan(estimate), estimate.time)
        if self.planning is not None:
            return self._wait(estimate)
        return self._fly(estimate)

    def _fly(self, e: Estimate) -> Command:
        """The handler of the mode the machine is in; a transition it returns is applied and the new mode
        flown in the same step (never a cycle of zero volts, which brakes the wheels); nothing returned: a
        plan is under way, and the wait's command is flown."""
        while True:
            step = HANDLERS[self.mode](self, e)
            if isinstance(step, Command):
                return step
            if step is None:
                return self._wait(e)
            self._apply(step, e.time)

    def acquire(self, e: Estimate, brake_at: float | None = None, waiting: Waiting | None = None, context: str = "",
                commanded: Commanded | None = None, last_resort: bool = False) -> Transition | None:
        """Plan the manoeuvre from the estimated state (the first time, as SAFE's retry, or as a telecommand
        asked; `last_resort`: SAFE's retry from rest, Planner.planning): the transition when the plan was
        made in this step (or refused outside SAFE)."""
        cfg = self.config
        gamma = reduced_attitude(relative_to_target(e.attitude, cfg.target))
        self.h_inertial = inertial_momentum(gamma, e.omega, e.Omega, cfg.I0, cfg.wheels.IA * np.ones(3))  # Eq. 13
        requested, extended = self.t_final, context
        if requested - e.time < 2 * cfg.period:
            requested = e.time + max(10.0, 2 * cfg.period)
            extended = f" (target time extended to {requested:.2f} s: no time left after re-acquisition)"
        tumbling = bool(np.linalg.norm(e.omega) > cfg.detumbled_rate)  # braking is what a plan for it starts with
        if waiting is None:
            waiting = Waiting.BRAKE if tumbling and brake_at is None else Waiting.COAST
        return self._plan(e, self.planner.planning(e, self._momentum, requested, margin=self.saturation.margin,
                                                   brake_at=brake_at, last_resort=last_resort),
                          requested, Purpose.MANOEUVRE, extended, waiting,
                          commanded)

    def _plan(self, e: Estimate, work: Work[Flight], requested: float, purpose: Purpose, context: str,
              waiting: Waiting, commanded: Commanded | None = None) -> Transition | None:
        """Start making a plan in the background, and do this step's slice of it."""
        self.planning = Planning(Task(work), e.time, purpose, context, waiting, requested,
                                 retry=self.mode == Mode.SAFE and commanded is None, commanded=commanded)
        transition = self._work_on_plan(e)
        if self.planning is not None and not self.planning.retry:
            self.note(e.time, f"planning {purpose.value} in the background; {waiting.value} meanwhile")
        return transition

    def _work_on_plan(self, e: Estimate) -> Transition | None:
        """This step's slice of the plan under way (config.planning_slice units: a count, not a clock); once
        made, taken up (its arrival announced when it moved); refused: SAFE, to be tried again after
        retry_period. Not made by plan_deadline: late, said once and counted."""
        planning, cfg = self.planning, self.config
        assert planning is not None
        self.planner.now = e
        self.planning_units += planning.task.advance(cfg.planning_slice - self.planning_units)
        task = planning.task
        if not task.done:
            if not planning.late and not planning.retry and e.time - planning.asked > cfg.plan_deadline + 1e-9:
                planning.late = True
                self.late_plans += 1
                self.note(e.time, f"plan of {planning.purpose.value} late: not made {e.time - planning.asked:.2f} s "
                          f"after it was asked for ({task.units} units of work so far)")
            return None
        self.planning = None
        if e.time > planning.asked + 1e-9 and not (planning.retry and task.error is not None):
            self.note(e.time, f"{planning.purpose.value} planned in {e.time - planning.asked:.2f} s ({task.units} "
                      "units of work)")
        error, flight = task.error, task.result
        if error is None and flight is not None and flight.brake_at is not None and flight.brake_at < e.time - 1e-9:
            error = GuidanceRefusedError(f"the plan was made {e.time - flight.brake_at:.2f} s after its detumble was "
                                         "to start braking")  # the stop it predicts is gone
        if isinstance(error, GuidanceRefusedError):
            return self._refused(planning, e, error)
        if error is not None:
            raise error
        assert flight is not None
        if planning.commanded is not None and not self.commanding.taken(self, planning, e, flight):
            return None
        self.safe.unstorable = None
        self.legs = flight.legs
        if flight.arrival > planning.requested + 1e-6:
            self.note(e.time, f"arrival moved from {planning.requested:.2f} s to {flight.arrival:.2f} s: {flight.why}")
        self.t_final = flight.arrival
        return self._taken_up(planning, e, flight)

    def _refused(self, planning: Planning, e: Estimate, error: GuidanceRefusedError) -> Transition | None:
        """A plan refused: a telecommand's answered, the manoeuvre in force kept; SAFE's retry tried again
        later; any other: SAFE."""
        if planning.commanded is not None:
            self.commanding.refused(self, planning, e, Result.PLAN_REFUSED, e.time, str(error))
            return None
        if planning.retry:
            self.safe.retry_refused(self, e, error)
            return None
        if isinstance(error, StorageExceededError):
            self.safe.unstorable = error.momentum
        return Transition(Mode.SAFE, f"guidance refused: {error}")

    def _taken_up(self, planning: Planning, e: Estimate, flight: Flight) -> Transition | None:
        """What a plan made is for: the manoeuvre (DETUMBLE or SLEW), the slew after a detumble, or a re-plan
        (the slew goes on, or detumbles first)."""
        if planning.purpose == Purpose.MANOEUVRE:
            h = np.round(self._momentum, 5)
            first = "braking the tumble, then " if flight.detumble else ""
            if flight.brake_at is not None:
                self._brake_at = flight.brake_at
                first = f"coasting until t = {flight.brake_at:.2f} s, braking the tumble, then "
            return Transition(Mode.DETUMBLE if flight.detumble else Mode.SLEW,
                              f"h^I = {h.tolist()} N m s measured; {first}slewing to arrive at {self.t_final:.2f} s"
                              + planning.context)
        if planning.purpose == Purpose.SLEW_FROM_STOP:
            return Transition(Mode.SLEW, f"detumbled (|omega| = {np.linalg.norm(e.omega):.3g} rad/s); slewing to "
                                         f"arrive at {self.t_final:.2f} s")
        self.replans += 1
        self.note(e.time, f"{planning.context}: re-planned from the measured state (re-plan {self.replans}, arriving "
                  f"at {self.t_final:.2f} s)")
        return Transition(Mode.DETUMBLE, "braking the tumble first") if flight.detumble else None

    def _wait(self, e: Estimate) -> Command:
        """What is flown while a plan is being made: braking, for a tumbling start and after a detumble
        (what the plan will begin with: its detumble is predicted from the state it was asked in, and
        flown from then); zero wheel torque otherwise (the body keeps its momentum and the wheels theirs:
        nothing changes that the plan did not count on, and the guidance takes up the little drift)."""
        cfg = self.config
        assert self.planning is not None
        if self.planning.waiting == Waiting.BRAKE:
            return self.body_axes(e, braking_torque(e.omega, e.Omega, cfg.J, cfg.wheels, cfg.period,
                                  self.saturation.margin))
        if self.planning.waiting == Waiting.SAFE and self.safe.state is not None:
            return self.body_axes(e, self.safe.state.torque(e.time, e.attitude, e.omega, e.Omega, cfg.I0, cfg.J,
                                  cfg.wheels, cfg.period, self.saturation.margin,
                                  cfg.safe_hold_bandwidth))
        return self.body_axes(e, ZERO)

    def body_axes(self, e: Estimate, tau: np.ndarray, saturation: bool = False) -> Command:
        """The wheel torques asked in body axes (braking, or none) as voltages, with the transformed state
        for telemetry; with `saturation`, a wheel the driver clamps is handled as in a slew."""
        cfg = self.config
        volts, clamped = cfg.wheels.voltage_for_torque(tau, e.Omega, cfg.period)
        if saturation:
            self._apply(self._saturation(e, clamped), e.time)
        x1, x2 = to_transformed(reduced_attitude(relative_to_target(e.attitude, cfg.target)), e.omega)
        return self._command(voltages=volts, torque=tau, x1=x1, x2=x2)

    def _detumble(self, e: Estimate) -> Step:
        cfg = self.config
        if e.time < self._brake_at - 1e-9:
            return self.body_axes(e, ZERO)
        if np.linalg.norm(e.omega) <= cfg.detumbled_rate:
            return self._plan(e, self.planner.planning(e, self._momentum, self.t_final, margin=self.saturation.margin,
                                                       detumble=False),
                              self.t_final, Purpose.SLEW_FROM_STOP, "", Waiting.BRAKE)
        tau = braking_torque(e.omega, e.Omega, cfg.J, cfg.wheels, cfg.period, self.saturation.margin)
        return self.body_axes(e, tau, saturation=True)

    def _leg(self, time: float) -> Leg:
        return next((leg for leg in self.legs if time < leg.end - 1e-9), self.legs[-1])

    def _guided(self, e: Estimate) -> Step:
        """SLEW along the active leg, HOLD at the target: the guidance, Eq. 24 and the wheel voltages."""
        cfg = self.config
        if self.mode == Mode.SLEW and e.time >= self.t_final - 1e-9:
            transition = self._arrive(e)
            if transition is not None or self.planning is not None:
                return transition
        leg = self._leg(e.time)
        frame, h = (cfg.target, self._momentum) if self.mode == Mode.HOLD else (leg.frame, leg.h)
        gamma = reduced_attitude(relative_to_target(e.attitude, frame))
        if scalar_part(gamma) <= 0.2 * cfg.min_gamma0:
            return Transition(Mode.SAFE, f"gamma0 = {scalar_part(gamma):.3g}: the attitude is at the feedback "
                                         "singularity (Eq. 11)")
        x1, x2 = to_transformed(gamma, e.omega)
        holding = self.mode == Mode.HOLD
        omega, held = e.omega, self.tracking.hold_filter if holding else None
        if held is not None:
            x1, x2, omega = self.tracking.held_state(held, x1, x2, self._fix)
        u_nom, x1_nom, x2_nom, du = self.tracking.guidance(e.time, leg.plan, x1, x2, holding,
                                                           bool(self.saturation.saturated.any()))
        tau = self.tracking.torque(x1, x2, omega, u_nom + du, h)
        if held is not None:
            held.predict(u_nom + du)
        volts, clamped = cfg.wheels.voltage_for_torque(tau, e.Omega, cfg.period)
        if not math.isfinite(float(volts.sum())):
            return Transition(Mode.SAFE, "the control law produced a non-finite voltage")
        self._apply(self._saturation(e, clamped), e.time)  # the command stands; a re-plan's mode is for the next
        return self._command(voltages=volts, torque=tau, x1=x1, x2=x2, x1_nominal=x1_nom, x2_nominal=x2_nom,
                             u_nominal=u_nom, u_correction=du)

    def _arrived(self, e: Estimate) -> bool:
        cfg = self.config
        return bool(rotation_angle(relative_to_target(e.attitude, cfg.target)) <= cfg.arrival_attitude
                    and np.linalg.norm(e.omega) <= cfg.arrival_rate)

    def _arrive(self, e: Estimate) -> Transition | None:
        """At the planned arrival: HOLD at the target, or, if it is not there, a re-plan: never HOLD off it."""
        error = rotation_angle(relative_to_target(e.attitude, self.config.target))
        rate = float(np.linalg.norm(e.omega))
        if self._arrived(e):
            return Transition(Mode.HOLD, f"at the target: {error:.3g} rad, {rate:.3g} rad/s")
        if self.saturation.reset_due(e.time):
            return self._replan(e, f"at the planned arrival {error:.3g} rad and {rate:.3g} rad/s from the target",
                                e.time)
        return None

    def _saturation(self, e: Estimate, clamped: np.ndarray) -> Transition | None:
        """The paper's reset: while a wheel is saturated in a slew, the manoeuvre re-planned from the
        saturated state when the policy says one is due, each time asking less of the wheels."""
        policy = self.saturation
        if not clamped.any() and not policy.saturated.any():
            return None
        for i in policy.clamped(e.time, clamped):
            self.note(e.time, f"wheel {i + 1} saturated: the demanded torque exceeds what the driver can deliver")
        if clamped.any() and self.mode == Mode.SLEW and self.config.saturation_reset and policy.reset_due(e.time) \
                and not self._arrived(e):  # a saturation there is noise in the last steps, not a lost plan
            policy.ask_less()
            wheels = ", ".join(str(i + 1) for i in np.flatnonzero(clamped))
            return self._replan(e, f"wheel {wheels} saturated", self.t_final)
        return None

    def _replan(self, e: Estimate, reason: str, requested: float) -> Transition | None:
        self.saturation.replanned(e.time)
        requested = max(requested, e.time)
        return self._plan(e, self.planner.planning(e, self._momentum, requested, smooth=True,
                                                   margin=self.saturation.margin),
                          requested, Purpose.REPLAN, reason, Waiting.COAST)


Step = Command | Transition | None  # a handler's: the command; a mode to fly now; None: a plan is under way

HANDLERS: dict[Mode, Callable[[Autopilot, Estimate], Step]] = {
    Mode.ACQUIRE: Autopilot.acquire,
    Mode.DETUMBLE: Autopilot._detumble,
    Mode.SLEW: Autopilot._guided,
    Mode.HOLD: Autopilot._guided,
    Mode.SAFE: lambda autopilot, e: autopilot.safe.fly(autopilot, e),
}
