"""A scenario's timeline and its requirements. `[[timeline]]` entries happen at their times: a telecommand
the ground sends (a slew, or SAFE, RESUME, HOLD), numbered 1, 2, ... in file order (`[manoeuvre]` is
command 0, at t = 0), or a fault that begins then. `[[requirement]]`s are numbered statements the bench
judges from plant truth and the bus over windows anchored to a time or to what happened."""

from __future__ import annotations

import re
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from hil.icd.database import answer_results, mode_numbers
from hil.scenario.fields import Angle, Count, Real, Section, Text, Time, Vector

MODES = tuple(mode_numbers())
ORDERS = ("SAFE", "RESUME", "HOLD")
FAULTS = ("frame_loss", "st_outage", "st_outlier", "crash", "driver_degradation", "driver_failure")
RESULTS = tuple(answer_results())  # TC_ACK.result's value table
NUMBERS = {"pointing_error": "rad", "body_rate": "rad/s", "wheel_speed": "rad/s", "wheel_torque": "N m",
           "estimation_error": "rad", "answer_latency": "s"}  # a quantity judged against a bound, and its unit
NAMED = {"mode": MODES, "answer": RESULTS}  # a quantity judged against a name
ANCHORS = ("start", "sent", "answered", "arrival", "mode", "fault")
ID = r"[A-Za-z][A-Za-z0-9_.-]{0,39}"
MAX_COMMANDS = 255  # the ICD's sequence numbers


class Slew(Section):
    target_axis: Vector = (1.0, 0.0, 0.0)
    target_angle_deg: Angle = 0.0
    arrival: Time  # s from the start of the run


class TimelineEntry(Section):
    at: Annotated[Real, Field(ge=0)]  # s
    slew: Slew | None = None
    mode: Literal[ORDERS] | None = None  # type: ignore[valid-type]
    arrival: Time | None = None  # RESUME's
    fault: Literal[FAULTS] | None = None  # type: ignore[valid-type]
    duration: Annotated[Real, Field(gt=0)] | None = None  # s: frame_loss, st_outage
    probability: Annotated[Real, Field(gt=0, le=1)] = 1.0  # frame_loss: a sensor frame's chance of loss
    angle_deg: Annotated[Real, Field(gt=0, le=180)] | None = None  # st_outlier
    wheel: Annotated[int, Field(ge=1, le=3)] | None = None  # driver_failure's; driver_degradation's (none: all)
    current: Annotated[Real, Field(gt=0, le=1)] | None = None  # driver_degradation: the share of i_max left

    @model_validator(mode="after")
    def _one_thing(self) -> TimelineEntry:
        given = [name for name in ("slew", "mode", "fault") if getattr(self, name) is not None]
        if len(given) != 1:
            raise ValueError(f"an entry is one of slew, mode or fault, got {', '.join(given) or 'none'}")
        if (self.arrival is not None) != (self.mode == "RESUME"):
            raise ValueError("arrival: RESUME needs one, and only RESUME takes one (a slew's is in slew)")
        if self.slew is not None and not np.linalg.norm(self.slew.target_axis) > 1e-9:
            raise ValueError("slew.target_axis: must not be the zero vector")
        if (self.duration is not None) != (self.fault in ("frame_loss", "st_outage")):
            raise ValueError("duration: frame_loss and st_outage need one, and only they take one")
        if (self.angle_deg is not None) != (self.fault == "st_outlier"):
            raise ValueError("angle_deg: st_outlier needs one, and only it takes one")
        if (self.current is not None) != (self.fault == "driver_degradation"):
            raise ValueError("current: driver_degradation needs one, and only it takes one")
        if (self.wheel is None and self.fault == "driver_failure") or \
                (self.wheel is not None and self.fault not in ("driver_failure", "driver_degradation")):
            raise ValueError("wheel: driver_failure needs one, and only the driver faults take one")
        return self

    @property
    def is_command(self) -> bool:
        return self.fault is None


class Window(Section):
    anchor: Literal[ANCHORS] = "start"  # type: ignore[valid-type]
    command: Count | None = None  # sent, answered, arrival: that command (0: [manoeuvre]); none: each
    mode: Literal[MODES] | None = None  # type: ignore[valid-type]  # anchor "mode": each time it is entered
    fault: Annotated[int, Field(ge=1)] | None = None  # anchor "fault": that fault entry (1, 2, ...); none: each
    start: Real = 0.0  # s after the anchor
    end: Real | None = None  # s after the anchor; none: to the end of the run


class Requirement(Section):
    id: Text
    text: Text = ""
    quantity: Literal[tuple(NUMBERS) + tuple(NAMED)]  # type: ignore[valid-type]
    bound: Annotated[Real, Field(ge=0)] | None = None  # the most the quantity may be
    value: Text | None = None  # the name it must have (a mode, an answer)
    kind: Literal["always", "within"] = "always"  # throughout the window, or at some moment within it
    window: Window = Window()

    @field_validator("id")
    @classmethod
    def _id(cls, given: str) -> str:
        if not re.fullmatch(ID, given):
            raise ValueError("must be a letter, then letters, digits, '_', '.' or '-', at most 40 (it names a JUnit "
                             f"test case), got {given!r}")
        return given

    @model_validator(mode="after")
    def _judged(self) -> Requirement:
        if self.quantity in NUMBERS and (self.bound is None or self.value is not None):
            raise ValueError(f"bound: {self.quantity} is judged against a bound ({NUMBERS[self.quantity]}), "
                             "not a value")
        if self.quantity in NAMED:
            if self.bound is not None or self.value not in NAMED[self.quantity]:
                raise ValueError(f"value: {self.quantity} is judged against one of {', '.join(NAMED[self.quantity])},"
                                 f" got {self.value!r}")
        if self.quantity in ("answer", "answer_latency") and self.window.anchor != "sent":
            raise ValueError(f"window.anchor: {self.quantity} is judged for commands sent (anchor \"sent\")")
        w = self.window
        if w.end is not None and w.end <= w.start:
            raise ValueError("window.end: must come after window.start")
        if (w.command is not None) and w.anchor not in ("sent", "answered", "arrival"):
            raise ValueError("window.command: only for the anchors sent, answered and arrival")
        if (w.mode is None) != (w.anchor != "mode"):
            raise ValueError("window.mode: the anchor \"mode\" needs one, and only it takes one")
        if w.fault is not None and w.anchor != "fault":
            raise ValueError("window.fault: only for the anchor \"fault\"")
        return self


def check_timeline(timeline: tuple[TimelineEntry, ...], requirements: tuple[Requirement, ...],
                   duration: float) -> None:
    """What the entries refer to exists: commands within the ICD's numbering, entries within the run, the
    commands and faults requirements name, requirement ids unique."""
    commands = sum(e.is_command for e in timeline)
    faults = len(timeline) - commands
    if commands > MAX_COMMANDS:
        raise ValueError(f"timeline: {commands} commands, more than the {MAX_COMMANDS} the ICD can number")
    late = [i for i, e in enumerate(timeline) if e.at >= duration]
    if late:
        raise ValueError(f"timeline: entry {late[0] + 1} at {timeline[late[0]].at:g} s is not within the run's "
                         f"duration {duration:g} s")
    ids = [r.id for r in requirements]
    if len(ids) != len(set(ids)):
        raise ValueError(f"requirement: id {next(i for i in ids if ids.count(i) > 1)} is given twice")
    for r in requirements:
        if r.window.command is not None and r.window.command > commands:
            raise ValueError(f"requirement {r.id}: window.command {r.window.command}: the timeline has {commands}")
        if r.window.fault is not None and r.window.fault > faults:
            raise ValueError(f"requirement {r.id}: window.fault {r.window.fault}: the timeline has {faults}")
