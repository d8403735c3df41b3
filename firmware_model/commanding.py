"""Telecommands in flight: each answered in the cycle it arrives (TC_ACK), accepted or refused with the
reason and its number (PLANNING when its plan takes more than the cycle: ACCEPTED or the refusal follows
when it is made), and every command and answer an event. A slew (a new target and its arrival,
while slewing or holding) and RESUME (from SAFE, to the target in force) are planned from the state they
find, as the first manoeuvre is; the plan's arrival must be the one asked for (an earlier one is refused
with the earliest the planner found), and a refused command, or a plan that fails, leaves the manoeuvre
in force as it was. SAFE is commanded from any other mode and holds at rest until RESUME; HOLD holds the
attitude the body is in."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

from firmware_model.attitude import inertial_momentum, reduced_attitude, relative_to_target
from firmware_model.estimator import Estimate
from firmware_model.modes import Commanded, Mode, Planning, Transition
from firmware_model.planner import Flight
from firmware_model.telecommand import Answer, Order, Result, Telecommand

if TYPE_CHECKING:
    from firmware_model.autopilot import Autopilot

ARRIVAL_TOLERANCE = 1e-6  # s: a plan arriving later than asked by more than this is not the command's


def answer(ap: Autopilot, seq: int, order: Order, result: Result, time: float, now: float, why: str = "") -> None:
    """TC_ACK for the command, and its event."""
    ap.answers.append(Answer(seq, order, result, time, int(ap.mode), why))
    said = {Result.ACCEPTED: "accepted", Result.PLANNING: "taken, its plan being made"}.get(result)
    said = said or f"refused ({result.name}" + (f": {why})" if why else ")")
    ap.note(now, f"telecommand {seq} ({order.name}): {said}")


def _described(tc: Telecommand) -> str:
    if tc.order == Order.SLEW and tc.target is not None:
        return f"slew to {np.round(tc.target, 6).tolist()} arriving at {tc.arrival:.3f} s"
    return tc.order.name + (f" arriving at {tc.arrival:.3f} s" if tc.order == Order.RESUME else "")


class Commanding:
    def take(self, ap: Autopilot, tc: Telecommand, e: Estimate | None, now: float) -> Transition | None:
        """One telecommand of this cycle: answered, and what it changes (a transition, or a plan begun)."""
        ap.note(now, f"telecommand {tc.seq} received: {_described(tc)}")
        refusal = self._refusal(ap, tc, e, now)
        if refusal is not None:
            result, number, why = refusal
            answer(ap, tc.seq, tc.order, result, number, now, why)
            return None
        assert e is not None
        if tc.order == Order.SAFE:
            ap.planning = None  # safety first: a plan under way is dropped
            ap.safe.commanded = True
            answer(ap, tc.seq, tc.order, Result.ACCEPTED, now, now)
            return Transition(Mode.SAFE, f"telecommand {tc.seq}: SAFE commanded; at rest until RESUME")
        if tc.order == Order.HOLD:
            here = e.attitude if e.attitude[0] >= 0 else -e.attitude
            ap.retarget(dataclasses.replace(ap.config, target=np.array(here), t_final=now, waypoints=()))
            ap.t_final = now
            cfg = ap.config
            gamma = reduced_attitude(relative_to_target(e.attitude, cfg.target))
            ap.h_inertial = inertial_momentum(gamma, e.omega, e.Omega, cfg.I0, cfg.wheels.IA * np.ones(3))  # Eq. 13
            answer(ap, tc.seq, tc.order, Result.ACCEPTED, now, now)
            return Transition(Mode.HOLD, f"telecommand {tc.seq}: holding the attitude it is in")
        before = Commanded(tc.seq, tc.order, ap.config, ap.h_inertial, ap.t_final)
        target = tc.target if tc.order == Order.SLEW else ap.config.target
        ap.retarget(dataclasses.replace(ap.config, target=np.asarray(target, dtype=float), t_final=tc.arrival,
                                        waypoints=()))
        ap.t_final = tc.arrival
        if tc.order == Order.RESUME:
            ap.safe.commanded = False
        transition = ap.acquire(e, context=f" (telecommand {tc.seq})", commanded=before)
        if ap.planning is not None:  # still being made: said now, and again when it is made
            answer(ap, tc.seq, tc.order, Result.PLANNING, tc.arrival, now)
        return transition

    def _refusal(self, ap: Autopilot, tc: Telecommand, e: Estimate | None,
                 now: float) -> tuple[Result, float, str] | None:
        """Why the command cannot be taken now: (result, the reason's number, why), or None."""
        cfg = ap.config
        if tc.problem is not None:
            why = "its frames did not all come in one cycle" if tc.problem == Result.INCOMPLETE else \
                "not a unit quaternion" if tc.order == Order.SLEW else "not a command of the ICD"
            return tc.problem, now, why
        if e is None:
            return Result.NOT_ALLOWED, now, "no estimate of the state yet"
        allowed = {Order.SLEW: (Mode.SLEW, Mode.HOLD), Order.HOLD: (Mode.SLEW, Mode.HOLD), Order.RESUME: (Mode.SAFE,),
                   Order.SAFE: tuple(m for m in Mode if m != Mode.SAFE)}[tc.order]
        if ap.mode not in allowed:
            return Result.NOT_ALLOWED, now, f"not in {ap.mode.name} (only in {', '.join(m.name for m in allowed)})"
        if ap.planning is not None and tc.order != Order.SAFE:
            return Result.NOT_ALLOWED, now, "a plan is being made"
        if tc.order in (Order.SLEW, Order.RESUME):
            if tc.arrival < now + 2 * cfg.period:
                return Result.ARRIVAL_PASSED, now, f"{tc.arrival:.3f} s is not ahead of {now:.3f} s"
            if tc.arrival > cfg.latest_arrival:
                return Result.ARRIVAL_BEYOND_ICD, cfg.latest_arrival, \
                    f"later than the {cfg.latest_arrival:g} s AP_STATUS can announce"
        return None

    def taken(self, ap: Autopilot, planning: Planning, e: Estimate, flight: Flight) -> bool:
        """A commanded plan made: taken up if it arrives when asked, else refused with the earliest arrival
        the planner found, the manoeuvre in force kept."""
        commanded = planning.commanded
        assert commanded is not None
        if flight.arrival > planning.requested + ARRIVAL_TOLERANCE:
            self.refused(ap, planning, e, Result.ARRIVAL_UNREACHABLE, flight.arrival,
                         f"the earliest arrival within the wheels' limits is {flight.arrival:.3f} s ({flight.why})")
            return False
        answer(ap, commanded.seq, commanded.order, Result.ACCEPTED, flight.arrival, e.time)
        return True

    def refused(self, ap: Autopilot, planning: Planning, e: Estimate, result: Result, time: float, why: str) -> None:
        """A commanded plan that cannot be flown: said, and the manoeuvre in force before it restored."""
        commanded = planning.commanded
        assert commanded is not None
        ap.retarget(commanded.config)
        ap.h_inertial, ap.t_final = commanded.h_inertial, commanded.t_final
        if commanded.order == Order.RESUME:
            ap.safe.commanded = True
        answer(ap, commanded.seq, commanded.order, result, time, e.time, why)
