"""Runs a scenario through the whole bench: plant FMU, rig, CAN bus, autopilot node, MCAP recorder."""

from __future__ import annotations

import contextlib
import hashlib
import importlib.metadata
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import can
import numpy as np

from firmware_model.attitude import compose, conjugate, rotation_angle
from hil.flight.hosts import AutopilotInline, AutopilotProcess, AutopilotThread, ExternalAutopilot
from hil.icd.bus import bus_config, open_bus, remote_virtual_bus
from hil.icd.codec import DBC_PATH
from hil.log.writer_process import RecorderError, RecorderProcess
from hil.plant.build import FMU_SOURCE_DIR, build_fmu
from hil.plant.faults import FaultInjector
from hil.plant.plant import Plant
from hil.plant.rig import Rig, RigReport
from hil.scenario import Scenario, initial_quaternion, quaternion_from_axis_angle

FRAME_BITS_WORST = 8 * 8 + 44 + (34 + 8 * 8 - 1) // 4 + 3  # 8-byte classic frame, worst-case stuffing, IFS


@dataclass
class History:
    time: list[float] = field(default_factory=list)
    beta: list[np.ndarray] = field(default_factory=list)
    omega: list[np.ndarray] = field(default_factory=list)
    Omega: list[np.ndarray] = field(default_factory=list)
    tau: list[np.ndarray] = field(default_factory=list)
    voltage: list[np.ndarray] = field(default_factory=list)

    def add(self, sample, voltages) -> None:
        self.time.append(sample.time)
        for name in ("beta", "omega", "Omega", "tau"):
            getattr(self, name).append(np.array(getattr(sample, name)))
        self.voltage.append(np.array(voltages))


@dataclass
class RunResult:
    summary: dict
    history: History
    events: list[str]
    rig: RigReport  # per-cycle timing among it


def plant_parameters(s: Scenario) -> dict[str, float]:
    p: dict[str, float] = {}
    q = initial_quaternion(s.initial)
    p["beta0_init"] = q[0]
    for i in range(3):
        p[f"beta_init[{i + 1}]"] = q[i + 1]
        p[f"omega_init[{i + 1}]"] = s.initial.omega[i]
        p[f"Omega_init[{i + 1}]"] = s.initial.Omega[i]
        p[f"IA[{i + 1}]"] = s.spacecraft.IA
        p[f"gyro_bias[{i + 1}]"] = s.sensors.gyro_bias[i]
        for j in range(3):
            p[f"I0[{i + 1},{j + 1}]"] = s.spacecraft.I0[i][j]
    for name in ("k_m", "R", "i_max", "V_bus", "Omega_max", "friction_coulomb", "friction_viscous"):
        p[name] = getattr(s.motor, name)
    for name in ("gyro_noise_density", "gyro_bias_random_walk", "gyro_quantum", "tach_resolution", "st_noise",
                 "st_rate"):
        p[name] = getattr(s.sensors, name)
    return p


def _metadata(s: Scenario, fmu: Path, mode: str) -> dict[str, str]:
    metadata = {"scenario": s.name, "seed": str(s.sensors.seed), "bus": mode, "pacing": s.bus.pacing,
                "fmu_sha256": hashlib.sha256(fmu.read_bytes()).hexdigest()}
    for package in ("fmpy", "python-can", "python-can-remote", "cantools", "mcap", "numpy", "scipy"):
        metadata[f"version.{package}"] = importlib.metadata.version(package)
    return metadata


def run_scenario(s: Scenario, out_dir: Path, bus_mode: str | None = None,
                 progress: Callable[[int, int], None] | None = None, external_autopilot: bool = False) -> RunResult:
    """Run `s` through the bench and record it to out_dir/run.mcap. bus_mode: virtual (one process:
    in lock-step the rig hands the autopilot node and the recorder the floor after each burst of frames;
    in real time they run in threads), processes (the autopilot in its own process, a python-can-remote
    server between),
    or a python-can INTERFACE:CHANNEL. With external_autopilot the flight computer is whatever
    answers on that bus (`hil rig`): a real one, or `hil autopilot` in another shell."""
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise RecorderError(f"cannot write the run to {out_dir}: {error.strerror}") from error
    fmu = build_fmu()
    mode = bus_mode or s.bus.mode
    cycles = round(s.duration / s.period)
    attachments = {"spacecraft.dbc": DBC_PATH, "modelDescription.xml": FMU_SOURCE_DIR / "modelDescription.xml"}
    if s.path:
        attachments["scenario.toml"] = s.path
    history = History()
    lockstep = s.bus.pacing == "lockstep"
    inline = mode == "virtual" and lockstep and not external_autopilot
    with contextlib.ExitStack() as stack:
        recorder = RecorderProcess(out_dir / "run.mcap", _metadata(s, fmu, mode), attachments)
        stack.callback(recorder.stop)
        if mode == "processes":
            config = stack.enter_context(remote_virtual_bus())
            autopilot = AutopilotProcess(s, f"{config['interface']}:{config['channel']}")
        elif external_autopilot:
            config = bus_config(mode)
            autopilot = ExternalAutopilot()
        else:
            config = bus_config(mode)
            autopilot = (AutopilotInline if inline else AutopilotThread)(s, config)
        rig_bus, recorder_bus = open_bus(config), open_bus(config)
        stack.callback(rig_bus.shutdown)
        stack.callback(recorder_bus.shutdown)

        def feed_recorder() -> None:
            while (message := recorder_bus.recv(timeout=0)) is not None:
                recorder.on_message_received(message)

        def pump() -> None:
            if inline:
                autopilot.pump()
            feed_recorder()

        if not lockstep:  # else the rig's loop feeds the recorder: one thread fewer to contend for the interpreter
            stack.callback(can.Notifier(recorder_bus, [recorder], timeout=0.05).stop)  # stops the recorder too
            feed_recorder = lambda: None  # noqa: E731 (the notifier's thread feeds it)

        def record(sample, voltages, torque):
            history.add(sample, voltages)
            recorder.write_truth(time.time(), sample, voltages, torque)

        def crash(sim_time: float) -> None:
            at = s.faults.autopilot_crash_at
            if at is not None and sim_time >= at and autopilot.alive:
                autopilot.crash()

        faults = FaultInjector(s.sensors.seed, s.faults.frame_loss, s.faults.corrupt_every)
        recorder.wait_ready()
        started = time.perf_counter()
        rig: Rig | None = None
        try:
            with Plant(fmu, plant_parameters(s), seed=s.sensors.seed, step=s.period) as plant:
                rig = Rig(rig_bus, plant, s.period, lockstep=s.bus.pacing == "lockstep",
                          command_timeout=s.bus.command_timeout, watchdog_cycles=s.bus.watchdog_cycles,
                          external_torque=np.asarray(s.disturbance.torque), faults=faults,
                          command_delay_cycles=s.faults.command_delay_cycles, on_cycle=record,
                          pump=pump if lockstep else None)
                report = rig.run(cycles, progress=(lambda k: progress(k, cycles)) if progress else None, crash=crash)
                record(plant.sample(), rig.voltages, rig.external_torque)  # the state the run ends in
        finally:
            node = autopilot.finish(expected_received=rig.report.frames_sent if rig else 0)
        if external_autopilot:
            node = autopilot.from_bus(report)
        _drain(recorder, report.frames_sent + node.sent, feed_recorder)
        recorder.stop()  # the file is finished, every frame written, before the clock stops
        wall = time.perf_counter() - started
    target = quaternion_from_axis_angle(s.manoeuvre.target_axis, s.manoeuvre.target_angle_deg)
    summary = _summary(s, history, report, node, recorder, wall, target, rig.codec.rejected.total)
    summary["failures"] = failed_criteria(s, summary)
    summary["passed"] = not summary["failures"]
    return RunResult(summary, history, report.events + node.events, report)


def _drain(recorder: RecorderProcess, expected: int, feed: Callable[[], None], timeout: float = 10.0) -> None:
    """Wait, feeding the recorder, until it has every frame the nodes sent (some may still be in flight)."""
    end = time.monotonic() + timeout
    while True:
        feed()
        if recorder.frames >= expected or time.monotonic() > end:
            return
        time.sleep(0.005)


def _summary(s: Scenario, history: History, report, node, recorder: RecorderProcess, wall: float, target: np.ndarray,
             rig_rejected: int) -> dict:
    sent = report.frames_sent + node.sent
    x2 = report.first_x2
    latencies = np.array(report.latencies) * 1e3
    jitter = np.array(report.jitter) * 1e3
    summary = {
        "scenario": s.name,
        "passed": None,
        "terminal_attitude_error_rad": rotation_angle(compose(history.beta[-1], conjugate(target))),
        "terminal_rate_error_rad_s": float(np.linalg.norm(history.omega[-1])),
        "max_wheel_torque_nm": float(np.abs(np.array(history.tau)).max()),
        "max_wheel_speed_rad_s": float(np.abs(np.array(history.Omega)).max()),
        "max_wheel_voltage_v": float(np.abs(np.array(history.voltage)).max()),
        "h_inertial": node.h_inertial,
        "gamma_dot_0": [x2.get(f"x2_{i}") for i in (1, 2, 3)],
        "saturation_events": sum("saturated:" in e for e in node.events),
        "replans": node.replans,
        "final_mode": node.mode,
        "t_final_s": node.t_final,
        "frames_sent": sent,
        "frames_logged": recorder.frames,
        "frames_received_by_autopilot": node.received,
        "frames_received_by_rig": report.frames_received,
        "frames_rejected": node.rejected + rig_rejected,
        "rejected_by_reason": node.rejected_by_reason,
        "watchdog_trips": report.watchdog_trips,
        "sensor_saturated_cycles": report.sensor_saturated_cycles,
        "bus_load_percent": 100.0 * sent / max(history.time[-1], s.period) * FRAME_BITS_WORST / s.bus.bitrate,
        "sim_time_s": history.time[-1],
        "wall_time_s": wall,
        "real_time_factor": history.time[-1] / wall,
    }
    if latencies.size:
        summary["command_latency_ms_p50_p99_max"] = [float(np.percentile(latencies, q)) for q in (50, 99, 100)]
    if jitter.size:
        summary["cycle_jitter_ms_p50_p99_max"] = [float(np.percentile(jitter, q)) for q in (50, 99, 100)]
        summary["deadline_misses"] = report.deadline_misses
    return summary


CRITERIA = {  # criterion: (summary key, comparison)
    "terminal_attitude_error_rad": ("terminal_attitude_error_rad", "<="),
    "terminal_rate_error_rad_s": ("terminal_rate_error_rad_s", "<="),
    "max_wheel_torque_nm": ("max_wheel_torque_nm", "<="),
    "max_wheel_speed_rad_s": ("max_wheel_speed_rad_s", "<="),
    "max_bus_load_percent": ("bus_load_percent", "<="),
    "max_replans": ("replans", "<="),
    "min_replans": ("replans", ">="),
    "frames_rejected_min": ("frames_rejected", ">="),
    "watchdog_trips_min": ("watchdog_trips", ">="),
}


def failed_criteria(s: Scenario, summary: dict) -> list[str]:
    failures = []
    for name, (key, op) in CRITERIA.items():
        limit = getattr(s.criteria, name)
        if limit is None:
            continue
        value = summary[key]
        if not (value <= limit if op == "<=" else value >= limit):
            failures.append(f"{key} = {value:.6g}, wanted {op} {limit:.6g}")
    if s.criteria.final_mode is not None and summary["final_mode"] != s.criteria.final_mode:
        failures.append(f"final_mode = {summary['final_mode']}, wanted {s.criteria.final_mode}")
    if summary["frames_logged"] != summary["frames_sent"]:
        failures.append(f"frames_logged = {summary['frames_logged']} but frames_sent = {summary['frames_sent']}")
    return failures
