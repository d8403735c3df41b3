"""The paper's scenario through the whole bench: real-time factor per bus mode, wall time against the
bare cost of the same work (FMU steps alone plus firmware steps alone), and real-time pacing at 100 Hz.
All figures come from one run of this script, side by side."""

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

import numpy as np

from firmware_model.autopilot import Autopilot, Measurement
from hil.autopilot_node import autopilot_config
from hil.fmu_build import build_fmu
from hil.plant import Plant
from hil.runner import plant_parameters, run_scenario
from hil.scenario import load_scenario

PAPER = Path(__file__).parents[1] / "scenarios" / "vadali_junkins_100deg.toml"


def bare_cost(scenario) -> tuple[float, float]:
    """The work the bench wraps, timed alone: FMU steps and firmware steps in a closed loop with no bus."""
    autopilot = Autopilot(autopilot_config(scenario))
    fmu_time = firmware_time = 0.0
    with Plant(build_fmu(), plant_parameters(scenario), step=scenario.period) as plant:
        sample = plant.sample()
        for k in range(round(scenario.duration / scenario.period)):
            start = time.perf_counter()
            command = autopilot.step(Measurement(k * scenario.period, sample.gyro, sample.tach, sample.st_beta))
            middle = time.perf_counter()
            sample = plant.step(command.voltages)
            fmu_time += time.perf_counter() - middle
            firmware_time += middle - start
    return fmu_time, firmware_time


def machine_jitter(seconds: float, period: float, busy: float) -> tuple[float, float, float, int]:
    """The same pacing with no bench at all: sleep to each deadline, then spin for `busy` seconds. What
    this shows is the machine's own scheduling noise, the floor under the bench's figures."""
    late = []
    start = time.perf_counter()
    for k in range(round(seconds / period)):
        due = start + k * period
        pause = due - time.perf_counter()
        if pause > 0:
            time.sleep(pause)
        late.append(time.perf_counter() - due)
        while time.perf_counter() - due < busy:
            pass
    late_ms = np.array(late) * 1e3
    p50, p99, worst = np.percentile(late_ms, [50, 99, 100])
    return p50, p99, worst, int(np.sum(late_ms > 0.5 * period * 1e3))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--realtime-seconds", type=float, default=100.0, help="length of the 100 Hz real-time run")
    args = parser.parse_args()
    scenario = load_scenario(PAPER)
    build_fmu()
    fmu_time, firmware_time = bare_cost(scenario)
    bare = fmu_time + firmware_time
    print(f"bare cost of {scenario.duration:.0f} s at {scenario.autopilot.rate_hz:.0f} Hz: FMU {fmu_time:.3f} s + "
          f"firmware {firmware_time:.3f} s = {bare:.3f} s ({scenario.duration / bare:.0f}x real time)")
    with tempfile.TemporaryDirectory() as tmp:
        for mode in ("virtual", "processes"):
            summary = run_scenario(scenario, Path(tmp) / mode, bus_mode=mode).summary
            wall = summary["wall_time_s"]
            print(f"{mode:9s}: wall {wall:.3f} s, {summary['real_time_factor']:6.1f}x real time, "
                  f"{wall / bare:5.1f}x the bare cost, {summary['frames_logged']} frames recorded")
        fast = dataclasses.replace(scenario, duration=args.realtime_seconds,
                                   autopilot=dataclasses.replace(scenario.autopilot, rate_hz=100.0),
                                   bus=dataclasses.replace(scenario.bus, pacing="realtime"))
        summary = run_scenario(fast, Path(tmp) / "realtime").summary
        busy = 0.3 * fast.period  # about what one bench cycle costs at 100 Hz
        b50, b99, bworst, bmisses = machine_jitter(args.realtime_seconds, fast.period, busy)
        p50, p99, worst = summary["cycle_jitter_ms_p50_p99_max"]
        l50, l99, lmax = summary["command_latency_ms_p50_p99_max"]
        print(f"real time, 100 Hz, {args.realtime_seconds:.0f} s: cycle jitter p50 {p50:.3f} ms, p99 {p99:.3f} ms, "
              f"max {worst:.3f} ms; deadline misses {summary['deadline_misses']}; command latency p50 {l50:.3f} ms, "
              f"p99 {l99:.3f} ms, max {lmax:.3f} ms; terminal error {summary['terminal_attitude_error_rad']:.2e} rad")
        print(f"machine floor (pacing loop alone, 3 ms of work per 10 ms): jitter p50 {b50:.3f} ms, p99 {b99:.3f} ms, "
              f"max {bworst:.3f} ms; deadline misses {bmisses}")


if __name__ == "__main__":
    main()
