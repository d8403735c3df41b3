"""Microseconds per autopilot control step (the flight-computer budget is 100 us), per guidance mode.
The inputs are the sensor samples of a closed-loop run of the paper's scenario on the FMU, recorded
first, so the firmware is timed alone on realistic data."""

import dataclasses
import time

from firmware_model.autopilot import Autopilot, AutopilotConfig, Guidance, Measurement
from hil.flight.config import autopilot_config
from hil.plant.build import build_fmu
from hil.plant.parameters import plant_parameters
from hil.plant.plant import Plant
from hil.scenario import library, load_scenario

REPEATS = 5  # the machine is shared: the best run is the firmware's cost, the median what noise adds
PAPER = load_scenario(library()["vadali_junkins_100deg"])


def closed_loop_measurements(config: AutopilotConfig) -> list[Measurement]:
    autopilot, measurements = Autopilot(config), []
    with Plant(build_fmu(), plant_parameters(PAPER), step=config.period) as plant:
        sample = plant.sample()
        for k in range(round(PAPER.duration / config.period)):
            measurements.append(Measurement(k * config.period, sample.gyro, sample.tach, sample.st_beta))
            sample = plant.step(autopilot.step(measurements[-1]).voltages)
    return measurements


def us_per_step(config: AutopilotConfig, measurements: list[Measurement]) -> float:
    autopilot = Autopilot(config)
    autopilot.step(measurements[0])  # acquisition and planning, once per manoeuvre
    start = time.perf_counter()
    for measurement in measurements[1:]:
        autopilot.step(measurement)
    return (time.perf_counter() - start) / (len(measurements) - 1) * 1e6


def main() -> None:
    base = autopilot_config(PAPER)
    for label, config in [
        ("discrete re-planning", dataclasses.replace(base, guidance=Guidance.DISCRETE)),
        ("open-loop command generator", dataclasses.replace(base, guidance=Guidance.OPEN_LOOP)),
        ("open loop + regulator", dataclasses.replace(base, guidance=Guidance.OPEN_LOOP, regulator=True)),
    ]:
        measurements = closed_loop_measurements(config)
        runs = sorted(us_per_step(config, measurements) for _ in range(REPEATS))
        print(f"{label:30s} {runs[0]:7.1f} us per control step (best of {REPEATS}; median {runs[REPEATS // 2]:.1f})")


if __name__ == "__main__":
    main()
