"""Campaign files (TOML): a base scenario, how many runs, a master seed, fields set for every case, the
dispersions (each of one kind, applied in file order to fields named as scenario fields are), the
retention policy for the cases' logs, and the campaign's own pass criteria. Validated like scenarios: one
line naming the file and the field."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, Field, Strict, model_validator

from hil.scenario import (
    Count,
    Real,
    Scenario,
    ScenarioError,
    Section,
    Text,
    field_value,
    find_scenario,
    load_scenario,
    validated,
)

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


def load_campaign(path: str | Path) -> tuple[Campaign, Scenario, Path]:
    """The campaign and its base scenario (with the campaign's `set` fields), both validated, and the
    base's file; every dispersed field must be a field of the scenario."""
    path = find_scenario(str(path), CAMPAIGNS)
    try:
        data = tomllib.loads(path.read_bytes().decode("utf-8"))
    except FileNotFoundError:
        raise ScenarioError(f"{path}: no such file") from None
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise ScenarioError(f"{path}: not a TOML file ({error})") from None
    data.setdefault("name", path.stem)
    campaign = validated(Campaign, data, str(path))
    nearby = path.parent / campaign.base
    try:
        base_path = nearby if nearby.is_file() else find_scenario(campaign.base)
        base = load_scenario(base_path)
    except ScenarioError as error:
        raise ScenarioError(f"{path}: base: {error}") from None
    base = base.with_values(campaign.set, f"{path}: set")
    for d in campaign.dispersion:
        value = field_value(base, d.field, f"{path}: dispersion.field")
        if isinstance(value, BaseModel):
            raise ScenarioError(f"{path}: dispersion.field: {d.field} is a section; name one of its fields "
                                f"({', '.join(type(value).model_fields)})")
        if value is None and d.kind in ("normal", "uniform") and not (d.normal and d.normal.mean is not None):
            raise ScenarioError(f"{path}: dispersion.{d.kind}: {d.field} has no value in the base scenario "
                                "to disperse about; give normal.mean or set it")
        _check_components(d, value, f"{path}: dispersion")
    _check_criteria(campaign, f"{path}: criteria")
    from hil.campaign.cases import case  # the cases depend on this module's types

    try:
        case(campaign, base, 0)
    except (ScenarioError, ValueError, OverflowError) as error:
        raise ScenarioError(f"{path}: dispersion: case 0 draws a scenario the bench refuses: {error}") from None
    return campaign, base, base_path


def _check_components(d: Dispersion, value: Any, where: str) -> None:
    """A normal's sigma and mean, a uniform's bounds: shaped as the field they disperse (a sigma may be
    one number for every component)."""
    given: list[tuple[str, Any]] = []
    if d.normal is not None:
        given = [("normal.mean", d.normal.mean), ("normal.sigma", d.normal.sigma)]
    elif d.uniform is not None:
        given = [("uniform", d.uniform[0]), ("uniform", d.uniform[1])]
    shape = np.shape(value if value is not None else given[0][1]) if given else ()
    for name, numbers in given:
        if numbers is None or (name == "normal.sigma" and not isinstance(numbers, list)):
            continue
        if np.shape(numbers) != shape:
            wanted = f"{shape[0]} components" if shape else "one number"
            raise ScenarioError(f"{where}.{name}: {d.field} is {wanted}, got {numbers!r}")


def _check_criteria(campaign: Campaign, where: str) -> None:
    """Criteria the campaign can meet: percentiles of numbers a summary has; a success rate its run count
    can show (judged on the Wilson lower bound, which is below 1 even when every case passes)."""
    from hil.campaign.verdict import runs_needed, wilson  # the verdict reads this module's types
    from hil.summary import TEXT, UNITS, unit_of

    for limit in campaign.criteria.percentiles:
        if unit_of(limit.key) in (None, TEXT):
            numbers = sorted(k for k, u in UNITS.items() if u != TEXT)
            raise ScenarioError(f"{where}.percentiles.key: no summary has a number {limit.key!r} (one of: "
                                f"{', '.join(numbers)}; a vector's component as name[1])")
    rate = campaign.criteria.min_success_rate
    bound = wilson(campaign.runs, campaign.runs)[0]
    if rate is not None and bound < rate:
        needs = f"it needs runs >= {runs_needed(rate)}" if rate < 1 else "no run count can show 1"
        raise ScenarioError(f"{where}.min_success_rate: {rate:g} cannot be shown with {campaign.runs} runs (all "
                            f"passing gives a 95 % lower bound of {bound:.4f}); {needs}")
