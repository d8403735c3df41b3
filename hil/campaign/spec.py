"""Campaign files (TOML): a base scenario, how many runs, a master seed, fields set for every case, the
dispersions (each of one kind, applied in file order to fields named as scenario fields are), the
retention policy for the cases' logs, and the campaign's own pass criteria. Validated like scenarios: one
line naming the file and the field."""

from __future__ import annotations

from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, Strict, model_validator

from hil.scenario.schema import Count, Real, Section, Text

NUMBERS = Real | list[Real]
CAMPAIGNS = "campaigns"  # the library's folder of campaigns


Sigma = Annotated[Real, Field(ge=0)]


def _ordered(low: Any, high: Any, what: str) -> None:
    """low <= high, per component for vectors of one length."""
    lows, highs = np.atleast_1d(np.asarray(low, dtype=float)), np.atleast_1d(np.asarray(high, dtype=float))
    if lows.shape != highs.shape:
        raise ValueError(f"{what}: low and high must have as many components ({lows.size} and {highs.size})")
    if np.any(lows > highs):
        raise ValueError(f"{what}: low must not exceed high, got {low!r} and {high!r}")


class Normal(Section):
    sigma: Sigma | list[Sigma]  # per component for a vector
    mean: NUMBERS | None = None  # default: the base scenario's value
    truncate: Annotated[Real, Field(gt=0)] | None = None  # in sigmas


class Magnitude(Section):
    uniform: tuple[Annotated[Real, Field(ge=0)], Annotated[Real, Field(ge=0)]]  # low, high
    of: Literal["rad/s", "wheel_storage"] = "rad/s"  # wheel_storage: a fraction of the momentum the wheels hold

    @model_validator(mode="after")
    def _low_to_high(self) -> Magnitude:
        _ordered(*self.uniform, "uniform")
        return self


class Direction(Section):
    magnitude: Magnitude


class Rotation(Section):
    cone_deg: Annotated[Real, Field(gt=0, le=180)] = 180.0


class Inertia(Section):
    moments_percent: Annotated[Real, Field(ge=0, lt=50)]
    axes_deg: Annotated[Real, Field(ge=0, le=30)] = 0.0


INERTIAS = ("spacecraft.I0", "autopilot.I0")  # the body's, and the firmware's belief of it
KINDS = ("normal", "uniform", "choice", "direction", "rotation", "inertia")


class Dispersion(Section):
    field: Text
    normal: Normal | None = None
    uniform: tuple[NUMBERS, NUMBERS] | None = None  # low, high (per component for a vector)
    choice: list[Any] | None = None
    direction: Direction | None = None  # a vector: uniform direction times a magnitude
    rotation: Rotation | None = None  # initial.quaternion: the nominal attitude turned within a cone
    inertia: Inertia | None = None  # spacecraft.I0, or autopilot.I0 (about spacecraft.I0 when it is unset)

    @model_validator(mode="after")
    def _one_kind(self) -> Dispersion:
        given = [k for k in KINDS if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(f"field: give exactly one of {', '.join(KINDS)} for {self.field}, got "
                             f"{', '.join(given) or 'none'}")
        if self.rotation is not None and self.field != "initial.quaternion":
            raise ValueError("field: a rotation disperses initial.quaternion")
        if self.inertia is not None and self.field not in INERTIAS:
            raise ValueError(f"field: an inertia dispersion disperses {' or '.join(INERTIAS)}")
        if self.choice is not None and not self.choice:
            raise ValueError("choice: must not be empty")
        if self.uniform is not None:
            _ordered(*self.uniform, "uniform")
        if self.direction is not None and self.direction.magnitude.of == "wheel_storage" and \
                self.field != "initial.omega":
            raise ValueError("direction: a magnitude of the wheels' storage is for initial.omega")
        return self

    @property
    def kind(self) -> str:
        return next(k for k in KINDS if getattr(self, k) is not None)


class Percentile(Section):
    key: Text  # a summary.json key
    percentile: Annotated[Real, Field(ge=0, le=100)]
    max: Real


class CampaignCriteria(Section):
    min_success_rate: Annotated[Real, Field(ge=0, le=1)] | None = None  # judged on the lower 95 % Wilson bound
    percentiles: list[Percentile] = []
    # by requirement id: the least share of cases meeting it, judged on the lower 95 % Wilson bound
    requirements: dict[str, Annotated[Real, Field(ge=0, le=1)]] = {}


class Campaign(Section):
    name: Text
    description: Text = ""
    base: Text  # a scenario library name, or a file relative to the campaign file
    runs: Annotated[int, Strict(), Field(ge=1, le=1_000_000)]
    seed: Count
    retain: Literal["none", "failures", "all"] = "failures"
    duration_margin_s: Annotated[Real, Field(ge=0)] | None = None  # each case runs to its t_final plus this
    set: dict[str, Any] = {}  # fields every case has, by dotted name
    dispersion: list[Dispersion] = []
    criteria: CampaignCriteria = CampaignCriteria()
