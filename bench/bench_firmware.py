"""Microseconds per autopilot control step (the flight-computer budget is 100 us), per guidance mode."""

import dataclasses
import time
from pathlib import Path

import numpy as np

from firmware_model.autopilot import Autopilot, AutopilotConfig, Guidance, Measurement
from hil.autopilot_node import autopilot_config
from hil.scenario import initial_quaternion, load_scenario

PAPER = load_scenario(Path(__file__).parents[1] / "scenarios" / "vadali_junkins_100deg.toml")
PAPER_BETA, PAPER_OMEGA = initial_quaternion(PAPER.initial), np.array(PAPER.initial.omega)

STEPS = 5000


def us_per_step(config: AutopilotConfig) -> float:
    autopilot = Autopilot(config)
    autopilot.step(Measurement(0.0, PAPER_OMEGA, np.zeros(3), PAPER_BETA))  # acquisition and planning
    start = time.perf_counter()
    for k in range(1, STEPS + 1):
        autopilot.step(Measurement(k * 0.01, PAPER_OMEGA, np.zeros(3), PAPER_BETA))
    return (time.perf_counter() - start) / STEPS * 1e6


def main() -> None:
    base = autopilot_config(PAPER)
    for label, config in [
        ("discrete re-planning", dataclasses.replace(base, guidance=Guidance.DISCRETE)),
        ("open-loop command generator", dataclasses.replace(base, guidance=Guidance.OPEN_LOOP)),
        ("open loop + regulator", dataclasses.replace(base, guidance=Guidance.OPEN_LOOP, regulator=True)),
    ]:
        print(f"{label:30s} {us_per_step(config):7.1f} us per control step")


if __name__ == "__main__":
    main()
