"""Microseconds per autopilot step (the flight-computer budget for a control step is 100 us). First per
guidance mode on the paper's scenario: the sensor samples of a closed-loop run on the FMU, recorded
first, so the firmware is timed alone on realistic data. Then over cases of the envelope campaign, flown
closed loop on the FMU with each step timed: control steps, and the rarer steps that plan (acquisition,
the end of a detumble, a re-plan), apart."""

import argparse
import dataclasses
import time

import numpy as np

from firmware_model.autopilot import Autopilot, AutopilotConfig, Guidance, Measurement
from hil.campaign.cases import case
from hil.campaign.loading import load_campaign
from hil.flight.config import autopilot_config
from hil.plant.build import build_fmu
from hil.plant.parameters import plant_parameters
from hil.plant.plant import Plant
from hil.scenario.library import library, load_scenario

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


def counting(plan, calls: list[int]):
    """The planner's planning(), counting the plans started in calls[0]."""
    def counted(*args, **kwargs):
        calls[0] += 1
        return plan(*args, **kwargs)
    return counted


def envelope_steps(cases: int) -> tuple[list[float], list[float]]:
    """Seconds per control step and per step that starts a plan (its first slice; the rest of the plan's
    work goes with the later steps, a bounded slice each) over the first `cases` cases of the envelope."""
    campaign, base, _ = load_campaign("envelope")
    control, planning = [], []
    for k in range(cases):
        scenario = case(campaign, base, k)[0]
        autopilot, plans = Autopilot(autopilot_config(scenario)), [0]
        autopilot.planner.planning = counting(autopilot.planner.planning, plans)  # type: ignore[method-assign]
        with Plant(build_fmu(), plant_parameters(scenario), step=scenario.period) as plant:
            sample = plant.sample()
            for j in range(scenario.cycles):
                before, start = plans[0], time.perf_counter()
                command = autopilot.step(Measurement(j * scenario.period, sample.gyro, sample.tach, sample.st_beta))
                (planning if plans[0] > before else control).append(time.perf_counter() - start)
                sample = plant.step(command.voltages)
                if autopilot.mode.name == "HOLD":
                    break
    return control, planning


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--cases", type=int, default=20, help="envelope cases to fly (default 20)")
    args = parser.parse_args()
    base = autopilot_config(PAPER)
    for label, config in [
        ("discrete re-planning", dataclasses.replace(base, guidance=Guidance.DISCRETE)),
        ("open-loop command generator", dataclasses.replace(base, guidance=Guidance.OPEN_LOOP)),
        ("open loop + regulator", dataclasses.replace(base, guidance=Guidance.OPEN_LOOP, regulator=True)),
    ]:
        measurements = closed_loop_measurements(config)
        runs = sorted(us_per_step(config, measurements) for _ in range(REPEATS))
        print(f"{label:30s} {runs[0]:7.1f} us per control step (best of {REPEATS}; median {runs[REPEATS // 2]:.1f})")
    control, planning = (np.array(t) * 1e6 for t in envelope_steps(args.cases))
    print(f"envelope, {args.cases} cases to HOLD: {control.size} control steps: median {np.median(control):.1f} us, "
          f"p99 {np.percentile(control, 99):.1f} us, max {control.max():.0f} us")
    print(f"  {planning.size} planning steps: median {np.median(planning) / 1e3:.1f} ms, "
          f"max {planning.max() / 1e3:.1f} ms")


if __name__ == "__main__":
    main()
