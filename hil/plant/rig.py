"""The rig: steps the plant FMU at the control period, sends sensor frames, applies wheel commands."""

from __future__ import annotations

import collections
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import can
import numpy as np

from hil.icd.codec import Codec
from hil.plant.faults import FaultInjector
from hil.plant.plant import Plant, PlantSample

RUNNING, WATCHDOG = 0, 1


@dataclass
class RigReport:
    cycles: int = 0
    frames_sent: int = 0
    watchdog_trips: int = 0
    events: list[str] = field(default_factory=list)
    latencies: list[float] = field(default_factory=list)  # s, SYNC sent to its command received
    jitter: list[float] = field(default_factory=list)  # s, cycle start minus its deadline (real time)
    deadline_misses: int = 0
    autopilot_status: dict[str, float] = field(default_factory=dict)
    first_x2: dict[str, float] = field(default_factory=dict)  # the firmware's gamma_dot(0), from its telemetry
    frames_received: int = 0
    sensor_saturated_cycles: int = 0  # cycles with a gyro or tachometer reading beyond the ICD's range


class Rig:
    def __init__(self, bus: can.BusABC, plant: Plant, period: float, lockstep: bool = True,
                 command_timeout: float = 2.0, watchdog_cycles: int = 3,
                 external_torque: np.ndarray | None = None, faults: FaultInjector | None = None,
                 command_delay_cycles: int = 0,
                 on_cycle: Callable[[PlantSample, np.ndarray, np.ndarray], None] | None = None,
                 pump: Callable[[], None] | None = None) -> None:
        self.bus, self.plant, self.period = bus, plant, period
        self.lockstep, self.command_timeout, self.watchdog_cycles = lockstep, command_timeout, watchdog_cycles
        self.external_torque = np.zeros(3) if external_torque is None else np.asarray(external_torque, float)
        self.faults = faults
        self.on_cycle = on_cycle
        self.pump = pump  # cooperative scheduling: lets the other in-process nodes run after each burst
        self.codec = Codec()
        self._own_ids = self.codec.sent_by("RIG")
        self.report = RigReport()
        self.voltages = np.zeros(3)
        self._delay = command_delay_cycles
        self._in_transit = collections.deque([np.zeros(3)] * command_delay_cycles)  # received, not yet applied
        self._missed = 0
        self._state = RUNNING
        self._period_us = round(period * 1e6)
        self._sample = plant.sample()

    def _send(self, name: str, signals: dict[str, float], clamp: bool = False) -> None:
        message = self.codec.encode(name, signals, clamp=clamp)
        if self.faults and self.faults.drop(name):
            return
        self.bus.send(message)
        self.report.frames_sent += 1

    def _send_sensors(self, cycle: int, s: PlantSample) -> None:
        """Sensor frames; a reading beyond the ICD's range goes out at the limit, as a sensor saturates."""
        clamped_before = self.codec.clamped.total()
        self._send("GYRO_1", {"rate_x": s.gyro[0], "rate_y": s.gyro[1]}, clamp=True)
        self._send("GYRO_2", {"rate_z": s.gyro[2]}, clamp=True)
        self._send("TACH_1", {"speed_1": s.tach[0], "speed_2": s.tach[1]}, clamp=True)
        self._send("TACH_2", {"speed_3": s.tach[2]}, clamp=True)
        if s.st_valid:
            self._send("ATTITUDE_1", {"q0": s.st_beta[0], "q1": s.st_beta[1]})
            self._send("ATTITUDE_2", {"q2": s.st_beta[2], "q3": s.st_beta[3]})
        if self.codec.clamped.total() > clamped_before:
            if not self.report.sensor_saturated_cycles:
                self.report.events.append(f"t={s.time:.3f} s sensor reading beyond the ICD range, sent at the "
                                          f"limit: {', '.join(sorted(self.codec.clamped))}")
            self.report.sensor_saturated_cycles += 1
        if self.faults:
            for message in self.faults.bad_frames(cycle, self.codec):
                self.bus.send(message)
                self.report.frames_sent += 1
        self._send("SYNC", {"cycle": cycle, "period_us": self._period_us})

    def _await_command(self, cycle: int, sync_time: float, deadline: float | None) -> np.ndarray | None:
        """The command answering this cycle's SYNC. Lock-step waits for it (up to the timeout; not at all
        while the watchdog holds the wheels at zero); real time takes what arrives before `deadline`."""
        if deadline is not None:
            end = deadline
        else:
            end = time.perf_counter() + (self.command_timeout if self._state == RUNNING else 0.0)
        command = None
        while True:
            message = self.bus.recv(timeout=max(0.0, end - time.perf_counter()))
            if message is None:
                return command
            if message.arbitration_id in self._own_ids:
                continue  # our own frame, echoed by an interface that loops sent frames back (udp_multicast)
            self.report.frames_received += 1
            decoded = self.codec.decode(message)
            if decoded is None:
                continue
            if decoded.name == "AP_STATUS":
                self.report.autopilot_status = decoded.signals
            elif decoded.name.startswith("AP_TLM_STATE"):
                for key, value in decoded.signals.items():
                    if key.startswith("x2_"):
                        self.report.first_x2.setdefault(key, value)
            elif decoded.name == "WHEEL_CMD":
                command = np.array([decoded.signals[f"voltage_{i}"] for i in (1, 2, 3)])
                if int(decoded.signals["sync_echo"]) == cycle % 16:
                    self.report.latencies.append(time.perf_counter() - sync_time)
                    if deadline is None:
                        return command

    def cycle(self, cycle: int, deadline: float | None = None) -> PlantSample:
        """One control period; `deadline` (real time) is when the plant must step on."""
        sample = self._sample
        sync_time = time.perf_counter()
        self._send_sensors(cycle, sample)
        if self.pump:
            self.pump()
        command = self._await_command(cycle, sync_time, deadline)
        if self._delay:  # a delay line: what arrived (or failed to) N cycles ago is applied now
            self._in_transit.append(command)
            command = self._in_transit.popleft()
        if command is not None:
            self.voltages, self._missed = command, 0
            if self._state == WATCHDOG:
                self._state = RUNNING
                self.report.events.append(f"t={sample.time:.3f} s valid commands again: watchdog released")
        else:
            self._missed += 1
            if self._missed >= self.watchdog_cycles and self._state == RUNNING:
                self._state = WATCHDOG
                self.report.watchdog_trips += 1
                self.report.events.append(f"t={sample.time:.3f} s no valid command for {self._missed} cycles: "
                                          "wheel voltages zeroed")
        if self._state == WATCHDOG:
            self.voltages = np.zeros(3)
        self._send("RIG_STATUS", {"state": self._state, "missed_commands": min(self._missed, 255),
                                  "rejected": min(self.codec.rejected.total, 65535)})
        if self.on_cycle:
            self.on_cycle(sample, self.voltages, self.external_torque)
        self._sample = self.plant.step(self.voltages, self.external_torque)
        self.report.cycles += 1
        return self._sample

    def run(self, cycles: int, progress: Callable[[int], None] | None = None,
            crash: Callable[[float], None] | None = None) -> RigReport:
        """Lock-step, or paced to the wall clock: cycle k starts at start + k T, the command is taken
        up to 70 % into the period, and the plant steps on whatever arrived."""
        start = time.perf_counter()
        for k in range(cycles):
            deadline = None
            if not self.lockstep:
                due = start + k * self.period
                pause = due - time.perf_counter()
                if pause > 0:
                    time.sleep(pause)
                late = time.perf_counter() - due
                self.report.jitter.append(late)
                self.report.deadline_misses += late > 0.5 * self.period
                deadline = due + 0.7 * self.period
            self.cycle(k, deadline)
            if crash:
                crash(self.plant.time)
            if progress:
                progress(k + 1)
        return self.report
