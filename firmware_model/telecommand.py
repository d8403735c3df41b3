"""Telecommands as the flight software receives them (the flight node assembles them from the ICD's TC_*
frames) and its answers (TC_ACK). The numbers are the ICD's value tables' (tests/test_icd.py checks
they agree with the DBC)."""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np


class Order(enum.IntEnum):
    """What a command asks: TC_ACK.ack_command, TC_MODE.command."""

    SLEW = 0
    SAFE = 1
    RESUME = 2
    HOLD = 3


class Result(enum.IntEnum):
    """TC_ACK.result: accepted, or why not."""

    ACCEPTED = 0
    MALFORMED = 1
    INCOMPLETE = 2  # a command split over frames of which some did not come: applied whole or not at all
    ARRIVAL_PASSED = 3  # the arrival is not ahead (the answer's time: now)
    ARRIVAL_UNREACHABLE = 4  # before the earliest arrival the wheels allow (the answer's time: that arrival)
    ARRIVAL_BEYOND_ICD = 5  # later than AP_STATUS can announce (the answer's time: the latest it can)
    NOT_ALLOWED = 6  # not in this mode (the answer's mode: the mode it is in)
    PLAN_REFUSED = 7  # no plan within the wheels' limits: the manoeuvre in force goes on
    PLANNING = 8  # taken, its plan being made: ACCEPTED, or the refusal, follows when it is made


@dataclass(frozen=True)
class Telecommand:
    """One command as received: a slew (`target`, scalar first, and `arrival`), a mode command (SAFE,
    RESUME with its `arrival`, HOLD here); `problem` says why it cannot be taken as received (INCOMPLETE,
    MALFORMED)."""

    seq: int
    order: Order
    target: np.ndarray | None = None
    arrival: float = 0.0
    problem: Result | None = None


@dataclass(frozen=True)
class Answer:
    """TC_ACK: the command's sequence number, what it asked, the result, the reason's number (s) and the
    mode after it."""

    seq: int
    order: Order
    result: Result
    time: float
    mode: int
    why: str = ""  # said in the event, not on the bus
