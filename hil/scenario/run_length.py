"""The run-length limit (HIL_MAX_CYCLES): how many control cycles one run may take."""

from __future__ import annotations

import os

from hil.errors import BadInputError
from hil.scenario.messages import ScenarioError
from hil.scenario.schema import Scenario

MAX_CYCLES = "HIL_MAX_CYCLES"  # environment variable: the run-length limit
DEFAULT_MAX_CYCLES = 200_000


def max_cycles() -> int:
    text = os.environ.get(MAX_CYCLES, "")
    try:
        limit = int(text) if text else DEFAULT_MAX_CYCLES
    except ValueError:
        limit = 0
    if limit < 1:
        raise BadInputError(f"{MAX_CYCLES}={text!r}: must be a whole number of cycles, at least 1 (unset: "
                            f"{DEFAULT_MAX_CYCLES})")
    return limit


def check_run_length(s: Scenario, source: str) -> None:
    """Refuse a run longer than the run-length limit (HIL_MAX_CYCLES, default 200 000 cycles)."""
    limit = max_cycles()
    if round(s.duration / s.period) > limit:
        raise ScenarioError(f"{source}: duration {s.duration:g} s at {1 / s.period:g} Hz is "
                            f"{round(s.duration / s.period)} cycles, more than the run-length limit of {limit} "
                            f"(set {MAX_CYCLES} to allow more)")
