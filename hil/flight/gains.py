"""The regulator gains the flight software is loaded with, computed on the ground as flight gains are: once
for each control period and bandwidth (firmware_model.regulator: scipy's discrete Riccati solution), then
kept in the bench's cache (HIL_CACHE_DIR, beside the built FMUs) to the bit. A run whose gains were
computed before starts without scipy.linalg, whose import is 0.2 s of `hil run`'s start (half of it the
numpy.f2py that scipy's array-API layer imports). The key holds scipy's and numpy's versions: another
version computes its own."""

from __future__ import annotations

import functools
import json
import os
from collections.abc import Iterable
from importlib.metadata import version
from pathlib import Path

import numpy as np

from firmware_model.regulator import regulator_gain
from hil.cache import cache_dir

CACHE_FILE = "regulator_gains.json"


@functools.cache
def _versions() -> str:
    return f"scipy {version('scipy')} numpy {np.__version__}"


def _key(period: float, bandwidth: float) -> str:
    return f"period {period!r} bandwidth {bandwidth!r} {_versions()}"


def _read(path: Path) -> dict[str, list[str]]:
    """The kept gains, or none if the file is missing or not one this module wrote."""
    try:
        kept = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return kept if isinstance(kept, dict) else {}


def _gain(hexes: object) -> np.ndarray | None:
    """A kept gain: two floats as float.hex writes them, or None."""
    try:
        gain = np.array([[float.fromhex(h) for h in hexes]])  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        return None
    return gain if gain.shape == (1, 2) else None


def ground_gains(period: float, bandwidths: Iterable[float]) -> dict[float, np.ndarray]:
    """The gain (1 x 2) for each bandwidth at `period`, as firmware_model.regulator computes it: read from
    the cache, or computed and added to it."""
    path = cache_dir() / CACHE_FILE
    kept = _read(path)
    gains, computed = {}, False
    for bandwidth in bandwidths:
        gain = _gain(kept.get(_key(period, bandwidth)))
        if gain is None:
            gain, computed = regulator_gain(period, bandwidth), True
            kept[_key(period, bandwidth)] = [float(k).hex() for k in gain[0]]
        gains[bandwidth] = gain
    if computed:
        path.parent.mkdir(parents=True, exist_ok=True)
        scratch = path.with_name(f"{CACHE_FILE}.{os.getpid()}")
        scratch.write_text(json.dumps(kept, indent=1, sort_keys=True))
        os.replace(scratch, path)  # whole or not at all, whoever else writes it at the same time
    return gains
