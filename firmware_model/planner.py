"""The planner: every manoeuvre the firmware flies, made and checked against its own model of the wheels
before it is flown. Along a plan each wheel's torque (Eq. 24) must stay within a margin of what the wheel
can give at the speed the momentum forces on it (Eq. 2), and that speed within its limit; when the
requested arrival asks more, the planner finds the earliest arrival that fits. The manoeuvres: the direct
slew (Eq. 27, or a minimum-jerk restart from a saturated state), a detumble first when the tumble is too
fast for it, and a path through an intermediate attitude when the start is near the feedback singularity
(rotations near 180 deg, gamma0 near 0): each leg flown in coordinates relative to its own frame."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from firmware_model import steering
from firmware_model.attitude import (
    body_momentum,
    compose,
    reduced_attitude,
    relative_to_target,
    rotation_angle,
)
from firmware_model.config import AutopilotConfig
from firmware_model.detumble import Stop, predict_coast, predict_stop
from firmware_model.estimator import Estimate
from firmware_model.linearization import to_transformed, torque_to_u
from firmware_model.path import path_trajectory
from firmware_model.terminal import CommandGenerator, GuidanceRefusedError
from firmware_model.trajectory import Trajectory, quintic
from firmware_model.work import Work, finished

Plan = CommandGenerator | Trajectory
TORQUE_MARGIN = 0.85  # of what each wheel can give at its speed
SPEED_MARGIN = 0.95  # of Omega_max
SAMPLES = 64  # points along a plan where it is checked
_AHEAD, _BEHIND = [1, 2, 0], [2, 0, 1]  # a x b, row-wise: a[:, _AHEAD] b[:, _BEHIND] - a[:, _BEHIND] b[:, _AHEAD]
ARRIVAL_TOLERANCE = 0.005  # of the plan's duration: how near the earliest arrival the planner gets
GUIDED_PROBES = 3  # probes of the earliest arrival placed by the 1/T^2 law before plain bisection
# The slew after a detumble is planned from the predicted stop with this share of the torque margin, and
# planned again from the measured stop with all of it: the body does not stop quite where the model says,
# and the arrival announced at the start is to hold.
DETUMBLE_RESERVE = 0.85


@dataclass(frozen=True)
class Leg:
    """A stretch of the manoeuvre flown in the coordinates relative to `frame` (Eq. 11: the target, or an
    intermediate attitude), with the momentum `h` expressed in that frame (Eq. 13)."""

    frame: np.ndarray
    h: np.ndarray
    plan: Plan

    @property
    def end(self) -> float:
        return self.plan.end


@dataclass(frozen=True)
class Flight:
    """A planned manoeuvre: its legs and arrival; with `detumble` the tumble is braked first (at once, or
    from `brake_at`, the body coasting until then) and the legs, planned from the predicted stop, are
    planned again from the measured one."""

    legs: tuple[Leg, ...]
    detumble: bool = False
    brake_at: float | None = None
    why: str = ""  # what moved the arrival, when it moved

    @property
    def arrival(self) -> float:
        return self.legs[-1].end


class StorageExceededError(GuidanceRefusedError):
    """The momentum is beyond the wheels' storage: no plan will fit until an external torque changes it."""

    def __init__(self, message: str, momentum: np.ndarray) -> None:
        super().__init__(message)
        self.momentum = momentum.copy()


class Planner:
    def __init__(self, config: AutopilotConfig) -> None:
        self.config = config
        self.now: Estimate | None = None  # the state of the step the planning works in (set by the mode machine)

    def momentum_in(self, frame: np.ndarray, h_target: np.ndarray) -> np.ndarray:
        """The momentum, known in the target's frame, in another frame (Eq. 15 for the frames' relation)."""
        return body_momentum(reduced_attitude(relative_to_target(frame, self.config.target)), h_target)

    def check_storage(self, h_target: np.ndarray) -> None:
        """At rest at the target the wheels hold all the momentum: Omega = h / IA in the target's axes."""
        w = self.config.wheels
        Omega = h_target / w.IA
        i = int(np.argmax(np.abs(Omega)))
        if abs(Omega[i]) > SPEED_MARGIN * w.Omega_max:
            raise StorageExceededError(
                f"the momentum |h| = {np.linalg.norm(h_target):.6g} N m s exceeds what the wheels can store: at rest "
                f"at the target wheel {i + 1} would turn at {abs(Omega[i]):.6g} rad/s, beyond "
                f"{SPEED_MARGIN:g} x Omega_max = {SPEED_MARGIN * w.Omega_max:.6g} rad/s "
                f"({SPEED_MARGIN * w.Omega_max * w.IA:.6g} N m s per wheel)", h_target)

    def excess(self, plan: Plan, h: np.ndarray, margin: float = TORQUE_MARGIN) -> float:
        """How much more the plan asks than the wheels give, at its worst point: the largest of each wheel's
        torque over `margin` times what it can give at its speed, and of (its speed over the speed margin)
        squared, both scaling about as 1/T^2 with the plan's duration T. At most 1: the wheels can fly it.
        Infinite where gamma0 falls to min_gamma0, which no stretching mends."""
        return self.excess_at(plan, sample_times(plan), h, margin)

    def excess_at(self, plan: Plan, times: np.ndarray, h: np.ndarray, margin: float) -> float:
        """The excess over the given samples, all at once: Eqs. 22-23, 15, 24 and 2 on arrays of samples
        (tested against the per-sample functions)."""
        cfg, w = self.config, self.config.wheels
        x1, x2, u = plan.states(times)
        squared = np.einsum("ij,ij->i", x1, x1)
        x0 = np.sqrt(np.maximum(0.0, 1.0 - squared))
        if x0.min() <= cfg.min_gamma0:
            return math.inf
        x0c, ahead, behind = x0[:, None], x1[:, _AHEAD], x1[:, _BEHIND]  # x1 x b = ahead b[_BEHIND] - behind b[_AHEAD]
        omega = 2.0 * (x0c * x2 + x1 * (np.einsum("ij,ij->i", x1, x2) / x0)[:, None]
                       - (ahead * x2[:, _BEHIND] - behind * x2[:, _AHEAD]))  # Eq. 23
        h_body = (2.0 * x1 * (x1 @ h)[:, None] + (x0 * x0 - squared)[:, None] * h
                  - 2.0 * x0c * (ahead * h[_BEHIND] - behind * h[_AHEAD]))  # Eq. 15
        tau = (-2.0 * (x0c * u + x1 * (np.einsum("ij,ij->i", x1, u) / x0)[:, None]
                       - (ahead * u[:, _BEHIND] - behind * u[:, _AHEAD])) @ cfg.J.T
               - 0.5 / x0c * np.einsum("ij,ij->i", omega, omega)[:, None] * (x1 @ cfg.J.T)
               + (h_body[:, _AHEAD] * omega[:, _BEHIND] - h_body[:, _BEHIND] * omega[:, _AHEAD]))  # Eq. 24
        Omega = (h_body - omega @ cfg.I0.T) / w.IA  # Eq. 2
        available = np.maximum(w.available_torque(Omega, tau), 1e-12)
        # no wheel faster than its margin, or than it turns at the first sample, where a plan from a wheel past
        # its margin (SAFE's hold drifted there) starts
        speed = np.max(np.abs(Omega), axis=1) / max(SPEED_MARGIN * w.Omega_max, float(np.max(np.abs(Omega[0]))))
        return float(max(np.max(np.abs(tau) / available) / margin, np.max(speed * speed)))

    def earliest(self, make: Callable[[float], Plan], start: float, wanted: float, h: np.ndarray,
                 margin: float, horizon: float) -> Work[Plan | None]:
        """make(end) at the wanted end if the wheels can fly it, else at the earliest end found that they
        can, to within ARRIVAL_TOLERANCE. Torque and speed scale about as 1/T^2 with the duration T, so a plan too short
        by an excess e is stretched by about sqrt(e); the bracket so found is closed by probing where that
        law puts the end (just beyond it, or just short of the shortest plan that fits), and by bisection
        after GUIDED_PROBES of those; None past the horizon. A unit of work per plan made and checked."""
        T, short, short_excess = max(wanted - start, 2 * self.config.period), None, math.inf
        while True:
            yield
            plan = self._made(make, start + T)
            excess = math.inf if plan is None else self.excess(plan, h, margin)
            if excess <= 1.0:
                break
            if not math.isfinite(excess) or start + T > horizon:
                return None
            short, short_excess, T = T, excess, T * min(3.0, max(1.05, 1.02 * math.sqrt(excess)))
        probes = 0
        while short is not None and T - short > ARRIVAL_TOLERANCE * T:
            if probes < GUIDED_PROBES and math.isfinite(short_excess):
                law = short * math.sqrt(short_excess) * (1 + ARRIVAL_TOLERANCE / 4)
                middle, probes = min(law, T * (1 - 0.75 * ARRIVAL_TOLERANCE)), probes + 1
            else:
                middle = (short + T) / 2
            yield
            candidate = self._made(make, start + middle)
            excess = math.inf if candidate is None else self.excess(candidate, h, margin)
            if excess <= 1.0:
                T, plan = middle, candidate
            else:
                short, short_excess = middle, excess
        return plan

    @staticmethod
    def _made(make: Callable[[float], Plan], end: float) -> Plan | None:
        try:
            return make(end)
        except GuidanceRefusedError:
            return None

    def plan(self, estimate: Estimate, h_target: np.ndarray, requested: float, *, smooth: bool = False,
             margin: float = TORQUE_MARGIN, detumble: bool = True, brake_at: float | None = None,
             last_resort: bool = False) -> Flight:
        """`planning`, done at once (in the step of the estimate)."""
        self.now = estimate
        return finished(self.planning(estimate, h_target, requested, smooth=smooth, margin=margin,
                                      detumble=detumble, brake_at=brake_at, last_resort=last_resort))

    def planning(self, estimate: Estimate, h_target: np.ndarray, requested: float, *, smooth: bool = False,
                 margin: float = TORQUE_MARGIN, detumble: bool = True, brake_at: float | None = None,
                 last_resort: bool = False) -> Work[Flight]:
        """The manoeuvre from the estimated state to rest at the target, arriving at `requested` or at
        the earliest time the wheels allow. `smooth`: start at zero torque (a restart after saturation);
        `brake_at`: a tumble's detumble starts then, the body coasting until then (default: at once);
        `last_resort` (SAFE's retry from rest): any route that telemetry can announce (latest_arrival, not
        the planning horizon), through momentum-steering attitudes if need be. Background
        work (firmware_model.work): raises GuidanceRefusedError when no manoeuvre fits. A flight that
        begins with Eq. 27 from the estimated state begins from the state of the step it is made in
        (`now`)."""
        horizon = self.config.latest_arrival if last_resort else self.config.planning_horizon
        flight = yield from self._planned(estimate, h_target, requested, smooth, margin, detumble, brake_at, horizon,
                                          last_resort)
        return (yield from self._from_now(flight, estimate.time, margin, horizon))

    def _from_now(self, flight: Flight, asked: float, margin: float, horizon: float) -> Work[Flight]:
        """A flight whose first leg is Eq. 27 from the state it was asked in, made again from the state of
        the step it is taken up in when that is later: meanwhile the body turned under the wait's command
        (a tumble braked, as a detumble would have begun), and the guidance would take up the difference
        beyond the torque margin. Each unit makes the leg from its own step's state, at the leg's end or
        later by the 1/T^2 law, until the wheels can fly it; the legs after it move with it."""
        first = flight.legs[0]
        if flight.detumble or not isinstance(first.plan, CommandGenerator) or first.plan.start > asked + 1e-9:
            return flight
        end = first.end
        while self.now is not None and self.now.time > first.plan.start + 1e-9 and end <= horizon:
            yield
            now = self.now
            x1, x2 = to_transformed(reduced_attitude(relative_to_target(now.attitude, first.frame)), now.omega)
            plan = CommandGenerator(x1, x2, now.time, end)
            excess = self.excess(plan, first.h, margin)
            if excess <= 1.0:
                later = [shifted(leg, end - first.end) for leg in flight.legs[1:]]
                return replace(flight, legs=(Leg(first.frame, first.h, plan), *later))
            if not math.isfinite(excess):
                break
            stretch = max(1 + ARRIVAL_TOLERANCE, math.sqrt(excess) * (1 + ARRIVAL_TOLERANCE / 4))
            end = now.time + (end - now.time) * stretch
        return flight

    def _planned(self, estimate: Estimate, h_target: np.ndarray, requested: float, smooth: bool, margin: float,
                 detumble: bool, brake_at: float | None, horizon: float, steer: bool) -> Work[Flight]:
        cfg = self.config
        self.check_storage(h_target)
        if cfg.waypoints:
            return (yield from self._path(estimate, h_target, requested, margin, horizon))
        direct = yield from self._direct(estimate, h_target, requested, smooth, margin, horizon)
        if direct is not None and direct.end <= requested + 1e-9:
            return Flight((direct,))
        flights = [] if direct is None else [Flight((direct,), why="the wheels cannot give the torques an earlier "
                                                                    "arrival asks")]
        if cfg.fallback:
            tumbling = bool(np.linalg.norm(estimate.omega) > cfg.detumbled_rate)
            if not tumbling:
                stop: Stop | None = Stop(estimate.time, estimate.attitude, estimate.omega, estimate.Omega)
            else:
                stop = (yield from self._stop(estimate, margin, brake_at, horizon)) if detumble else None
            reserve = DETUMBLE_RESERVE if tumbling else 1.0
            legs, how = ((), "") if stop is None else (yield from self._from_rest(stop, h_target, requested,
                                                                                   margin * reserve, horizon, steer))
            if legs:
                why = "the tumble is braked first" if tumbling else "the wheels cannot give the torques an earlier " \
                    "arrival asks"
                flights.append(Flight(legs, detumble=tumbling, why=why + how,
                                      brake_at=brake_at if tumbling else None))
        if not flights:
            w = cfg.wheels
            held = np.linalg.norm(h_target) / (SPEED_MARGIN * w.Omega_max * w.IA)
            raise GuidanceRefusedError(f"no manoeuvre within the wheels' torque and speed limits reaches the target "
                                       f"by {horizon:.0f} s" + ("" if cfg.fallback else
                                                                " (the direct slew alone: no fallback)") +
                                       (f"; nor does a route that steers the momentum at rest (|h| is {held:.3g} of "
                                        "what a wheel holds at its speed margin: above 1.41 no such route exists)"
                                        if steer else ""))
        return min(flights, key=lambda f: f.arrival)

    def _stop(self, e: Estimate, margin: float, brake_at: float | None, horizon: float) -> Work[Stop | None]:
        """Where the detumble, started at once or after a coast to `brake_at`, brings the body to rest."""
        cfg = self.config
        start = Stop(e.time, e.attitude, e.omega, e.Omega)
        if brake_at is not None and brake_at > e.time:
            start = yield from predict_coast(start, brake_at, cfg.I0, cfg.J, cfg.wheels, cfg.period)
        return (yield from predict_stop(start, cfg.I0, cfg.J, cfg.wheels, cfg.period, margin, cfg.detumbled_rate,
                                        horizon))

    def _direct(self, e: Estimate, h: np.ndarray, requested: float, smooth: bool, margin: float,
                horizon: float) -> Work[Leg | None]:
        """Eq. 27 from the estimated state (Appendix C holds where every sample keeps gamma0 above its
        limit), or for a restart the minimum-jerk profile from zero torque, as the paper advises."""
        cfg = self.config
        if not smooth:
            return (yield from self._slew_to(e.time, e.attitude, e.omega, cfg.target, h, requested, margin, horizon))
        gamma = reduced_attitude(relative_to_target(e.attitude, cfg.target))
        x1, x2 = to_transformed(gamma, e.omega)
        start_u = torque_to_u(gamma, e.omega, np.zeros(3), cfg.J, h)
        zero = np.zeros(3)
        plan = yield from self.earliest(
            lambda end: Trajectory((quintic(e.time, end, (x1, x2, start_u), (zero, zero, zero)),)), e.time, requested,
            h, margin, horizon)
        return None if plan is None else Leg(cfg.target, h, plan)

    def _slew_to(self, time: float, attitude: np.ndarray, omega: np.ndarray, frame: np.ndarray,
                 h_target: np.ndarray, wanted: float, margin: float, horizon: float) -> Work[Leg | None]:
        """Eq. 27 from the state to rest at `frame`, at the wanted time or the earliest the wheels allow."""
        h = self.momentum_in(frame, h_target)
        x1, x2 = to_transformed(reduced_attitude(relative_to_target(attitude, frame)), omega)
        plan = yield from self.earliest(lambda end: CommandGenerator(x1, x2, time, end), time, wanted, h, margin,
                                        horizon)
        return None if plan is None else Leg(frame, h, plan)

    def _from_rest(self, stop: Stop, h_target: np.ndarray, requested: float, margin: float,
                   horizon: float, steer: bool = False) -> Work[tuple[tuple[Leg, ...], str]]:
        """From (nearly) at rest: straight to the target, or through the attitude half-way along the
        rotation to it (each leg then turns at most 90 deg, gamma0 >= 0.7), whichever arrives first; with
        `steer`, when neither fits, through the attitudes that steer the momentum within the wheels' speed
        limits (firmware_model.steering), then about it to the target. The legs, and how they go."""
        cfg, w = self.config, self.config.wheels
        routes = {"": [cfg.target], "; through the attitude half-way to the target":
                  [halfway(stop.attitude, cfg.target), cfg.target]}
        options = []
        for how, route in routes.items():
            if legs := (yield from self._through(stop, route, h_target, requested, margin, horizon)):
                options.append((legs, how))
        if not options and steer:
            waypoints = steering.route(stop.attitude, self.momentum_in(stop.attitude, h_target), h_target,
                                       SPEED_MARGIN * w.Omega_max * w.IA)
            if waypoints is not None:
                steered = split([stop.attitude, *waypoints, cfg.target])
                if legs := (yield from self._through(stop, steered, h_target, requested, margin, horizon)):
                    options.append((legs, f"; steering the momentum at rest through {len(steered) - 1} attitudes "
                                          "within the wheels' speed limits, then turning about it to the target"))
        return min(options, key=lambda option: option[0][-1].end) if options else ((), "")

    def _through(self, stop: Stop, route: list[np.ndarray], h_target: np.ndarray, requested: float, margin: float,
                 horizon: float) -> Work[tuple[Leg, ...]]:
        """Rest to rest through the route's attitudes (its last the target), leg k asked to end at its share
        k / len(route) of the time to `requested`; () when a leg does not fit."""
        legs: list[Leg] = []
        time, attitude, omega = stop.time, stop.attitude, stop.omega
        for k, frame in enumerate(route):
            wanted = stop.time + (requested - stop.time) * (k + 1) / len(route)
            leg = yield from self._slew_to(time, attitude, omega, frame, h_target, wanted, margin, horizon)
            if leg is None:
                return ()
            legs.append(leg)
            time, attitude, omega = leg.end, frame, np.zeros(3)
        return tuple(legs)

    def _path(self, e: Estimate, h: np.ndarray, requested: float, margin: float, horizon: float) -> Work[Flight]:
        """Eq. 25 through the waypoints still ahead, the whole schedule stretched if the wheels need it."""
        cfg = self.config
        x1, x2 = to_transformed(reduced_attitude(relative_to_target(e.attitude, cfg.target)), e.omega)
        ahead = [(t, reduced_attitude(relative_to_target(np.asarray(q, float), cfg.target)))
                 for t, q in cfg.waypoints if t > e.time]

        def make(end: float) -> Plan:
            k = (end - e.time) / (requested - e.time)
            return path_trajectory(x1, x2, e.time, [(e.time + (t - e.time) * k, g) for t, g in ahead], end,
                                   cfg.min_gamma0)

        plan = yield from self.earliest(make, e.time, requested, h, margin, horizon)
        if plan is None:
            raise GuidanceRefusedError(f"no schedule through the waypoints within the wheels' limits by "
                                       f"{horizon:.0f} s")
        return Flight((Leg(cfg.target, h, plan),), why="the wheels cannot follow the waypoints' schedule")


def sample_times(plan: Plan) -> np.ndarray:
    """Where a plan is checked: SAMPLES points from its start to its end (at rest), and the instant before
    the end, where Eq. 29's ramp of u ends at its largest (the last steps fly it)."""
    return np.append(np.linspace(plan.start, plan.end, SAMPLES), plan.end - 1e-9 * (plan.end - plan.start))


def shifted(leg: Leg, delay: float) -> Leg:
    """A leg of Eq. 27 flown `delay` later: the same shape (Eq. 24 has no time in it), so the same excess."""
    plan = leg.plan
    assert isinstance(plan, CommandGenerator)
    if delay == 0.0:
        return leg
    return Leg(leg.frame, leg.h, CommandGenerator(plan.x1_0, plan.x2_0, plan.start + delay, plan.end + delay))


def split(attitudes: list[np.ndarray]) -> list[np.ndarray]:
    """The attitudes after the first, a turn longer than steering.LARGEST_TURN split at its half-way."""
    route: list[np.ndarray] = []
    for a, b in zip(attitudes, attitudes[1:], strict=False):
        if rotation_angle(relative_to_target(a, b)) > steering.LARGEST_TURN:
            route.append(halfway(a, b))
        route.append(b)
    return route


def halfway(attitude: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The attitude half-way along the shortest rotation from `attitude` to `target`."""
    relative = relative_to_target(attitude, target)
    relative = relative if relative[0] >= 0 else -relative
    angle = rotation_angle(relative)
    if angle == 0.0:
        return np.asarray(target, dtype=float)
    axis = relative[1:] / np.linalg.norm(relative[1:])
    return compose(np.concatenate([[math.cos(angle / 4)], math.sin(angle / 4) * axis]), target)
