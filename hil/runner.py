"""Runs a scenario through the whole bench: plant FMU, rig, CAN bus, autopilot node, MCAP recorder."""

from __future__ import annotations

import hashlib
import importlib.metadata
import threading
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import can
import numpy as np

from firmware_model.attitude import compose, conjugate, reduced_attitude, relative_to_target, rotation_angle
from firmware_model.linearization import to_transformed
from hil.autopilot_node import AutopilotNode, autopilot_config
from hil.codec import DBC_PATH
from hil.faults import FaultInjector
from hil.fmu_build import FMU_SOURCE_DIR, build_fmu
from hil.plant import Plant
from hil.recorder import Recorder
from hil.rig import Rig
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


def bus_config(mode: str) -> dict:
    """python-can configuration for a bus mode: virtual, or INTERFACE:CHANNEL."""
    if mode == "virtual":
        return {"interface": "virtual", "channel": f"hil-{uuid.uuid4().hex[:8]}"}
    interface, _, channel = mode.partition(":")
    return {"interface": interface, "channel": channel}


def run_scenario(s: Scenario, out_dir: Path, bus_mode: str | None = None,
                 progress: Callable[[int, int], None] | None = None) -> RunResult:
    out_dir.mkdir(parents=True, exist_ok=True)
    fmu = build_fmu()
    mode = bus_mode or s.bus.mode
    if mode == "processes":
        raise NotImplementedError("the separate-process bus mode is not built yet; use --bus virtual")
    config = bus_config(mode)
    cycles = round(s.duration / s.period)
    metadata = {"scenario": s.name, "seed": str(s.sensors.seed), "bus": mode, "pacing": s.bus.pacing,
                "fmu_sha256": hashlib.sha256(fmu.read_bytes()).hexdigest()}
    for package in ("fmpy", "python-can", "cantools", "mcap", "numpy", "scipy"):
        metadata[f"version.{package}"] = importlib.metadata.version(package)
    attachments = {"spacecraft.dbc": DBC_PATH, "modelDescription.xml": FMU_SOURCE_DIR / "modelDescription.xml"}
    if s.path:
        attachments["scenario.toml"] = s.path
    recorder = Recorder(out_dir / "run.mcap", metadata, attachments)
    history = History()
    rig_bus, ap_bus, rec_bus = (can.Bus(**config, receive_own_messages=False) for _ in range(3))
    notifier = can.Notifier(rec_bus, [recorder], timeout=0.05)
    node = AutopilotNode(ap_bus, autopilot_config(s))
    node_thread = threading.Thread(target=node.run, name="autopilot", daemon=True)
    node_thread.start()
    faults = FaultInjector(s.sensors.seed, s.faults.frame_loss, s.faults.corrupt_every)

    def on_cycle(sample, voltages, torque):
        history.add(sample, voltages)
        recorder.write_truth(time.time(), sample, voltages, torque)
        crash = s.faults.autopilot_crash_at
        if crash is not None and sample.time >= crash and node_thread.is_alive():
            node.stop()
            node_thread.join()

    started = time.perf_counter()
    try:
        with Plant(fmu, plant_parameters(s), seed=s.sensors.seed, step=s.period) as plant:
            rig = Rig(rig_bus, plant, s.period, lockstep=s.bus.pacing == "lockstep",
                      command_timeout=s.bus.command_timeout, watchdog_cycles=s.bus.watchdog_cycles,
                      external_torque=np.asarray(s.disturbance.torque), faults=faults, on_cycle=on_cycle)
            report = rig.run(cycles, progress=(lambda k: progress(k, cycles)) if progress else None)
            final = plant.sample()
            history.add(final, rig.voltages)
    finally:
        node.stop()
        node_thread.join(timeout=5)
        sent = report.frames_sent + node.sent if "report" in locals() else node.sent
        _drain(recorder, sent)
        notifier.stop()
        recorder.stop()
        for bus in (rig_bus, ap_bus, rec_bus):
            bus.shutdown()
    wall = time.perf_counter() - started
    target = quaternion_from_axis_angle(s.manoeuvre.target_axis, s.manoeuvre.target_angle_deg)
    summary = _summary(s, history, report, node, recorder, wall, target, sent, rig.codec.rejected.total)
    summary["failures"] = failed_criteria(s, summary)
    summary["passed"] = not summary["failures"]
    return RunResult(summary, history, report.events + node.events)


def _drain(recorder: Recorder, expected: int, timeout: float = 10.0) -> None:
    end = time.monotonic() + timeout
    while recorder.frames < expected and time.monotonic() < end:
        time.sleep(0.01)


def _summary(s, history, report, node, recorder, wall, target, sent, rig_rejected) -> dict:
    final_error = rotation_angle(compose(history.beta[-1], conjugate(target)))
    tau = np.abs(np.array(history.tau))
    h0 = node.firmware.h_inertial
    gamma = reduced_attitude(relative_to_target(history.beta[0], target))
    _, gamma_dot = to_transformed(gamma, history.omega[0])
    frames_per_second = sent / max(history.time[-1], s.period)
    return {
        "scenario": s.name,
        "passed": None,
        "terminal_attitude_error_rad": final_error,
        "terminal_rate_error_rad_s": float(np.linalg.norm(history.omega[-1])),
        "max_wheel_torque_nm": float(tau.max()),
        "max_wheel_speed_rad_s": float(np.abs(np.array(history.Omega)).max()),
        "max_wheel_voltage_v": float(np.abs(np.array(history.voltage)).max()),
        "h_inertial": [float(v) for v in h0] if h0 is not None else None,
        "gamma_dot_0": [float(v) for v in gamma_dot],
        "saturation_events": sum("saturated:" in e for e in node.events),
        "replans": node.firmware.replans,
        "final_mode": node.firmware.mode.name,
        "t_final_s": node.firmware.t_final,
        "frames_sent": sent,
        "frames_logged": recorder.frames,
        "frames_rejected": node.codec.rejected.total + rig_rejected,
        "rejected_by_reason": dict(node.codec.rejected.counts),
        "watchdog_trips": report.watchdog_trips,
        "bus_load_percent": 100.0 * frames_per_second * FRAME_BITS_WORST / s.bus.bitrate,
        "sim_time_s": history.time[-1],
        "wall_time_s": wall,
    }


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
