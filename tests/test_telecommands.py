"""Telecommands in flight, the firmware on the scipy reference plant: every command answered in the step
it arrives; a new target flown from the state it finds, to the arrival asked; a refused command (an
arrival passed, one the wheels cannot meet, a command not allowed in the mode, a split command not all
come) leaving the manoeuvre in force as it was; SAFE commanded to rest, then RESUME to the target."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from firmware_model.attitude import compose, conjugate, rotation_angle
from firmware_model.autopilot import Autopilot, Measurement, Mode
from firmware_model.telecommand import Answer, Order, Result, Telecommand
from tests.support.reference_plant import hold_step, paper_state, wheel_torque
from tests.test_firmware import config

T = 0.1


def rotated(q: np.ndarray, axis: tuple[float, float, float], degrees: float) -> np.ndarray:
    """q turned further by `degrees` about a body axis."""
    half = np.radians(degrees) / 2
    turn = np.r_[np.cos(half), np.sin(half) * np.asarray(axis, dtype=float)]
    return compose(turn, q)


@dataclasses.dataclass
class Flown:
    autopilot: Autopilot
    answers: dict[int, list[tuple[float, Answer]]]  # seq: (time answered, answer)
    modes: list[Mode]
    y: np.ndarray  # the plant's state at the end
    at: dict[float, np.ndarray]  # the plant's attitude at chosen times
    events: list[str]


def fly(seconds: float, commands: dict[float, list[Telecommand]], keep: tuple[float, ...] = ()) -> Flown:
    """The paper's slew on the reference plant, the telecommands sent at their times."""
    autopilot = Autopilot(config())
    y = paper_state()
    answers: dict[int, list[tuple[float, Answer]]] = {}
    modes, at, events = [], {}, []
    for k in range(round(seconds / T)):
        t = k * T
        sent = next((c for when, c in commands.items() if abs(when - t) < T / 2), [])
        command = autopilot.step(Measurement(t, y[4:7].copy(), y[7:10].copy(), y[:4].copy(), tuple(sent)))
        for a in command.answers:
            answers.setdefault(a.seq, []).append((t, a))
        modes.append(command.mode)
        events.extend(command.events)
        if any(abs(t - when) < T / 2 for when in keep):
            at[round(t, 6)] = y[:4].copy()
        y = hold_step(y, t, T, lambda W, v=command.voltages: wheel_torque(v, W))
    return Flown(autopilot, answers, modes, y, at, events)


def answered(flown: Flown, seq: int, sent: float) -> Answer:
    """The command's last answer, checking its first came in the cycle it was sent (PLANNING, when the
    plan took longer than the cycle, and then only the last says the outcome)."""
    (when, first), *later = flown.answers[seq]
    assert when == pytest.approx(sent), (when, sent)
    if later:
        assert first.result == Result.PLANNING and len(later) == 1
    return (later or [(when, first)])[-1][1]


def error_to(y: np.ndarray, target: np.ndarray) -> float:
    return float(rotation_angle(compose(y[:4], conjugate(target))))


PAPER_TARGET = np.array([1.0, 0.0, 0.0, 0.0])
NEW_TARGET = rotated(PAPER_TARGET, (0.0, 0.0, 1.0), 20.0)


def test_a_new_target_while_holding_is_answered_at_once_and_flown_to_the_arrival_asked():
    flown = fly(215.0, {110.0: [Telecommand(1, Order.SLEW, NEW_TARGET, 200.0)]})
    answer = answered(flown, 1, 110.0)
    assert answer.result == Result.ACCEPTED and answer.time == pytest.approx(200.0)
    assert flown.autopilot.mode == Mode.HOLD and flown.autopilot.t_final == pytest.approx(200.0)
    assert error_to(flown.y, NEW_TARGET) < 1e-6 and np.linalg.norm(flown.y[4:7]) < 1e-6
    said = [e for e in flown.events if "telecommand 1" in e]
    assert said == ["t=110.000 s telecommand 1 received: slew to " + f"{np.round(NEW_TARGET, 6).tolist()} arriving at "
                    "200.000 s", "t=110.000 s telecommand 1 (SLEW): accepted",
                    "t=110.000 s HOLD -> SLEW: h^I = [0.51796, 0.77896, 0.28042] N m s measured; slewing to arrive at "
                    "200.00 s (telecommand 1)"], said


@pytest.mark.parametrize(("command", "result", "number"), [
    (Telecommand(1, Order.SLEW, NEW_TARGET, 105.0), Result.ARRIVAL_PASSED, 110.0),
    (Telecommand(1, Order.SLEW, NEW_TARGET, 1500.0), Result.ARRIVAL_BEYOND_ICD, 1000.0),
    (Telecommand(1, Order.RESUME, arrival=150.0), Result.NOT_ALLOWED, 110.0),
    (Telecommand(1, Order.SLEW, problem=Result.INCOMPLETE), Result.INCOMPLETE, 110.0),
    (Telecommand(1, Order.SLEW, problem=Result.MALFORMED), Result.MALFORMED, 110.0),
])
def test_a_refused_command_is_answered_with_its_reason_and_the_hold_goes_on(command, result, number):
    flown = fly(130.0, {110.0: [command]})
    answer = answered(flown, 1, 110.0)
    assert answer.result == result and answer.time == pytest.approx(number)
    assert answer.mode == Mode.HOLD and flown.autopilot.mode == Mode.HOLD
    assert np.array_equal(flown.autopilot.config.target, PAPER_TARGET)
    assert error_to(flown.y, PAPER_TARGET) < 1e-6


def test_an_arrival_the_wheels_cannot_meet_is_refused_with_the_earliest_they_can():
    flown = fly(140.0, {110.0: [Telecommand(1, Order.SLEW, rotated(PAPER_TARGET, (1.0, 0.0, 0.0), 90.0), 112.0)]})
    answer = answered(flown, 1, 110.0)
    assert answer.result == Result.ARRIVAL_UNREACHABLE and answer.time > 112.0 + 1.0  # the planner's earliest
    assert flown.autopilot.mode == Mode.HOLD and error_to(flown.y, PAPER_TARGET) < 1e-6


def test_a_new_target_while_slewing_is_flown_from_the_state_it_finds():
    flown = fly(200.0, {40.0: [Telecommand(7, Order.SLEW, NEW_TARGET, 190.0)]})
    assert answered(flown, 7, 40.0).result == Result.ACCEPTED
    assert flown.autopilot.mode == Mode.HOLD and error_to(flown.y, NEW_TARGET) < 1e-6


def test_safe_commanded_brings_the_body_to_rest_then_resume_flies_to_the_target():
    flown = fly(260.0, {50.0: [Telecommand(2, Order.SAFE)], 150.0: [Telecommand(3, Order.RESUME, arrival=250.0)]},
                keep=(149.0,))
    assert answered(flown, 2, 50.0).result == Result.ACCEPTED
    assert answered(flown, 3, 150.0).result == Result.ACCEPTED
    safe = flown.modes[500:1500]
    assert set(safe) == {Mode.SAFE}  # no retry of its own while commanded
    assert flown.autopilot.mode == Mode.HOLD and error_to(flown.y, PAPER_TARGET) < 1e-6


def test_safe_while_in_safe_and_hold_here_while_slewing():
    flown = fly(80.0, {30.0: [Telecommand(1, Order.HOLD)], 60.0: [Telecommand(2, Order.SAFE)],
                       70.0: [Telecommand(3, Order.SAFE)]}, keep=(30.0,))
    assert answered(flown, 1, 30.0).result == Result.ACCEPTED
    assert flown.modes[300] == Mode.HOLD
    assert answered(flown, 3, 70.0).result == Result.NOT_ALLOWED
    assert flown.autopilot.mode == Mode.SAFE and np.linalg.norm(flown.y[4:7]) < 1e-3
