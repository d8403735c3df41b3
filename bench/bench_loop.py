"""The paper's scenario through the whole bench: real-time factor per bus mode, wall time against the
bare cost of the same work (FMU steps alone plus firmware steps alone) and against the cost of its
frames alone (encode, virtual bus, decode: what the two required libraries charge), `hil run` as a
whole process against its own loop (start-up, imports, plots), and real-time pacing at 100 Hz beside a
bare pacing loop measured in the same run. Each timed figure is the best of --repeat runs (the least
disturbed by this noisy machine), after one warm-up run."""

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from firmware_model.autopilot import Autopilot, Measurement
from hil.flight.config import autopilot_config
from hil.icd.bus import PROCESSES, VIRTUAL, BusChoice, close_bus, open_bus, virtual_config
from hil.icd.codec import Codec
from hil.log.reader import read_run
from hil.plant.build import build_fmu
from hil.plant.parameters import plant_parameters
from hil.plant.plant import Plant
from hil.running.runner import run_scenario
from hil.scenario.library import library, load_scenario

PAPER = library()["vadali_junkins_100deg"]


def bare_cost(scenario) -> tuple[float, float]:
    """The work the bench wraps, timed alone: FMU steps and firmware steps in a closed loop with no bus."""
    autopilot = Autopilot(autopilot_config(scenario))
    fmu_time = firmware_time = 0.0
    with Plant(build_fmu(), plant_parameters(scenario), step=scenario.period) as plant:
        sample = plant.sample()
        for k in range(scenario.cycles):
            start = time.perf_counter()
            command = autopilot.step(Measurement(k * scenario.period, sample.gyro, sample.tach, sample.st_beta))
            middle = time.perf_counter()
            sample = plant.step(command.voltages)
            fmu_time += time.perf_counter() - middle
            firmware_time += middle - start
    return fmu_time, firmware_time


def frames_alone(log_path: Path) -> float:
    """The frames of a recorded run and nothing else: each one encoded (E2E counter and CRC included),
    sent on a virtual bus to the other node, received and decoded there. No plant, no firmware, no MCAP.
    Returns seconds."""
    reader = Codec()
    frames = [(d.name, d.signals) for f in read_run(log_path).frames if (d := reader.decode(f))]
    config = virtual_config()
    sender, receiver = (open_bus(config) for _ in range(2))
    tx, rx = Codec(), Codec()
    start = time.perf_counter()
    for name, signals in frames:
        sender.send(tx.encode(name, signals))
        rx.decode(receiver.recv(timeout=0))
    elapsed = time.perf_counter() - start
    for bus in (sender, receiver):
        close_bus(bus)
    return elapsed


def whole_process(out: Path) -> tuple[float, float]:
    """`hil run` of the paper's scenario as a user starts it: (process wall time, its loop's wall time)."""
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "hil", "run", str(PAPER), "--out", str(out)], check=True,
                   capture_output=True)
    return time.perf_counter() - start, json.loads((out / "summary.json").read_text())["wall_time_s"]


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
    parser.add_argument("--repeat", type=int, default=5, help="timed runs per figure; the best is shown")
    args = parser.parse_args()
    scenario = load_scenario(PAPER)
    build_fmu()
    bare_cost(scenario)  # warm-up
    fmu_time, firmware_time = min((bare_cost(scenario) for _ in range(args.repeat)), key=sum)
    bare = fmu_time + firmware_time
    print(f"bare cost of {scenario.duration:.0f} s at {scenario.autopilot.rate_hz:.0f} Hz: FMU {fmu_time:.3f} s + "
          f"firmware {firmware_time:.3f} s = {bare:.3f} s ({scenario.duration / bare:.0f}x real time)")
    with tempfile.TemporaryDirectory() as tmp:
        for mode in (VIRTUAL, PROCESSES):
            run_scenario(scenario, Path(tmp) / "warm-up", bus=BusChoice(mode))
            summary = min((run_scenario(scenario, Path(tmp) / mode, bus=BusChoice(mode)).summary
                           for _ in range(args.repeat)), key=lambda s: s["wall_time_s"])
            wall = summary["wall_time_s"]
            print(f"{mode:9s}: wall {wall:.3f} s, {summary['real_time_factor']:6.1f}x real time, "
                  f"{wall / bare:5.1f}x the bare cost, {summary['frames_logged']} frames recorded")
        frames = min(frames_alone(Path(tmp) / VIRTUAL / "run.mcap") for _ in range(args.repeat))
        print(f"the same {summary['frames_logged']} frames alone (encode, virtual bus to the other node, decode): "
              f"{frames:.3f} s; with the bare cost {bare + frames:.3f} s = {(bare + frames) / bare:.1f}x the bare cost")
        process, loop = min((whole_process(Path(tmp) / f"cli{k}") for k in range(args.repeat)),
                            key=lambda pair: pair[0] - pair[1])
        print(f"`hil run` as a whole process: {process:.3f} s, of which its loop {loop:.3f} s: "
              f"{process - loop:.3f} s beyond the loop (start-up, imports, FMU check, report and plots)")
        fast = scenario.with_values({"duration": args.realtime_seconds, "autopilot.rate_hz": 100.0,
                                     "bus.pacing": "realtime"})
        summary = run_scenario(fast, Path(tmp) / "realtime").summary
        busy = 0.3 * fast.period  # about what one bench cycle costs at 100 Hz
        b50, b99, bworst, bmisses = machine_jitter(args.realtime_seconds, fast.period, busy)
        p50, p99, worst = summary["cycle_jitter_ms_p50_p99_max"]
        l50, l99, lmax = summary["command_latency_ms_p50_p99_max"]
        print(f"real time, 100 Hz, {args.realtime_seconds:.0f} s: cycle jitter p50 {p50:.3f} ms, p99 {p99:.3f} ms, "
              f"max {worst:.3f} ms; deadline misses {summary['deadline_misses']}; command latency p50 {l50:.3f} ms, "
              f"p99 {l99:.3f} ms, max {lmax:.3f} ms")
        print(f"machine floor (pacing loop alone, 3 ms of work per 10 ms): jitter p50 {b50:.3f} ms, p99 {b99:.3f} ms, "
              f"max {bworst:.3f} ms; deadline misses {bmisses}; bench p99 / floor p99 = {p99 / b99:.1f}")


if __name__ == "__main__":
    main()
