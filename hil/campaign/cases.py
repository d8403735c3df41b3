"""The cases of a campaign: case k's scenario drawn from a seed sequence spawned from the master seed, so
any case comes out the same drawn alone, on any machine, in any order."""

from __future__ import annotations

from typing import Any

import numpy as np

from hil import quaternion
from hil.campaign import sampling
from hil.campaign.spec import Campaign, Dispersion
from hil.scenario.limits import SEED_LIMIT
from hil.scenario.messages import ScenarioError
from hil.scenario.schema import Scenario, field_value

SEED = "sensors.seed"


class CaseError(ScenarioError):
    """A case drew a scenario the bench refuses; `values` holds what it drew, the refused value last."""

    def __init__(self, message: str, values: dict[str, Any]) -> None:
        super().__init__(message)
        self.values = values


def generator(campaign: Campaign, k: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(campaign.seed, spawn_key=(k,)))


def draw(d: Dispersion, rng: np.random.Generator, scenario: Scenario) -> dict[str, Any]:
    """One dispersion's value for a case, as the fields it sets (a rotation also clears axis and angle)."""
    current = field_value(scenario, d.field)
    if d.normal is not None:
        mean = np.asarray(current if d.normal.mean is None else d.normal.mean, dtype=float)
        value: Any = sampling.normal(rng, mean, np.asarray(d.normal.sigma, dtype=float), d.normal.truncate)
    elif d.uniform is not None:
        value = rng.uniform(np.asarray(d.uniform[0], dtype=float), np.asarray(d.uniform[1], dtype=float))
    elif d.choice is not None:
        value = d.choice[int(rng.integers(len(d.choice)))]
    elif d.direction is not None:
        value = _tumble(d, rng, scenario)
    elif d.rotation is not None:
        turned = sampling.turned(rng, scenario.initial.attitude, d.rotation.cone_deg)
        return {d.field: turned.tolist(), "initial.axis": None, "initial.angle_deg": None}
    else:
        assert d.inertia is not None
        nominal = scenario.spacecraft.I0 if current is None else current
        value = sampling.inertia(rng, np.asarray(nominal), d.inertia.moments_percent, d.inertia.axes_deg,
                                 scenario.spacecraft.IA)
    return {d.field: value.tolist() if isinstance(value, np.ndarray) else value}


def _tumble(d: Dispersion, rng: np.random.Generator, scenario: Scenario) -> np.ndarray:
    """A uniform direction times a magnitude: in its own unit, or (`wheel_storage`, for a body rate) as the
    fraction of the momentum the wheels can store along the direction they will hold it in at the end,
    at rest at the target (the body's momentum is fixed in inertial space)."""
    assert d.direction is not None
    direction = sampling.uniform_direction(rng)
    magnitude = d.direction.magnitude
    fraction = rng.uniform(*magnitude.uniform)
    if magnitude.of == "rad/s":
        return fraction * direction
    momentum = final_momentum(scenario, direction)  # per rad/s along `direction`
    storage = sampling.storage_along(momentum / np.linalg.norm(momentum), scenario.spacecraft.IA,
                                     scenario.motor.Omega_max)
    return fraction * storage / float(np.linalg.norm(momentum)) * direction


def final_momentum(scenario: Scenario, omega: np.ndarray) -> np.ndarray:
    """The body's momentum I0 omega at the start, in the body axes it will have at rest at the target:
    C(target) C(start)^T I0 omega (Eq. 6)."""
    inertial = quaternion.rotation_matrix(scenario.initial.attitude) @ (np.asarray(scenario.spacecraft.I0) @ omega)
    return quaternion.rotation_matrix(scenario.target).T @ inertial


def case(campaign: Campaign, base: Scenario, k: int) -> tuple[Scenario, dict[str, Any]]:
    """Case k's scenario, and the value of each field the dispersions set. Unless a dispersion sets it, the
    case's sensor seed is drawn from its own sequence too."""
    rng = generator(campaign, k)
    scenario, values = base, {}
    for d in campaign.dispersion:  # in file order: a later dispersion sees what an earlier one drew
        drawn = draw(d, rng, scenario)
        values[d.field] = drawn[d.field]
        try:
            scenario = scenario.with_values(drawn, f"case {k}")
        except ScenarioError as error:
            raise CaseError(str(error), values) from None
    fixed: dict[str, Any] = {"name": f"{campaign.name}-{k:05d}"}
    if SEED not in values:
        fixed[SEED] = int(rng.integers(SEED_LIMIT))
    if campaign.duration_margin_s is not None:
        fixed["duration"] = scenario.manoeuvre.t_final + campaign.duration_margin_s
    return scenario.with_values(fixed, f"case {k}"), values


def flat(name: str, value: Any) -> dict[str, Any]:
    """A value as table columns: vectors as name[1], name[2], ...; matrices as name[1,1], ..."""
    if isinstance(value, list | tuple) and value and isinstance(value[0], list | tuple):
        return {f"{name}[{i + 1},{j + 1}]": v for i, row in enumerate(value) for j, v in enumerate(row)}
    if isinstance(value, list | tuple):
        return {f"{name}[{i + 1}]": v for i, v in enumerate(value)}
    return {name: value}
