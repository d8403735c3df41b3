"""Numbered requirements judged over windows, from plant truth and the bus, with the bench's own arithmetic.
Each window is anchored to what happened (a command sent or answered, its announced arrival, a mode
entered, a fault begun, or the start) with offsets; a requirement holds "always" (every sample of each
window within its bound) or "within" (some sample of each window); a window is [start, end), the one
that reaches the run's end closed. A window whose anchor never happened
fails as "never anchored"; a window with nothing measured in it is "not measured"; neither ever passes.

What the quantities are, each cycle: the pointing error to the target in force (the `[manoeuvre]`'s, then
each commanded target from the cycle its command is accepted: a slew's as its frames carried it, HOLD's
the attitude the body was in), the body rate |omega|, the largest wheel speed and torque, the estimator's
attitude error, the flight mode AP_STATUS says; per command, its answer (the last TC_ACK with its
number) and the answer's latency (from the cycle it was sent to the first TC_ACK)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from hil import quaternion
from hil.icd.database import answer_results, mode_numbers

if TYPE_CHECKING:
    from hil.judging.score import History
    from hil.scenario.schema import Scenario
    from hil.scenario.timeline import Requirement

PASS, FAIL, NEVER, UNMEASURED = "pass", "fail", "never anchored", "not measured"
RESULT_NAMES = {number: name for name, number in answer_results().items()}  # TC_ACK.result's value table
ACCEPTED, PLANNING = answer_results()["ACCEPTED"], answer_results()["PLANNING"]


@dataclass(frozen=True)
class Sent:
    """A command as the ground sent it (hil.plant.ground, the target as its frames carry it), or the
    `[manoeuvre]` as command 0."""

    seq: int
    time: float
    order: str
    target: tuple[float, float, float, float] | None = None


@dataclass
class Flight:
    """What a run gives the judge: the truth each cycle, the modes and answers heard, the commands sent."""

    history: History
    modes: list[tuple[float, int]]  # (time, AP_STATUS.mode)
    answers: list[tuple[float, dict[str, float]]]  # (time, TC_ACK's signals)
    sent: list[Sent]
    planned_arrival: float | None  # the [manoeuvre]'s, as AP_STATUS first announced it
    faults: list[float]  # when each timeline fault began
    period: float

    def answers_to(self, seq: int) -> list[tuple[float, dict[str, float]]]:
        return [(t, a) for t, a in self.answers if int(a["ack_seq"]) == seq]

    def outcome(self, seq: int) -> tuple[float, dict[str, float]] | None:
        """The command's last answer that is not PLANNING (None: none yet, or no answer)."""
        final = [(t, a) for t, a in self.answers_to(seq) if int(a["result"]) != PLANNING]
        return final[-1] if final else None


def manoeuvres_in_force(s: Scenario, flight: Flight) -> list[tuple[float, np.ndarray, float]]:
    """(from when, target, arrival asked): the [manoeuvre]'s, then each accepted command's - a slew's target
    and arrival, HOLD's attitude from its answer, RESUME's arrival to the target then in force."""
    times = np.asarray(flight.history.time)
    beta = np.asarray(flight.history.beta)
    accepted = []
    for c in flight.sent:
        answered = flight.outcome(c.seq)
        if c.seq != 0 and answered is not None and int(answered[1]["result"]) == ACCEPTED:
            accepted.append((answered[0], answered[1]["ack_time"], c))
    manoeuvres: list[tuple[float, np.ndarray, float]] = [(0.0, s.target, s.manoeuvre.t_final)]
    for when, arrival, c in sorted(accepted, key=lambda item: item[0]):
        if c.order == "SLEW" and c.target is not None:
            manoeuvres.append((when, np.asarray(c.target), arrival))
        elif c.order == "HOLD" and times.size:
            manoeuvres.append((when, beta[min(int(np.searchsorted(times, when)), times.size - 1)], when))
        elif c.order == "RESUME":
            manoeuvres.append((when, manoeuvres[-1][1], arrival))
    return manoeuvres


def targets_in_force(s: Scenario, flight: Flight) -> list[tuple[float, np.ndarray]]:
    """(from when, target): the [manoeuvre]'s target, then each accepted slew's and HOLD's."""
    return [(since, target) for since, target, _ in manoeuvres_in_force(s, flight)]


def series(quantity: str, s: Scenario, flight: Flight) -> tuple[np.ndarray, np.ndarray]:
    """(times, values) of a per-cycle quantity over the run."""
    h = flight.history
    times = np.asarray(h.time, dtype=float)
    if quantity == "pointing_error":
        values = np.empty(times.size)
        targets = targets_in_force(s, flight)
        for k, (since, target) in enumerate(targets):
            until = targets[k + 1][0] if k + 1 < len(targets) else np.inf
            chosen = (times >= since - 1e-9) & (times < until - 1e-9)
            if chosen.any():
                values[chosen] = quaternion.angle_to(np.asarray(h.beta)[chosen], target)
        return times, values
    if quantity == "body_rate":
        return times, np.linalg.norm(np.asarray(h.omega), axis=1)
    if quantity == "wheel_speed":
        return times, np.abs(np.asarray(h.Omega)).max(axis=1)
    if quantity == "wheel_torque":
        return times, np.abs(np.asarray(h.tau)).max(axis=1)
    if quantity == "estimation_error":
        return (np.array([r["time"] for r in h.estimation], dtype=float),
                np.array([r["attitude_norm"] for r in h.estimation], dtype=float))
    modes = flight.modes  # "mode": the mode's number each cycle
    return np.array([t for t, _ in modes], dtype=float), np.array([m for _, m in modes], dtype=float)


def anchors(r: Requirement, flight: Flight) -> list[float]:
    """The times the requirement's windows are anchored to, in order (empty: it never happened)."""
    w = r.window
    chosen = [c for c in flight.sent if w.command is None or c.seq == w.command]
    if w.anchor == "start":
        return [0.0]
    if w.anchor == "sent":
        return [c.time for c in chosen]
    if w.anchor == "answered":
        return [t for c in chosen if (first := flight.answers_to(c.seq)) for t in [first[0][0]]]
    if w.anchor == "arrival":
        found = []
        for c in chosen:
            if c.seq == 0:
                found += [flight.planned_arrival] if flight.planned_arrival is not None else []
            elif (outcome := flight.outcome(c.seq)) is not None and int(outcome[1]["result"]) == ACCEPTED \
                    and c.order in ("SLEW", "RESUME"):
                found.append(outcome[1]["ack_time"])
        return found
    if w.anchor == "mode":
        number, previous, entered = mode_numbers()[str(w.mode)], None, []
        for t, m in flight.modes:
            if m == number and previous != number:
                entered.append(t)
            previous = m
        return entered
    return [t for k, t in enumerate(flight.faults, start=1) if w.fault is None or k == w.fault]


def judge(r: Requirement, s: Scenario, flight: Flight, end: float) -> dict[str, Any]:
    """One requirement's verdict: passed, its verdict word, the worst value and when, the windows as
    evaluated, and what failed."""
    verdict: dict[str, Any] = {"id": r.id, "text": r.text, "quantity": r.quantity, "kind": r.kind,
                               "bound": r.bound if r.value is None else r.value, "windows": []}
    if r.quantity in ("answer", "answer_latency"):
        return _answers(r, flight, verdict)
    times = anchors(r, flight)
    if not times:
        return _said(verdict, NEVER, None, None, f"no {_anchor_said(r)} happened")
    t, values = series(r.quantity, s, flight)
    outcomes = []
    for anchor in times:
        start = anchor + r.window.start
        stop = min(end, anchor + r.window.end) if r.window.end is not None else end
        verdict["windows"].append([start, stop])
        closed = r.window.end is None or stop >= end  # a window to the run's end holds its last sample
        inside = (t >= start - 1e-9) & ((t <= stop + 1e-9) if closed else (t < stop - 1e-9))
        outcomes.append(_window(r, t[inside], values[inside], start, stop))
    failed = [o for o in outcomes if o[0] != PASS]
    worst: tuple[float | None, float | None] = (None, None)
    if r.quantity == "mode":
        worst = next(((None, at) for _, _, at, _ in (failed or outcomes) if at is not None), worst)
    else:
        measured = [(w, at) for _, w, at, _ in outcomes if w is not None]
        if measured:
            worst = (max if r.kind == "always" else min)(measured, key=lambda m: m[0])
    if not failed:
        return _said(verdict, PASS, *worst, "")
    word = FAIL if any(o[0] == FAIL for o in failed) else UNMEASURED
    return _said(verdict, word, *worst, "; ".join(o[3] for o in failed))


def _window(r: Requirement, t: np.ndarray, values: np.ndarray, start: float,
            stop: float) -> tuple[str, float | None, float | None, str]:
    """(verdict word, the worst value, when, what failed) of one window."""
    window = f"[{start:.3f}, {stop:.3f}] s"
    if not t.size:
        return UNMEASURED, None, None, f"nothing of {r.quantity} in {window}"
    if r.quantity == "mode":
        wanted = mode_numbers()[str(r.value)]
        held = values == wanted
        if r.kind == "always":
            k = int(np.argmin(held)) if not held.all() else -1
            return (PASS, None, None, "") if k < 0 else (FAIL, None, float(t[k]),
                                                        f"mode {_mode_name(values[k])} at {t[k]:.3f} s in {window}")
        k = int(np.argmax(held)) if held.any() else -1
        return (PASS, None, float(t[k]), "") if k >= 0 else (FAIL, None, None, f"never {r.value} in {window}")
    bound = float(r.bound or 0.0)
    if r.kind == "always":
        k = int(np.argmax(values))
        ok = bool(values[k] <= bound)
        return (PASS if ok else FAIL, float(values[k]), float(t[k]),
                "" if ok else f"{values[k]:.6g} at {t[k]:.3f} s > {bound:.6g} in {window}")
    met = np.flatnonzero(values <= bound)
    if met.size:
        return PASS, float(values[met[0]]), float(t[met[0]]), ""
    k = int(np.argmin(values))
    return FAIL, float(values[k]), float(t[k]), f"never <= {bound:.6g} in {window} (least {values[k]:.6g})"


def _answers(r: Requirement, flight: Flight, verdict: dict[str, Any]) -> dict[str, Any]:
    """Per command sent: its answer, or the answer's latency, within one cycle of the sending when asked."""
    chosen = [c for c in flight.sent if c.seq > 0 and (r.window.command is None or c.seq == r.window.command)]
    if not chosen:
        return _said(verdict, NEVER, None, None, "no command was sent")
    problems: list[str] = []
    worst: tuple[float | None, float | None] = (None, None)
    for c in chosen:
        verdict["windows"].append([c.time, c.time + flight.period])
        answers = flight.answers_to(c.seq)
        if not answers:
            problems.append(f"command {c.seq}: no answer within one cycle")
            continue
        if r.quantity == "answer_latency":
            latency = answers[0][0] - c.time
            if worst[0] is None or latency > worst[0]:
                worst = (latency, answers[0][0])
            if latency > float(r.bound or 0.0) + 1e-9:
                problems.append(f"command {c.seq}: answered {latency:.3f} s after it was sent > {r.bound:g} s")
            continue
        outcome = flight.outcome(c.seq)
        said = RESULT_NAMES[int(outcome[1]["result"])] if outcome else "PLANNING, no outcome"
        if said != r.value:
            problems.append(f"command {c.seq}: {said}, wanted {r.value}")
    if problems:
        return _said(verdict, FAIL, *worst, "; ".join(problems))
    return _said(verdict, PASS, *worst, "")


def _said(verdict: dict[str, Any], word: str, worst: float | None, at: float | None, why: str) -> dict[str, Any]:
    verdict.update({"verdict": word, "passed": word == PASS, "worst": worst, "at": at, "why": why})
    return verdict


def _anchor_said(r: Requirement) -> str:
    w = r.window
    if w.anchor == "mode":
        return f"entry into {w.mode}"
    if w.anchor == "fault":
        return "fault" + (f" {w.fault}" if w.fault else "")
    what = {"sent": "sending", "answered": "answer", "arrival": "accepted arrival"}.get(w.anchor, w.anchor)
    return f"{what} of command {w.command}" if w.command is not None else f"{what} of a command"


def _mode_name(number: float) -> str:
    return next((name for name, n in mode_numbers().items() if n == int(number)), str(int(number)))


def judge_all(s: Scenario, flight: Flight, end: float) -> list[dict[str, Any]]:
    return [judge(r, s, flight, end) for r in s.requirement]


class WindowWatch:
    """The requirements' windows as the run goes: each anchored as soon as its anchor happens (a command
    sent or answered, its arrival accepted, a mode entered, a fault begun), then said open when the run
    enters it and closed when it leaves it, for the live view. The verdicts are judged at the end."""

    def __init__(self, s: Scenario, flight: Flight, end: float) -> None:
        self.s, self.flight, self.end = s, flight, end
        self._known: set[tuple[str, float]] = set()
        self._pending: list[tuple[float, float, Requirement]] = []  # (start, end, requirement), not yet open
        self._open: list[tuple[float, float, Requirement]] = []
        self._heard: tuple[int, int, int, float | None] = (-1, -1, -1, None)

    def update(self, time: float) -> list[dict[str, Any]]:
        """The windows that opened or closed by `time` (s): a record each."""
        f = self.flight
        heard = (len(f.sent), len(f.answers), len(f.modes), f.planned_arrival)
        if heard != self._heard:  # something an anchor hangs on was heard: anchor what can be
            self._heard = heard
            for r in self.s.requirement:
                for anchor in anchors(r, f) if r.quantity not in ("answer", "answer_latency") else ():
                    if (r.id, anchor) not in self._known:
                        self._known.add((r.id, anchor))
                        stop = self.end if r.window.end is None else min(self.end, anchor + r.window.end)
                        self._pending.append((anchor + r.window.start, stop, r))
        said = []
        for window in [w for w in self._pending if w[0] <= time + 1e-9]:
            self._pending.remove(window)
            self._open.append(window)
            said.append(_window_record(window, "open"))
        for window in [w for w in self._open if w[1] <= time + 1e-9 and w[1] < self.end]:
            self._open.remove(window)
            said.append(_window_record(window, "closed"))
        return said


def _window_record(window: tuple[float, float, Requirement], state: str) -> dict[str, Any]:
    start, end, r = window
    return {"id": r.id, "text": r.text, "quantity": r.quantity, "state": state, "start": start, "end": end}
