"""The emulated flight computer: a CAN node around the firmware model. It sees only the bus."""

from __future__ import annotations

import gc
import threading
import time
from dataclasses import dataclass, field

import can
import numpy as np

from firmware_model.autopilot import Autopilot, AutopilotConfig, Command, Measurement
from firmware_model.estimator import FixRefusals
from hil.flight.uplink import Uplink, acknowledgement
from hil.icd.codec import Codec
from hil.icd.database import AP_STATUS, AP_TIMING, AUTOPILOT, SYNC, TC_ACK, TELECOMMANDS, WHEEL_CMD, sensor_frames
from hil.icd.time_tag import TAG, exposure_time

SENSOR_FRAMES = frozenset(sensor_frames())


@dataclass
class NodeSummary:
    """What a flight computer reports of itself at the end of a run (None: it could not say)."""

    sent: int | None = None
    received: int | None = None
    rejected: int = 0
    rejected_by_reason: dict[str, int] = field(default_factory=dict)
    events: list[str] = field(default_factory=list)
    h_inertial: list[float] | None = None
    replans: int = 0
    mode: str = "unknown"
    t_final: float | None = None
    died: str | None = None  # why it stopped before the end of the run, unless the scenario crashed it
    unmeasured: tuple[str, ...] = ()  # summary keys a flight computer seen only on the bus cannot give


class AutopilotNode:
    """Collects a cycle's sensor frames; on SYNC runs the firmware and answers with status, telemetry and,
    last, the wheel command. With `sync_time` its frames are stamped from the SYNC they answer (lock-step
    on simulated time: each frame `frame_seconds` after the one before), else with the wall clock."""

    def __init__(self, bus: can.BusABC, config: AutopilotConfig, sync_time: bool = False,
                 frame_seconds: float = 0.0) -> None:
        self.bus = bus
        self.firmware = Autopilot(config)
        self.codec = Codec(AUTOPILOT)
        self.events: list[str] = []
        self.sent = 0
        self.received = 0
        self._frames: dict[str, dict[str, float]] = {}
        self._uplink = Uplink()
        self._untagged = FixRefusals()  # fixes whose ATTITUDE_TAG did not come, in a row: one event
        self._stop = threading.Event()
        self._drain = True
        self._sync_time, self._frame_seconds = sync_time, frame_seconds
        self._stamp = 0.0
        self.overruns = 0  # control steps whose CPU time exceeded the budget

    def handle(self, message: can.Message) -> None:
        if self.codec.is_own(message):
            return  # our own frame, echoed by an interface that loops sent frames back (udp_multicast)
        self.received += 1
        decoded = self.codec.decode(message)
        if decoded is None:
            return
        if decoded.name in SENSOR_FRAMES:
            self._frames[decoded.name] = decoded.signals
        elif decoded.name in TELECOMMANDS:
            self._uplink.take(decoded.name, decoded.signals)
        elif decoded.name == SYNC:
            self._stamp = message.timestamp
            self._cycle(int(decoded.signals["cycle"]), decoded.signals["period_us"] * 1e-6)

    def _measurement(self, time: float, period: float) -> Measurement:
        f = self._frames
        gyro = (np.array([f["GYRO_1"]["rate_x"], f["GYRO_1"]["rate_y"], f["GYRO_2"]["rate_z"]])
                if "GYRO_1" in f and "GYRO_2" in f else None)
        tach = (np.array([f["TACH_1"]["speed_1"], f["TACH_1"]["speed_2"], f["TACH_2"]["speed_3"]])
                if "TACH_1" in f and "TACH_2" in f else None)
        attitude = (np.array([f["ATTITUDE_1"]["q0"], f["ATTITUDE_1"]["q1"], f["ATTITUDE_2"]["q2"],
                              f["ATTITUDE_2"]["q3"]]) if "ATTITUDE_1" in f and "ATTITUDE_2" in f else None)
        exposure = exposure_time(f[TAG], period) if TAG in f else None
        if attitude is not None and self.firmware.config.belief.time_tagged:
            untagged = exposure is None
            said = self._untagged.said(time, f"without their time tag ({TAG}): not used" if untagged else None,
                                       f"star-tracker fix without its time tag ({TAG}): not used")
            if said is not None:
                self.events.append(f"t={time:.3f} s {said}")
            if untagged:
                attitude = None
        return Measurement(time, gyro, tach, attitude, self._uplink.commands(), exposure)

    def _cycle(self, cycle: int, period: float) -> None:
        measurement = self._measurement(cycle * period, period)
        collecting = gc.isenabled()
        gc.disable()  # the interpreter's collection of the whole process (the bench's heap, a Dask worker's) is
        try:  # not the firmware's work: it runs after the step, not inside it (up to 80 ms in a worker)
            cpu, wall = time.thread_time_ns(), time.perf_counter_ns()  # the execution-time monitor: the step itself
            command = self.firmware.step(measurement)
            cpu, wall = time.thread_time_ns() - cpu, time.perf_counter_ns() - wall
        finally:
            if collecting:
                gc.enable()
        budget = self.firmware.config.step_budget
        if cpu > budget * 1e9:
            self.overruns += 1
            if self.overruns == 1:  # the first; AP_TIMING counts them all
                self.events.append(f"t={measurement.time:.3f} s control step overran its budget: {cpu * 1e-6:.3f} "
                                   f"ms of CPU, budget {budget * 1e3:.3g} ms")
        self._frames = {}
        self.events.extend(command.events)
        self._send(AP_STATUS, self._status(command), clamp=True)  # counts at their limits, said as clamped
        for answer in command.answers:  # within the cycle the command came in
            self._send(TC_ACK, acknowledgement(answer))
        for i in (1, 2, 3):  # each decoupled double integrator: its state, then its input
            self._send(f"AP_TLM_STATE_{i}", {f"x1_{i}": command.x1[i - 1], f"x2_{i}": command.x2[i - 1]}, clamp=True)
        for i in (1, 2, 3):
            self._send(f"AP_TLM_INPUT_{i}", {f"u_nom_{i}": command.u_nominal[i - 1],
                                             f"du_{i}": command.u_correction[i - 1]}, clamp=True)
        self._send_estimate()
        self._send(AP_TIMING, {"step_cpu": cpu * 1e-6, "step_wall": wall * 1e-6, "step_budget": budget * 1e3,
                               "overruns": min(self.overruns + command.late_plans, 255)}, clamp=True)
        # last, so that a lock-step rig has the whole cycle's answer when the command arrives
        self._send(WHEEL_CMD, {"voltage_1": command.voltages[0], "voltage_2": command.voltages[1],
                               "voltage_3": command.voltages[2], "sync_echo": cycle % 16})

    def _send_estimate(self) -> None:
        """What the attitude estimator knows (AP_EST_*): its attitude, bias and 3 sigma; zeros, not valid,
        before its first fix."""
        f = self.firmware.estimator.filter
        valid = f.attitude is not None
        q = f.attitude if f.attitude is not None else np.zeros(4)
        bias, sigma3 = (f.bias, 3.0 * f.sigma) if valid else (np.zeros(3), np.zeros(6))
        self._send("AP_EST_ATT_1", {"est_q0": q[0], "est_q1": q[1], "est_valid": int(valid)})
        self._send("AP_EST_ATT_2", {"est_q2": q[2], "est_q3": q[3]})
        self._send("AP_EST_BIAS", dict(zip(("bias_x", "bias_y", "bias_z"), bias)), clamp=True)
        self._send("AP_EST_SIGMA", dict(zip(("att_3sigma_x", "att_3sigma_y", "att_3sigma_z"), sigma3[:3])), clamp=True)
        self._send("AP_EST_BIAS_SIGMA", {**dict(zip(("bias_3sigma_x", "bias_3sigma_y", "bias_3sigma_z"), sigma3[3:])),
                                         "fixes_rejected": min(f.rejected, 65535)}, clamp=True)

    def _status(self, command: Command) -> dict[str, float]:
        status = {"mode": int(command.mode), "replans": command.replans,
                  "arrival_moved": int(command.arrival_moved), "planning": int(command.planning),
                  "t_final": command.t_final, "ap_rejected": self.codec.rejected.total}
        status.update({f"saturated_{i + 1}": int(command.saturated[i]) for i in range(3)})
        return status

    def _send(self, name: str, signals: dict[str, float], clamp: bool = False) -> None:
        if self._sync_time:
            self._stamp += self._frame_seconds
            stamp = self._stamp
        else:
            stamp = time.time()
        self.bus.send(self.codec.encode(name, signals, clamp=clamp, timestamp=stamp))
        self.sent += 1

    def summary(self, died: str | None = None) -> NodeSummary:
        firmware = self.firmware
        h = firmware.h_inertial
        return NodeSummary(self.sent, self.received, self.codec.rejected.total, dict(self.codec.rejected.counts),
                           list(self.events), None if h is None else [float(v) for v in h], firmware.replans,
                           firmware.mode.name, float(firmware.t_final), died)

    def run(self, poll: float = 0.05, drain: float = 0.2) -> None:
        """Serve until stop(), then handle what is still in flight; every frame goes through `handle`."""
        while not self._stop.is_set():
            message = self.bus.recv(timeout=poll)
            if message is not None:
                self.handle(message)
        while self._drain and (message := self.bus.recv(timeout=drain)) is not None:
            self.handle(message)

    def stop(self, drain: bool = True) -> None:
        """Stop serving; with drain=False (a crash) nothing more is handled or sent."""
        self._drain = drain
        self._stop.set()
