"""A campaign file loaded: the campaign validated, its base scenario with the campaign's `set` fields,
every dispersed field a field of that scenario, criteria the campaign can meet, and case 0 drawn to
prove the dispersions give scenarios the bench flies."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel

from hil.campaign.cases import case
from hil.campaign.spec import CAMPAIGNS, Campaign, Dispersion
from hil.campaign.statistics import runs_needed, wilson
from hil.scenario.library import find_scenario, load_scenario
from hil.scenario.messages import ScenarioError, validated
from hil.scenario.schema import Scenario, field_value
from hil.summary import TEXT, UNITS, unit_of


def load_campaign(path: str | Path) -> tuple[Campaign, Scenario, Path]:
    """The campaign and its base scenario (with the campaign's `set` fields), both validated, and the
    base's file; every dispersed field must be a field of the scenario."""
    path = find_scenario(str(path), CAMPAIGNS)
    data = _campaign_data(path, ())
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
    _check_criteria(campaign, base, f"{path}: criteria")
    try:
        case(campaign, base, 0)
    except (ScenarioError, ValueError, OverflowError) as error:
        raise ScenarioError(f"{path}: dispersion: case 0 draws a scenario the bench refuses: {error}") from None
    return campaign, base, base_path


def _campaign_data(path: Path, seen: tuple[Path, ...]) -> dict[str, Any]:
    """A campaign file's TOML; with `extends`, the campaign it names with this file's keys over it (its
    `set` merged into the other's), the other's base found beside the other."""
    try:
        data = tomllib.loads(path.read_bytes().decode("utf-8"))
    except FileNotFoundError:
        raise ScenarioError(f"{path}: no such file") from None
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise ScenarioError(f"{path}: not a TOML file ({error})") from None
    if "extends" not in data:
        return data
    name = data.pop("extends")
    if not isinstance(name, str):
        raise ScenarioError(f"{path}: extends: a campaign's name or file, got {name!r}")
    nearby = path.parent / name
    try:
        parent_path = (nearby if nearby.is_file() else find_scenario(name, CAMPAIGNS)).resolve()
    except ScenarioError as error:
        raise ScenarioError(f"{path}: extends: {error}") from None
    if parent_path in (*seen, path.resolve()):
        raise ScenarioError(f"{path}: extends: {name} extends this campaign again (a cycle)")
    parent = _campaign_data(parent_path, (*seen, path.resolve()))
    base = parent.get("base")
    if isinstance(base, str) and (parent_path.parent / base).is_file():
        parent["base"] = str(parent_path.parent / base)
    return {**parent, **data, "set": {**parent.get("set", {}), **data.get("set", {})}}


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


def _check_criteria(campaign: Campaign, base: Scenario, where: str) -> None:
    """Criteria the campaign can meet: percentiles of numbers a summary has; success rates (the campaign's,
    a requirement's of the base scenario) its run count can show (judged on the Wilson lower bound, which
    is below 1 even when every case passes)."""
    for limit in campaign.criteria.percentiles:
        if unit_of(limit.key) in (None, TEXT):
            numbers = sorted(k for k, u in UNITS.items() if u != TEXT)
            raise ScenarioError(f"{where}.percentiles.key: no summary has a number {limit.key!r} (one of: "
                                f"{', '.join(numbers)}; a vector's component as name[1])")
    ids = [r.id for r in base.requirement]
    for requirement in campaign.criteria.requirements:
        if requirement not in ids:
            raise ScenarioError(f"{where}.requirements: the base scenario has no requirement {requirement!r} (it has: "
                                f"{', '.join(ids) or 'none'})")
    bound = wilson(campaign.runs, campaign.runs)[0]
    rates = [("min_success_rate", campaign.criteria.min_success_rate),
             *((f"requirements.{k}", v) for k, v in campaign.criteria.requirements.items())]
    for name, rate in rates:
        if rate is not None and bound < rate:
            needs = f"it needs runs >= {runs_needed(rate)}" if rate < 1 else "no run count can show 1"
            raise ScenarioError(f"{where}.{name}: {rate:g} cannot be shown with {campaign.runs} runs (all "
                                f"passing gives a 95 % lower bound of {bound:.4f}); {needs}")
