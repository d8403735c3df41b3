"""The star tracker's time tag (ATTITUDE_TAG): a fix's exposure on SYNC's timeline, on which cycle k's
sensor frames are sampled at k * period."""

from __future__ import annotations

import math

TAG = "ATTITUDE_TAG"
QUANTUM = 1e-6  # s, of exposure_offset


def time_tag(exposure: float, period: float) -> dict[str, float]:
    """ATTITUDE_TAG's signals for an exposure at `exposure` s: the cycle at or before it, and the time after."""
    cycle = math.floor((exposure + QUANTUM / 2) / period)
    return {"exposure_cycle": cycle, "exposure_offset": max(0.0, exposure - cycle * period)}


def exposure_time(signals: dict[str, float], period: float) -> float:
    """The exposure ATTITUDE_TAG's signals give, s on the cycles' timeline."""
    return signals["exposure_cycle"] * period + signals["exposure_offset"]
