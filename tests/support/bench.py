"""What the tests share beside their fixtures: where things are, the library, the `hil` command as a user
runs it, a scenario cut short, frame counts derived from the ICD (never typed in), the paper's initial
state as the FMU's parameters, and a belief for the mode machine's tests."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

from firmware_model.mekf import SensorBelief
from hil.icd.database import AUTOPILOT, RIG, frames_per_cycle
from hil.scenario.library import library
from hil.scenario.schema import Scenario
from tests.support.reference_plant import PAPER_BETA, PAPER_OMEGA

ROOT = Path(__file__).parents[2]
LIBRARY = library()
PAPER_FILE = LIBRARY["vadali_junkins_100deg"]

# A belief that takes each fix as the attitude (a gyro believed far worse than the star tracker, no
# gate): for the mode machine's tests, whose sensor streams are chosen to drive it, not physical.
FIX_TAKEN_AS_TRUE = SensorBelief(gyro_noise_density=1.0, gyro_bias_random_walk=1e-9, st_noise=1e-9, bias_sigma=1e-9,
                                 gate=math.inf)


def short(scenario: Scenario, seconds: float, **values: object) -> Scenario:
    """The first `seconds` of a scenario, with fields set by dotted name (`faults__frame_loss` style keys)."""
    return scenario.with_values({"duration": seconds, **{k.replace("__", "."): v for k, v in values.items()}})


def hil(*args: str, cwd: Path | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    """The `hil` command as a user runs it."""
    return subprocess.run([sys.executable, "-m", "hil", *map(str, args)], capture_output=True, text=True, cwd=cwd,
                          timeout=timeout)


def rig_frames(cycles: int, fixes: int | None = None) -> int:
    """Frames the rig sends in `cycles` cycles of which `fixes` (default all) had a star-tracker fix."""
    fixes = cycles if fixes is None else fixes
    return fixes * frames_per_cycle(RIG, True) + (cycles - fixes) * frames_per_cycle(RIG, False)


def autopilot_frames(cycles: int) -> int:
    return cycles * frames_per_cycle(AUTOPILOT, True)


def paper_initial_state() -> dict[str, float]:
    names = ["beta0_init", "beta_init[1]", "beta_init[2]", "beta_init[3]"]
    state = dict(zip(names, PAPER_BETA))
    state.update({f"omega_init[{i + 1}]": w for i, w in enumerate(PAPER_OMEGA)})
    return state
