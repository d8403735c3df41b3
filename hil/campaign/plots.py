"""A campaign's pictures: histograms of what a slew is judged on (log-scale bins where the values span
decades), and each dispersed parameter against the terminal attitude error with the failures marked."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from hil import quaternion
from hil.campaign.spec import Campaign
from hil.campaign.status import ERROR
from hil.reporting.plots import figure, save
from hil.scenario.schema import Scenario, field_unit
from hil.summary import PLOTTED, label

HISTOGRAMS = "histograms.png"
DISPERSIONS = "dispersions.png"


def write_campaign_plots(campaign: Campaign, base: Scenario, rows: list[dict[str, Any]], out_dir: Path) -> list[Path]:
    flown = [row for row in rows if row["status"] != ERROR]
    if not flown:
        return []
    return [_histograms(campaign, flown, out_dir), *([_dispersions(campaign, base, flown, out_dir)]
                                                     if campaign.dispersion else [])]


def _bins(values: np.ndarray) -> tuple[np.ndarray | int, bool]:
    positive = values[values > 0]
    if positive.size == values.size and positive.size and positive.max() > 100 * positive.min():
        return np.logspace(math.log10(positive.min()), math.log10(positive.max() * 1.0001), 40), True
    return 40, False


def _histograms(campaign: Campaign, rows: list[dict[str, Any]], out_dir: Path) -> Path:
    from matplotlib.ticker import MaxNLocator

    fig = figure(10, 7)
    for ax, key in zip(fig.subplots(2, 2).flat, PLOTTED):
        values = np.array([_number(row.get(key)) for row in rows])
        passed = np.array([row["status"] == "pass" for row in rows])
        shown = np.isfinite(values)
        if shown.any():
            bins, log = _bins(values[shown])
            ax.hist([values[shown & passed], values[shown & ~passed]], bins=bins, stacked=True,
                    color=("C0", "C3"), label=("pass", "fail"))
            if log:
                ax.set_xscale("log")
            ax.legend()
        missing = int((~shown).sum())
        ax.set_xlabel(label(key) + (f"; {missing} without a value" if missing else ""))
        ax.set_ylabel("cases")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))  # counts of cases are whole
        ax.grid(alpha=0.3)
    fig.suptitle(f"Campaign {campaign.name}: {len(rows)} cases flown", fontsize=10)
    fig.tight_layout()
    return save(fig, out_dir / HISTOGRAMS)


def _number(value: Any) -> float:
    return float(value) if isinstance(value, int | float) and not isinstance(value, bool) else math.nan


def dispersed_scalar(field: str, row: dict[str, Any], base: Scenario) -> tuple[str, Any]:
    """One number per case for a dispersed field, and its label: the value itself; for the attitude its
    angle to the target; for the inertia its mean principal moment; for other vectors their magnitude."""
    unit = field_unit(field)
    shown = f" ({unit})" if unit and unit != "1" else ""
    if field in row:
        return field + shown, row[field]
    components = np.array([_number(v) for k, v in row.items() if k.startswith(field + "[")])
    if field == "initial.quaternion":
        angle = float(quaternion.angle_to(quaternion.normalized(components), base.target))
        return "initial angle to the target (deg)", math.degrees(angle)
    if field in ("spacecraft.I0", "autopilot.I0"):
        return f"tr({field}) / 3 (kg m²)", float(components.reshape(3, 3).trace() / 3)
    return f"|{field}|{shown}", float(np.linalg.norm(components))


def _dispersions(campaign: Campaign, base: Scenario, rows: list[dict[str, Any]], out_dir: Path) -> Path:
    fields = list(dict.fromkeys(d.field for d in campaign.dispersion))
    columns = min(3, len(fields))
    fig = figure(4 * columns, 3.2 * math.ceil(len(fields) / columns))
    axes = list(np.atleast_1d(fig.subplots(math.ceil(len(fields) / columns), columns)).flat)
    error = np.array([_number(row.get("terminal_attitude_error_rad")) for row in rows])
    failed = np.array([row["status"] != "pass" for row in rows])
    for ax, field in zip(axes, fields):
        pairs = [dispersed_scalar(field, row, base) for row in rows]
        dispersed, values = pairs[0][0], [value for _, value in pairs]
        if any(isinstance(v, str) for v in values):  # a choice of names: one column of dots per name
            names = sorted({str(v) for v in values})
            x = np.array([names.index(str(v)) for v in values], dtype=float)
            ax.set_xticks(range(len(names)), names)
        else:
            x = np.array([_number(v) for v in values])
        ax.semilogy(x[~failed], np.maximum(error[~failed], 1e-16), ".", color="C0", markersize=3, label="pass")
        ax.semilogy(x[failed], np.maximum(error[failed], 1e-16), "x", color="C3", markersize=5, label="fail")
        ax.set_xlabel(dispersed)
        ax.set_ylabel(label("terminal_attitude_error_rad"))
        ax.grid(alpha=0.3)
    for ax in axes[len(fields):]:  # the panels left over
        ax.set_visible(False)
    fig.suptitle(f"Campaign {campaign.name}: each dispersion against the terminal error", fontsize=10)
    fig.tight_layout()
    return save(fig, out_dir / DISPERSIONS)
