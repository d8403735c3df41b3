"""Digging into a finished campaign by parameter: any two columns of results.parquet against each other
(a dispersed parameter or a summary key, with their units), coloured by a third; and the worst cases by
a key, each with the command that flies it again."""

from __future__ import annotations

import difflib
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from hil.campaign.results import SUMMARY, TABLE, read_table
from hil.errors import BadInputError
from hil.reporting.plots import figure, save
from hil.scenario.schema import field_unit
from hil.summary import unit_of


def load_rows(directory: Path) -> list[dict[str, Any]]:
    if not (directory / TABLE).exists():
        raise BadInputError(f"{directory}: no {TABLE} here: give a campaign's output directory")
    return read_table(directory)


def numeric_columns(rows: list[dict[str, Any]]) -> list[str]:
    """The columns with a number in some row (booleans and text left out), in the table's order."""
    seen: dict[str, None] = {}
    for row in rows:
        for key, value in row.items():
            if isinstance(value, int | float) and not isinstance(value, bool):
                seen.setdefault(key, None)
    return list(seen)


def checked(column: str, rows: list[dict[str, Any]], what: str) -> str:
    """The column if the table has numbers in it; else BadInputError with the names closest to it."""
    valid = numeric_columns(rows)
    if column not in valid:
        close = difflib.get_close_matches(column, valid, n=4, cutoff=0.5)
        hint = f"did you mean {' or '.join(close)}?" if close else f"e.g. {', '.join(valid[:4])}"
        raise BadInputError(f"{what} {column!r}: not a numeric column of the campaign's table ({hint}; "
                            f"{len(valid)} numeric columns in {TABLE})")
    return column


def campaign_name(directory: Path) -> str:
    """The campaign's name as its summary gives it (the directory's, if there is no summary)."""
    try:
        return str(json.loads((directory / SUMMARY).read_text())["campaign"])
    except (OSError, ValueError, KeyError, TypeError):
        return directory.name


def unit(column: str) -> str:
    return field_unit(column) or unit_of(column) or "?"


def values(rows: list[dict[str, Any]], column: str) -> np.ndarray:
    return np.array([float(row[column]) if isinstance(row.get(column), int | float) else math.nan for row in rows])


def worst(rows: list[dict[str, Any]], key: str, n: int) -> list[dict[str, Any]]:
    """The n rows with the largest value of `key` (rows without it left out), largest first."""
    ranked = [row for row in rows if isinstance(row.get(key), int | float) and math.isfinite(row[key])]
    return sorted(ranked, key=lambda row: row[key], reverse=True)[:n]


def write_scatter(rows: list[dict[str, Any]], x: str, y: str, color: str | None, title: str, path: Path) -> Path:
    """Y against X, one point a case (failed cases ringed red), coloured by `color` with its scale."""
    fig = figure(7, 5)
    ax = fig.add_subplot()
    xs, ys = values(rows, x), values(rows, y)
    if color is not None:
        points = ax.scatter(xs, ys, c=values(rows, color), s=12, cmap="viridis")
        fig.colorbar(points, ax=ax, label=f"{color} ({unit(color)})")
    else:
        ax.scatter(xs, ys, s=12)
    failed = np.array([row.get("status") not in ("pass", None) for row in rows])
    if failed.any():
        ax.scatter(xs[failed], ys[failed], s=40, facecolors="none", edgecolors="C3", label="not passed")
        ax.legend(fontsize=8)
    ax.set_xlabel(f"{x} ({unit(x)})")
    ax.set_ylabel(f"{y} ({unit(y)})")
    ax.grid(alpha=0.3)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return save(fig, path)
