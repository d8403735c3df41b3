"""A campaign's verdict from its rows: counts, the success rate with its 95 % Wilson score interval, the
percentiles of what a slew is judged on, and the campaign's own criteria (the success rate judged on its
lower bound; limits on percentiles of any summary key). Without criteria a campaign passes when every
case does."""

from __future__ import annotations

from typing import Any

import numpy as np

from hil.campaign.spec import Campaign
from hil.campaign.statistics import wilson
from hil.campaign.status import ERROR, FAIL, PASS
from hil.summary import CAMPAIGN


def finite(rows: list[dict[str, Any]], key: str) -> np.ndarray:
    values = [row.get(key) for row in rows if row.get("status") != ERROR]
    numbers = np.array([v for v in values if isinstance(v, int | float) and not isinstance(v, bool)], dtype=float)
    return numbers[np.isfinite(numbers)]


def spread(rows: list[dict[str, Any]], key: str) -> dict[str, float | int | None]:
    """p50, p90, p99 and max of a key over the cases that flew, and how many have no finite value."""
    values = finite(rows, key)
    flown = sum(row.get("status") != ERROR for row in rows)
    quantiles: dict[str, float | int | None] = {
        name: float(np.percentile(values, q)) if values.size else None
        for name, q in (("p50", 50), ("p90", 90), ("p99", 99), ("max", 100))}
    quantiles["missing"] = flown - int(values.size)
    return quantiles


def campaign_summary(campaign: Campaign, rows: list[dict[str, Any]], wall_s: float) -> dict[str, Any]:
    counts = {status: sum(row["status"] == status for row in rows) for status in (PASS, FAIL, ERROR)}
    low, high = wilson(counts[PASS], len(rows))
    summary: dict[str, Any] = {
        "campaign": campaign.name,
        "runs": campaign.runs,
        "finished": len(rows),
        "passed_cases": counts["pass"],
        "failed_cases": counts["fail"],
        "error_cases": counts[ERROR],
        "success_rate": counts["pass"] / len(rows) if rows else None,
        "success_rate_95": [low, high],
        "percentiles": {key: spread(rows, key) for key in CAMPAIGN},
        "requirement_rates": requirement_rates(rows),
        "criteria": campaign.criteria.model_dump(mode="json"),  # what the verdict below was judged on
        "wall_time_s": wall_s,
    }
    failures = _failures(campaign, rows, low)
    summary["failures"] = failures
    summary["passed"] = not failures
    summary["status"] = "pass" if not failures else "fail"
    return summary


VERDICT_COLUMN = "requirement_verdicts."  # a case's verdict on a requirement: requirement_verdicts.<id>


def requirement_rates(rows: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """By requirement id, over the cases that flew: how many met it, the share, its 95 % Wilson interval,
    and how many were never anchored or not measured (neither is a pass)."""
    ids = dict.fromkeys(key[len(VERDICT_COLUMN):] for row in rows for key in row if key.startswith(VERDICT_COLUMN))
    rates = {}
    for requirement in ids:
        said = [row.get(VERDICT_COLUMN + requirement) for row in rows if row.get("status") != ERROR]
        judged = [v for v in said if v is not None]
        met = sum(v == "pass" for v in judged)
        rates[requirement] = {"cases": len(judged), "met": met, "rate": met / len(judged) if judged else None,
                              "rate_95": list(wilson(met, len(judged))),
                              "never_anchored": sum(v == "never anchored" for v in judged),
                              "not_measured": sum(v == "not measured" for v in judged)}
    return rates


def _failures(campaign: Campaign, rows: list[dict[str, Any]], low: float) -> list[str]:
    criteria, failures = campaign.criteria, []
    if len(rows) < campaign.runs:
        failures.append(f"incomplete: {len(rows)} of {campaign.runs} cases finished")
    if criteria.min_success_rate is not None:
        if low < criteria.min_success_rate:
            failures.append(f"success rate: its 95 % lower bound {low:.4f} is below {criteria.min_success_rate}")
    elif not criteria.percentiles and not criteria.requirements:
        bad = [row for row in rows if row["status"] != "pass"]
        if bad:
            failures.append(f"{len(bad)} of {len(rows)} cases did not pass (first: case {bad[0]['case']}: "
                            f"{bad[0].get('reason') or bad[0]['status']})")
    rates = requirement_rates(rows)
    for requirement, least in criteria.requirements.items():
        rate = rates.get(requirement)
        if rate is None or not rate["cases"]:
            failures.append(f"requirement {requirement}: no case judged it")
        elif rate["rate_95"][0] < least:
            failures.append(f"requirement {requirement}: {rate['met']} of {rate['cases']} cases met it, the 95 % "
                            f"lower bound {rate['rate_95'][0]:.4f} below {least}")
    for limit in criteria.percentiles:
        values = finite(rows, limit.key)
        if not values.size:
            failures.append(f"{limit.key}: no case has a value")
            continue
        value = float(np.percentile(values, limit.percentile))
        if not value <= limit.max:
            failures.append(f"{limit.key}: p{limit.percentile:g} = {value:.4g} exceeds {limit.max:g}")
    return failures
