"""The kinds of field a scenario file holds: strict numbers, flags and texts, vectors, angles and times
within the ICD's bounds, and the frozen section every table of the file is."""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, Strict

from hil.scenario.limits import T_FINAL_LIMIT, TACH_LIMIT

Real = Annotated[float, Strict(), Field(allow_inf_nan=False)]  # an int is taken as a float; a string is not
Count = Annotated[int, Strict(), Field(ge=0)]
Flag = Annotated[bool, Strict()]
Text = Annotated[str, Strict()]
Vector = tuple[Real, Real, Real]
Angle = Annotated[Real, Field(ge=-360, le=360)]  # deg
BodyRate = Annotated[Real, Field(ge=-10, le=10)]  # rad/s
WheelRate = Annotated[Real, Field(ge=-TACH_LIMIT, le=TACH_LIMIT)]  # rad/s
GyroBias = Annotated[Real, Field(ge=-1, le=1)]  # rad/s
Torque = Annotated[Real, Field(ge=-100, le=100)]  # N m
Time = Annotated[Real, Field(gt=0, le=T_FINAL_LIMIT)]  # s, within what AP_STATUS can announce
NonNegative = Annotated[Real, Field(ge=0)]


class Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
