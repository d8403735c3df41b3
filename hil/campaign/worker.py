"""What a campaign worker does with one case: draw it from the campaign's seeds, fly it through the bench
(the same run_scenario as `hil run`, on the bus the campaign names, its log kept in memory), and hand back
its table row and, when the retention policy keeps it, its MCAP log. A case that cannot run is a row too:
status `error` and the reason; the campaign goes on."""

from __future__ import annotations

import traceback
from dataclasses import dataclass
from typing import Any

from hil.campaign.cases import CaseError, case, flat
from hil.campaign.spec import Campaign
from hil.campaign.status import ERROR
from hil.errors import BadInputError, BenchError
from hil.icd.bus import parse_bus
from hil.running.runner import run_scenario
from hil.scenario.schema import Scenario
from hil.summary import KEYS, Shape


@dataclass(frozen=True)
class Plan:
    """What every case of a campaign needs, shipped to each worker once."""

    campaign: Campaign
    base: Scenario
    bus: str | None = None  # a bus mode (`virtual`, `processes`, INTERFACE:CHANNEL); default the base's


@dataclass(frozen=True)
class Outcome:
    row: dict[str, Any]
    log: bytes | None = None
    summary: dict[str, Any] | None = None  # kept beside the log, for its report


def summary_columns(summary: dict[str, Any]) -> dict[str, Any]:
    """A summary as table columns: number vectors as name[1]..., counts by reason as name.reason; the list of
    failures stays a list (and is joined into `reason`)."""
    columns: dict[str, Any] = {}
    for key, value in summary.items():
        if key in KEYS and KEYS[key].shape == Shape.RECORDS:
            continue  # a requirement's record: its verdict is a column of its own (requirement_verdicts.ID)
        if isinstance(value, dict):
            columns.update({f"{key}.{k}": v for k, v in sorted(value.items())})
        elif key == "failures":
            columns[key] = list(value)
        else:
            columns.update(flat(key, value))
    return columns


def case_row(k: int, scenario: Scenario | None, values: dict[str, Any]) -> dict[str, Any]:
    row: dict[str, Any] = {"case": k, "seed": scenario.sensors.seed if scenario else None}
    for name, value in values.items():
        row.update(flat(name, value))
    return row


def run_case(plan: Plan, k: int, fmu: bytes) -> Outcome:
    """Case k of the plan's campaign, flown with the plant `fmu` (the same bytes on every worker)."""
    scenario: Scenario | None = None
    values: dict[str, Any] = {}
    try:
        scenario, values = case(plan.campaign, plan.base, k)
        result = run_scenario(scenario, None, bus=parse_bus(plan.bus) if plan.bus else None, fmu=fmu,
                              log=plan.campaign.retain)
    except CaseError as error:
        return Outcome({**case_row(k, None, error.values), "status": ERROR, "reason": str(error)})
    except (BadInputError, BenchError) as error:
        return Outcome({**case_row(k, scenario, values), "status": ERROR, "reason": str(error)})
    except Exception as error:  # a bug of the bench: the case's verdict is an error with its story
        return Outcome({**case_row(k, scenario, values), "status": ERROR,
                        "reason": f"internal error: {type(error).__name__}: {error}",
                        "traceback": traceback.format_exc()})
    assert scenario is not None
    return Outcome(flown_row(k, scenario, values, result.summary), result.log,
                   result.summary if result.log is not None else None)


def flown_row(k: int, scenario: Scenario, values: dict[str, Any], summary: dict[str, Any]) -> dict[str, Any]:
    return {**case_row(k, scenario, values), **summary_columns(summary), "reason": "; ".join(summary["failures"])}
