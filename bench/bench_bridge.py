"""The plant side of one control cycle, plain rig against LS-BUS bridge, side by side in one run: the plain
FMU stepped with the Python codec packing its frames, against SpacecraftCAN.fmu taking a command through
Rx_Data, latching it, stepping and handing its frames out of Tx_Data; then the paper's case through the
whole bench both ways, alternated so that the machine's drift falls on both."""

import time

import numpy as np

from hil.icd import lsbus
from hil.icd.codec import Codec
from hil.icd.database import AUTOPILOT, RIG, WHEEL_CMD
from hil.plant.bridge import NetworkPlant
from hil.plant.build import build_fmu
from hil.plant.plant import Plant
from hil.running.runner import run_scenario
from hil.scenario.library import library, load_scenario

CYCLES = 3000


def plain_us_per_cycle() -> float:
    rig, volts = Codec(RIG), np.array([0.5, -0.2, 0.1])
    with Plant(build_fmu(), {"omega_init[1]": 0.01}) as plant:
        start = time.perf_counter()
        for k in range(CYCLES):
            s = plant.step(volts)
            rig.encode("GYRO_1", {"rate_x": s.gyro[0], "rate_y": s.gyro[1]}, clamp=True)
            rig.encode("GYRO_2", {"rate_z": s.gyro[2]}, clamp=True)
            rig.encode("TACH_1", {"speed_1": s.tach[0], "speed_2": s.tach[1]}, clamp=True)
            rig.encode("TACH_2", {"speed_3": s.tach[2]}, clamp=True)
            rig.encode("SYNC", {"cycle": k, "period_us": 100000})
            rig.encode("RIG_STATUS", {"state": 0, "missed_commands": 0, "rig_rejected": 0})
        return (time.perf_counter() - start) / CYCLES * 1e6


def bridge_us_per_cycle() -> float:
    flight = Codec(AUTOPILOT)
    commands = [lsbus.transmit(flight.encode(WHEEL_CMD, {"voltage_1": 0.5, "voltage_2": -0.2, "voltage_3": 0.1,
                                                          "sync_echo": k % 16})) for k in range(CYCLES)]
    with NetworkPlant(build_fmu(fmi=3, network=True), {"omega_init[1]": 0.01}) as plant:
        start = time.perf_counter()
        for command in commands:
            plant.outbox.clear()
            plant.deliver(command)
            plant.latch()
            plant.cycle(np.zeros(3))
        return (time.perf_counter() - start) / CYCLES * 1e6


def main() -> None:
    plain, bridge = plain_us_per_cycle(), bridge_us_per_cycle()
    print("| plant side of one cycle | us |\n| --- | --- |")
    print(f"| plain FMU, doStep + 6 frames packed by the Python codec | {plain:.1f} |")
    print(f"| network FMU, command in, latch, doStep, frames out (fmpy calls) | {bridge:.1f} |")
    print(f"| ratio bridge / plain | {bridge / plain:.2f} |\n")
    paper = load_scenario(library()["vadali_junkins_100deg"])
    walls: dict[str, list[float]] = {"fmu": [], "lsbus": []}
    for _ in range(2):
        for kind, fmu in (("fmu", build_fmu()), ("lsbus", build_fmu(fmi=3, network=True))):
            walls[kind].append(run_scenario(paper, None, fmu=fmu, log="none").summary["wall_time_s"])
    print("| the paper's case, whole bench | wall s (2 runs) |\n| --- | --- |")
    for kind, label in (("fmu", "plain rig"), ("lsbus", "LS-BUS bridge")):
        print(f"| {label} | {', '.join(f'{w:.2f}' for w in walls[kind])} |")
    print(f"| ratio bridge / plain (medians) | {np.median(walls['lsbus']) / np.median(walls['fmu']):.2f} |")


if __name__ == "__main__":
    main()
