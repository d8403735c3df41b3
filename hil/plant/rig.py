"""The rig: steps the plant FMU at the control period, sends sensor frames, applies wheel commands.

A cycle has four phases, which the runner's scheduler calls in order: `send_sensors` (the sensor burst
and SYNC), `await_command` (the WHEEL_CMD answering this SYNC), `apply` (the wheel driver's watchdog and
RIG_STATUS) and `step` (the plant, over one period, on the voltages applied)."""

from __future__ import annotations

import collections
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import can
import numpy as np

from hil.icd.codec import Codec
from hil.icd.database import AP_STATUS, AP_TIMING, RIG, RIG_STATUS, SYNC, TC_ACK, WHEEL_CMD, mode_number
from hil.icd.time_tag import TAG, time_tag
from hil.plant.faults import FaultInjector
from hil.plant.ground import Ground
from hil.plant.plant import Plant, PlantSample
from hil.scenario.schema import LOCKSTEP

if TYPE_CHECKING:
    from hil.scenario.schema import Scenario

RUNNING, WATCHDOG = 0, 1


def _nobody(message: can.Message) -> None:
    """No monitor: the frame is recorded nowhere."""


@dataclass(frozen=True)
class RigSettings:
    period: float
    lockstep: bool = True
    command_timeout: float = 2.0  # s lock-step waits for a command
    watchdog_cycles: int = 3
    command_delay_cycles: int = 0  # the wheel driver applies each command this many cycles after it arrives
    external_torque: tuple[float, float, float] = (0.0, 0.0, 0.0)
    epoch: float = 0.0  # lock-step frames are stamped epoch + simulated time (+ their slot on the bus)
    frame_seconds: float = 0.0  # one frame's time on the bus: the spacing of the slots

    @classmethod
    def for_scenario(cls, s: Scenario, epoch: float, spacing: float) -> RigSettings:
        return cls(period=s.period, lockstep=s.bus.pacing == LOCKSTEP, command_timeout=s.bus.command_timeout,
                   watchdog_cycles=s.bus.watchdog_cycles, command_delay_cycles=s.faults.command_delay_cycles,
                   external_torque=s.disturbance.torque, epoch=epoch, frame_seconds=spacing)


@dataclass(frozen=True)
class FlightEstimate:
    """What the flight computer's attitude estimator said in one cycle (AP_EST_*), as the rig decoded it."""

    time: float  # s: the cycle it answers (SYNC's cycle times the period), what the estimate is for
    attitude: np.ndarray  # inertial to body, scalar first
    bias: np.ndarray  # rad/s
    attitude_3sigma: np.ndarray  # rad
    bias_3sigma: np.ndarray  # rad/s
    fixes_rejected: int


ESTIMATE_FRAMES = ("AP_EST_ATT_1", "AP_EST_ATT_2", "AP_EST_BIAS", "AP_EST_SIGMA", "AP_EST_BIAS_SIGMA")


def flight_estimate(frames: dict[str, dict[str, float]], time: float) -> FlightEstimate | None:
    """A cycle's AP_EST_* frames as one estimate for `time`; None unless all came and the estimator had an
    attitude."""
    if any(name not in frames for name in ESTIMATE_FRAMES) or not frames["AP_EST_ATT_1"]["est_valid"]:
        return None
    a1, a2, b, sa, sb = (frames[name] for name in ESTIMATE_FRAMES)
    axes = ("x", "y", "z")
    return FlightEstimate(time, np.array([a1["est_q0"], a1["est_q1"], a2["est_q2"], a2["est_q3"]]),
                          np.array([b[f"bias_{k}"] for k in axes]), np.array([sa[f"att_3sigma_{k}"] for k in axes]),
                          np.array([sb[f"bias_3sigma_{k}"] for k in axes]), int(sb["fixes_rejected"]))


@dataclass
class RigReport:
    cycles: int = 0
    frames_sent: int = 0
    frames_received: int = 0
    watchdog_trips: int = 0
    events: list[tuple[float, str]] = field(default_factory=list)  # (simulated time, what happened)
    latencies: list[float] = field(default_factory=list)  # s, SYNC sent to its command received
    autopilot_status: dict[str, float] = field(default_factory=dict)  # the last AP_STATUS heard
    first_x2: dict[str, float] = field(default_factory=dict)  # the firmware's gamma_dot(0), from its telemetry
    sensor_saturated_cycles: int = 0  # cycles with a gyro or tachometer reading beyond the ICD's range
    planned_arrival: float | None = None  # AP_STATUS.t_final when the firmware first planned (SLEW or DETUMBLE)
    detumble_cycles: int = 0  # cycles whose AP_STATUS said DETUMBLE
    holding_since: float | None = None  # s: since when AP_STATUS has said HOLD, cycle after cycle
    firmware_steps: list[tuple[float, float]] = field(default_factory=list)  # AP_TIMING: (CPU, wall) ms per step
    firmware_budget: float | None = None  # ms, AP_TIMING.step_budget
    firmware_overruns: int = 0  # AP_TIMING.overruns, the last heard
    fixes_rejected: int = 0  # AP_EST_BIAS_SIGMA.fixes_rejected, the last heard
    modes: list[tuple[float, int]] = field(default_factory=list)  # (cycle's time, AP_STATUS.mode), each cycle heard
    answers: list[tuple[float, dict[str, float]]] = field(default_factory=list)  # (cycle's time, TC_ACK's signals)


class Rig:
    def __init__(self, bus: can.BusABC, plant: Plant, settings: RigSettings, faults: FaultInjector | None = None,
                 ground: Ground | None = None, monitor: Callable[[can.Message], object] | None = None) -> None:
        """`monitor` (the run's recorder) is handed every frame on the rig's interface as it passes: each
        frame the rig transmits (is_rx False) as it goes out, each frame of the other nodes as it is read."""
        self.bus, self.plant, self.settings, self.faults, self.ground = bus, plant, settings, faults, ground
        self.monitor = monitor or _nobody
        self.codec = Codec(RIG)
        self.report = RigReport()
        self.voltages = np.zeros(3)
        self.external_torque = np.asarray(settings.external_torque, dtype=float)
        self.sample = plant.sample()
        self.estimate: FlightEstimate | None = None  # what the flight computer estimated this cycle, if it said
        self._estimate_frames: dict[str, dict[str, float]] = {}  # this cycle's AP_EST_* signals, by frame
        # commands received and not yet applied; at the start, the driver's zero volts
        self._in_transit: collections.deque = collections.deque([np.zeros(3)] * settings.command_delay_cycles)
        self._missed = 0
        self._state = RUNNING
        self._period_us = round(settings.period * 1e6)
        self._slot = 0  # frames on the bus so far this cycle
        self._sync_time = 0.0
        self._arrived: collections.deque[can.Message] = collections.deque()  # read off the bus, not yet handled

    def _stamp(self) -> float:
        if not self.settings.lockstep:
            return time.time()
        self._slot += 1
        return self.settings.epoch + self.sample.time + (self._slot - 1) * self.settings.frame_seconds

    def _send(self, name: str, signals: dict[str, float], clamp: bool = False) -> None:
        message = self.codec.encode(name, signals, clamp=clamp, timestamp=self._stamp())
        if self.faults and self.faults.drop(name, self.sample.time):
            return
        self._transmit(message)

    def _stamped(self, message: can.Message) -> None:
        """A frame made elsewhere (a fault's, the ground's, the network FMU's) onto the bus in its slot."""
        message.timestamp = self._stamp()
        self._transmit(message)

    def _transmit(self, message: can.Message) -> None:
        """A frame onto the bus, counted and handed to the monitor as it went out."""
        message.is_rx = False  # python-can's mark of a transmitted frame
        self.bus.send(message)
        self.report.frames_sent += 1
        self.monitor(message)

    def collect(self) -> int:
        """Take what has arrived off the bus (handed to the monitor in the order it came, so that the log has
        it before the rig's next frames); the next await_command handles it. Returns how many frames."""
        count = 0
        while (message := self.bus.recv(timeout=0)) is not None:
            if self._received(message):
                self._arrived.append(message)
                count += 1
        return count

    def _received(self, message: can.Message) -> bool:
        """A frame read off the bus: another node's (handed to the monitor: True), or the rig's own handed back
        by an interface that echoes (udp_multicast does; python-can marks an echo is_rx False): False."""
        if not message.is_rx or self.codec.is_own(message):
            return False
        self.monitor(message)
        return True

    def _heard(self, message: can.Message) -> None:
        """A frame from the flight side, as it arrives (the plant's own CAN node takes it too, where it has one)."""

    def send_sensors(self, cycle: int) -> None:
        """Sensor frames, then SYNC; a reading beyond the ICD's range goes out at the limit, as a sensor
        saturates."""
        s = self.sample
        self._slot = 0
        clamped_before = self.codec.clamped.total()
        self._send("GYRO_1", {"rate_x": s.gyro[0], "rate_y": s.gyro[1]}, clamp=True)
        self._send("GYRO_2", {"rate_z": s.gyro[2]}, clamp=True)
        self._send("TACH_1", {"speed_1": s.tach[0], "speed_2": s.tach[1]}, clamp=True)
        self._send("TACH_2", {"speed_3": s.tach[2]}, clamp=True)
        fix, done = self.faults.star_tracker(s.time, s.st_beta) if s.st_valid and self.faults else (s.st_beta, None)
        if done:
            self.report.events.append((s.time, done))
        if s.st_valid and fix is not None:
            self._send("ATTITUDE_1", {"q0": fix[0], "q1": fix[1]})
            self._send("ATTITUDE_2", {"q2": fix[2], "q3": fix[3]})
            self._send(TAG, time_tag(s.st_time, self.settings.period))
        if self.codec.clamped.total() > clamped_before:
            self._saturated(sorted(self.codec.clamped))
        if self.faults:
            for message in self.faults.bad_frames(cycle, self.codec):
                self._stamped(message)
        for message in self.ground.due(s.time, self.settings.period) if self.ground else ():
            self._stamped(message)  # the ground's telecommands, before SYNC: answered within the cycle
        self._sync_time = time.perf_counter()
        self._send(SYNC, {"cycle": cycle, "period_us": self._period_us})

    def _saturated(self, signals: list[str]) -> None:
        """A cycle whose sensor readings went out at the ICD's limits: counted, and said the first time."""
        if not self.report.sensor_saturated_cycles:
            self.report.events.append((self.sample.time, "sensor reading beyond the ICD range, sent at the limit: "
                                                         f"{', '.join(signals)}"))
        self.report.sensor_saturated_cycles += 1

    def await_command(self, cycle: int, deadline: float | None = None) -> np.ndarray | None:
        """The command answering this cycle's SYNC. Lock-step waits for it (up to the timeout; not at all
        while the watchdog holds the wheels at zero); real time takes what arrives before `deadline`."""
        self.estimate = None
        estimate_frames = self._estimate_frames
        estimate_frames.clear()
        if deadline is not None:
            end = deadline
        else:
            end = time.perf_counter() + (self.settings.command_timeout if self._state == RUNNING else 0.0)
        while True:
            if self._arrived:
                message = self._arrived.popleft()
            else:
                read = self.bus.recv(timeout=max(0.0, end - time.perf_counter()))
                if read is None:
                    return None
                if not self._received(read):
                    continue
                message = read
            self.report.frames_received += 1
            self._slot += 1
            self._heard(message)
            decoded = self.codec.decode(message)
            if decoded is None:
                continue
            if decoded.name == WHEEL_CMD and int(decoded.signals["sync_echo"]) == cycle % 16:
                self.report.latencies.append(time.perf_counter() - self._sync_time)
                self.estimate = flight_estimate(estimate_frames, cycle * self.settings.period)
                if self.estimate is not None:
                    self.report.fixes_rejected = self.estimate.fixes_rejected
                return np.array([decoded.signals[f"voltage_{i}"] for i in (1, 2, 3)])
            self._telemetry(decoded.name, decoded.signals, estimate_frames)

    def _telemetry(self, name: str, signals: dict[str, float], estimate_frames: dict[str, dict[str, float]]) -> None:
        """What the flight computer reports of itself: its status, its step times, its estimate (kept
        until the cycle's command closes it), its first x2."""
        report = self.report
        if name == AP_STATUS:
            self._status(signals)
        elif name == AP_TIMING:
            report.firmware_steps.append((signals["step_cpu"], signals["step_wall"]))
            report.firmware_budget, report.firmware_overruns = signals["step_budget"], int(signals["overruns"])
        elif name in ESTIMATE_FRAMES:
            estimate_frames[name] = signals
        elif name == TC_ACK:
            report.answers.append((self.sample.time, signals))
        elif name.startswith("AP_TLM_STATE"):
            for key, value in signals.items():
                if key.startswith("x2_"):
                    report.first_x2.setdefault(key, value)

    def _status(self, status: dict[str, float]) -> None:
        """What the flight computer says of its manoeuvre: the arrival it first announced, its detumble."""
        report = self.report
        report.autopilot_status = status
        mode = int(status["mode"])
        report.modes.append((self.sample.time, mode))
        if report.planned_arrival is None and mode in (mode_number("SLEW"), mode_number("DETUMBLE")):
            report.planned_arrival = status["t_final"]
        report.detumble_cycles += mode == mode_number("DETUMBLE")
        if mode != mode_number("HOLD"):
            report.holding_since = None
        elif report.holding_since is None:
            report.holding_since = self.sample.time

    def apply(self, command: np.ndarray | None) -> None:
        """The wheel driver takes the command (or, through a delay line, the one of N cycles ago); with
        none for `watchdog_cycles` cycles it zeroes the wheels until a valid command comes again."""
        if self.settings.command_delay_cycles:
            self._in_transit.append(command)
            command = self._in_transit.popleft()
        if command is not None:
            self.voltages, self._missed = command, 0
            self._driver(RUNNING)
        else:
            self._missed += 1
            if self._missed >= self.settings.watchdog_cycles:
                self._driver(WATCHDOG)
        if self._state == WATCHDOG:
            self.voltages = np.zeros(3)
        self._send(RIG_STATUS, {"state": self._state, "missed_commands": min(self._missed, 255),
                                "rig_rejected": min(self.codec.rejected.total, 65535)})

    def _driver(self, state: int) -> None:
        """The wheel driver's state this cycle, its changes reported."""
        if state == self._state:
            return
        t, self._state = self.sample.time, state
        if state == WATCHDOG:
            self.report.watchdog_trips += 1
            self.report.events.append((t, f"no valid command for {self._missed} cycles: wheel voltages zeroed"))
        else:
            self.report.events.append((t, "valid commands again: watchdog released"))

    def step(self) -> PlantSample:
        for wheels, share, said in self.faults.drivers_at(self.sample.time) if self.faults else ():
            for wheel in wheels:  # the plant's own drivers, from this step on
                self.plant.set_real(f"driver[{wheel}]", share)
            self.report.events.append((self.sample.time, said))
        self.sample = self.plant.step(self.voltages, self.external_torque)
        self.report.cycles += 1
        return self.sample
