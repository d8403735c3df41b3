"""The emulated flight computer: a CAN node around the firmware model. It sees only the bus."""

from __future__ import annotations

import threading
import time

import can
import numpy as np

from firmware_model.autopilot import Autopilot, AutopilotConfig, Command, Guidance, Measurement
from firmware_model.wheels import WheelModel
from hil.icd.codec import Codec
from hil.scenario import Scenario, quaternion_from_axis_angle

SENSOR_FRAMES = ("GYRO_1", "GYRO_2", "TACH_1", "TACH_2", "ATTITUDE_1", "ATTITUDE_2")


def autopilot_config(s: Scenario) -> AutopilotConfig:
    """The firmware's configuration: what flight software would be loaded with for this scenario."""
    target = quaternion_from_axis_angle(s.manoeuvre.target_axis, s.manoeuvre.target_angle_deg)
    waypoints = tuple((w.time, quaternion_from_axis_angle(w.axis, w.angle_deg)) for w in s.manoeuvre.waypoints)
    wheels = WheelModel(IA=s.spacecraft.IA, k_m=s.motor.k_m, R=s.motor.R, i_max=s.motor.i_max, V_bus=s.motor.V_bus,
                        Omega_max=s.motor.Omega_max, friction_coulomb=s.motor.friction_coulomb,
                        friction_viscous=s.motor.friction_viscous)
    return AutopilotConfig(I0=np.asarray(s.spacecraft.I0) * s.autopilot.inertia_scale, wheels=wheels,
                           period=s.period, target=target, t_final=s.manoeuvre.t_final, waypoints=waypoints,
                           guidance=Guidance(s.autopilot.guidance), regulator=s.autopilot.regulator,
                           saturation_reset=s.autopilot.saturation_reset, fallback=s.autopilot.fallback,
                           min_gamma0=s.autopilot.min_gamma0)


class AutopilotNode:
    """Collects a cycle's sensor frames; on SYNC runs the firmware and answers with a command,
    status and telemetry."""

    def __init__(self, bus: can.BusABC, config: AutopilotConfig) -> None:
        self.bus = bus
        self.firmware = Autopilot(config)
        self.codec = Codec()
        self._own_ids = self.codec.sent_by("AUTOPILOT")
        self.events: list[str] = []
        self.sent = 0
        self.received = 0
        self._frames: dict[str, dict[str, float]] = {}
        self._stop = threading.Event()
        self._drain = True

    def handle(self, message: can.Message) -> None:
        if message.arbitration_id in self._own_ids:
            return  # our own frame, echoed by an interface that loops sent frames back (udp_multicast)
        self.received += 1
        decoded = self.codec.decode(message)
        if decoded is None:
            return
        if decoded.name in SENSOR_FRAMES:
            self._frames[decoded.name] = decoded.signals
        elif decoded.name == "SYNC":
            self._cycle(int(decoded.signals["cycle"]), decoded.signals["period_us"] * 1e-6)

    def _measurement(self, time: float) -> Measurement:
        f = self._frames
        gyro = (np.array([f["GYRO_1"]["rate_x"], f["GYRO_1"]["rate_y"], f["GYRO_2"]["rate_z"]])
                if "GYRO_1" in f and "GYRO_2" in f else None)
        tach = (np.array([f["TACH_1"]["speed_1"], f["TACH_1"]["speed_2"], f["TACH_2"]["speed_3"]])
                if "TACH_1" in f and "TACH_2" in f else None)
        attitude = (np.array([f["ATTITUDE_1"]["q0"], f["ATTITUDE_1"]["q1"], f["ATTITUDE_2"]["q2"],
                              f["ATTITUDE_2"]["q3"]]) if "ATTITUDE_1" in f and "ATTITUDE_2" in f else None)
        return Measurement(time, gyro, tach, attitude)

    def _cycle(self, cycle: int, period: float) -> None:
        command = self.firmware.step(self._measurement(cycle * period))
        self._frames = {}
        self.events.extend(command.events)
        self._send("AP_STATUS", self._status(command))
        for i in (1, 2, 3):  # each decoupled double integrator: its state, then its input
            self._send(f"AP_TLM_STATE_{i}", {f"x1_{i}": command.x1[i - 1], f"x2_{i}": command.x2[i - 1]}, clamp=True)
        for i in (1, 2, 3):
            self._send(f"AP_TLM_INPUT_{i}", {f"u_nom_{i}": command.u_nominal[i - 1],
                                             f"du_{i}": command.u_correction[i - 1]}, clamp=True)
        # last, so that a lock-step rig has the whole cycle's answer when the command arrives
        self._send("WHEEL_CMD", {"voltage_1": command.voltages[0], "voltage_2": command.voltages[1],
                                 "voltage_3": command.voltages[2], "sync_echo": cycle % 16})

    def _status(self, command: Command) -> dict[str, float]:
        status = {"mode": int(command.mode), "replans": min(command.replans, 255),
                  "t_final": min(command.t_final, 1048.575), "rejected": min(self.codec.rejected.total, 65535)}
        status.update({f"saturated_{i + 1}": int(command.saturated[i]) for i in range(3)})
        return status

    def _send(self, name: str, signals: dict[str, float], clamp: bool = False) -> None:
        self.bus.send(self.codec.encode(name, signals, clamp=clamp))
        self.sent += 1

    def run(self, poll: float = 0.05, drain: float = 0.2) -> None:
        """Serve until stop(), then handle what is still in flight; every frame goes through `handle`."""
        while not self._stop.is_set():
            message = self.bus.recv(timeout=poll)
            if message is not None:
                self.handle(message)
        while self._drain and (message := self.bus.recv(timeout=drain)) is not None:
            self.handle(message)

    def wait_received(self, count: int, timeout: float) -> None:
        end = time.monotonic() + timeout
        while self.received < count and time.monotonic() < end:
            time.sleep(0.005)

    def stop(self, drain: bool = True) -> None:
        """Stop serving; with drain=False (a crash) nothing more is handled or sent."""
        self._drain = drain
        self._stop.set()
