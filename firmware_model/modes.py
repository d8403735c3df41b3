"""The mode machine's vocabulary: the modes, a transition between them, what is flown while a plan is
made, and a plan being made in the background with what it is for (and the telecommand that asked)."""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from firmware_model.config import AutopilotConfig
from firmware_model.planner import Flight
from firmware_model.telecommand import Order
from firmware_model.work import Task


class Mode(enum.IntEnum):
    ACQUIRE = 0
    SLEW = 1
    HOLD = 2
    SAFE = 3
    DETUMBLE = 4


@dataclass(frozen=True)
class Transition:
    """A change of mode a step decided, applied by the machine (and said as an event)."""

    mode: Mode
    reason: str


class Waiting(enum.Enum):
    """What the mode machine flies while a plan is made."""

    COAST = "zero wheel torque"
    BRAKE = "braking on"
    SAFE = "SAFE's damping or hold at rest"


class Purpose(enum.Enum):
    """What a plan is for, and so what the machine does with it once made."""

    MANOEUVRE = "the manoeuvre"  # from ACQUIRE or a SAFE retry: DETUMBLE or SLEW
    SLEW_FROM_STOP = "the slew from the stop"  # after a detumble: SLEW
    REPLAN = "a re-plan"  # at the arrival off target, or a wheel saturated: the slew goes on (or detumbles)


@dataclass
class Commanded:
    """A plan a telecommand asked for, with the manoeuvre in force before it (kept if the plan fails)."""

    seq: int
    order: Order
    config: AutopilotConfig
    h_inertial: np.ndarray | None
    t_final: float


@dataclass
class Planning:
    """A plan being made in the background, a bounded slice of it each control step."""

    task: Task[Flight]
    asked: float  # s
    purpose: Purpose
    context: str  # said when it is taken up: the arrival's extension, or the re-plan's reason
    waiting: Waiting
    requested: float  # the arrival asked for
    retry: bool = False  # SAFE trying again: its start and its refusal are SAFE's own events
    late: bool = False
    commanded: Commanded | None = None
