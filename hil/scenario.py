"""Scenario files (TOML) loaded into typed objects; every error names the file and the field."""

from __future__ import annotations

import dataclasses
import math
import tomllib
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from firmware_model.attitude import reduced_attitude, relative_to_target
from firmware_model.linearization import to_transformed
from firmware_model.terminal import singularity_test


class ScenarioError(ValueError):
    """A scenario file that cannot be run; the message names the file and the field."""


@dataclass(frozen=True)
class Spacecraft:
    I0: list[list[float]] = field(default_factory=lambda: [[87.212, -0.2237, -0.2237], [-0.2237, 86.067, -0.2237],
                                                           [-0.2237, -0.2237, 114.562]])
    IA: float = 0.05


@dataclass(frozen=True)
class Motor:
    k_m: float = 0.04
    R: float = 2.0
    i_max: float = 5.0
    V_bus: float = 28.0
    Omega_max: float = 628.3185307179587
    friction_coulomb: float = 0.0
    friction_viscous: float = 0.0


@dataclass(frozen=True)
class Initial:
    quaternion: list[float] | None = None
    axis: list[float] | None = None
    angle_deg: float | None = None
    omega: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    Omega: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass(frozen=True)
class Waypoint:
    time: float
    axis: list[float]
    angle_deg: float


@dataclass(frozen=True)
class Manoeuvre:
    t_final: float
    target_axis: list[float] = field(default_factory=lambda: [1.0, 0.0, 0.0])
    target_angle_deg: float = 0.0
    waypoints: list[Waypoint] = field(default_factory=list)


@dataclass(frozen=True)
class Autopilot:
    rate_hz: float = 10.0
    guidance: str = "discrete"
    regulator: bool = False
    saturation_reset: bool = True
    fallback: bool = True
    min_gamma0: float = 0.1
    inertia_scale: float = 1.0  # the firmware's I0 is the true one times this: a model error


@dataclass(frozen=True)
class Sensors:
    seed: int = 1
    gyro_noise_density: float = 0.0
    gyro_bias: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    gyro_bias_random_walk: float = 0.0
    gyro_quantum: float = 0.0
    tach_resolution: float = 0.0
    st_noise: float = 0.0
    st_rate: float = 0.0


@dataclass(frozen=True)
class Disturbance:
    torque: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass(frozen=True)
class Faults:
    frame_loss: float = 0.0  # probability that a sensor frame is dropped
    corrupt_every: int = 0  # every n-th cycle a corrupted, a truncated, a stale and an unknown frame are injected
    autopilot_crash_at: float | None = None  # s
    command_delay_cycles: int = 0  # the wheel driver applies each command this many cycles after it arrives


@dataclass(frozen=True)
class Bus:
    mode: str = "virtual"  # virtual | processes | INTERFACE:CHANNEL
    bitrate: int = 1_000_000
    pacing: str = "lockstep"  # lockstep | realtime
    command_timeout: float = 2.0  # s the rig waits for a command in lock-step
    watchdog_cycles: int = 3


@dataclass(frozen=True)
class PassCriteria:
    terminal_attitude_error_rad: float | None = None
    terminal_rate_error_rad_s: float | None = None
    max_wheel_torque_nm: float | None = None
    max_wheel_speed_rad_s: float | None = None
    max_bus_load_percent: float | None = None
    max_replans: int | None = None
    min_replans: int | None = None
    final_mode: str | None = None
    frames_rejected_min: int | None = None
    watchdog_trips_min: int | None = None


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    duration: float
    manoeuvre: Manoeuvre
    spacecraft: Spacecraft = field(default_factory=Spacecraft)
    motor: Motor = field(default_factory=Motor)
    initial: Initial = field(default_factory=Initial)
    autopilot: Autopilot = field(default_factory=Autopilot)
    sensors: Sensors = field(default_factory=Sensors)
    disturbance: Disturbance = field(default_factory=Disturbance)
    faults: Faults = field(default_factory=Faults)
    bus: Bus = field(default_factory=Bus)
    criteria: PassCriteria = field(default_factory=PassCriteria)
    path: Path | None = None

    @property
    def period(self) -> float:
        return 1.0 / self.autopilot.rate_hz


def quaternion_from_axis_angle(axis: list[float], angle_deg: float) -> np.ndarray:
    """Scalar-first quaternion of a rotation by angle about axis (Eq. 5)."""
    e = np.asarray(axis, dtype=float)
    half = math.radians(angle_deg) / 2
    return np.concatenate([[math.cos(half)], math.sin(half) * e / np.linalg.norm(e)])


def initial_quaternion(initial: Initial) -> np.ndarray:
    if initial.quaternion is not None:
        q = np.asarray(initial.quaternion, dtype=float)
        return q / np.linalg.norm(q)
    if initial.axis is not None and initial.angle_deg is not None:
        return quaternion_from_axis_angle(initial.axis, initial.angle_deg)
    return np.array([1.0, 0.0, 0.0, 0.0])


def _build(cls, data: object, where: str, source: str):
    """Instantiate dataclass `cls` from a TOML table, type-checking every field."""
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: [{where}] must be a table")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.name != "path"}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ScenarioError(f"{source}: unknown key {where + '.' if where else ''}{unknown[0]} "
                            f"(expected one of: {', '.join(sorted(fields))})")
    values = {}
    for name, f in fields.items():
        key = f"{where}.{name}" if where else name
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ScenarioError(f"{source}: missing field {key}")
            continue
        values[name] = _convert(hints[name], data[name], key, source)
    return cls(**values)


def _convert(hint, value, key: str, source: str):
    origin = typing.get_origin(hint)
    if origin in (types.UnionType, typing.Union):
        options = [a for a in typing.get_args(hint) if a is not type(None)]
        return _convert(options[0], value, key, source)
    if dataclasses.is_dataclass(hint):
        return _build(hint, value, key, source)
    if origin is list:
        (item,) = typing.get_args(hint)
        if not isinstance(value, list):
            raise ScenarioError(f"{source}: {key} must be a list, got {type(value).__name__}")
        return [_convert(item, v, f"{key}[{i}]", source) for i, v in enumerate(value)]
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise ScenarioError(f"{source}: {key} must be a finite number, got {value!r}")
        return float(value)
    if hint is int or hint is bool or hint is str:
        if type(value) is not hint:
            raise ScenarioError(f"{source}: {key} must be {hint.__name__}, got {value!r}")
        return value
    raise AssertionError(f"unsupported field type {hint}")


def _require(condition: bool, source: str, message: str) -> None:
    if not condition:
        raise ScenarioError(f"{source}: {message}")


def _validate(s: Scenario, source: str) -> None:
    I0 = np.asarray(s.spacecraft.I0, dtype=float)
    _require(I0.shape == (3, 3), source, "spacecraft.I0 must be a 3x3 matrix")
    _require(np.allclose(I0, I0.T, rtol=0, atol=1e-12 * np.trace(I0)), source, "spacecraft.I0 must be symmetric")
    _require(bool(np.all(np.linalg.eigvalsh(I0) > 0)), source, "spacecraft.I0 must be positive definite")
    _require(s.spacecraft.IA > 0, source, "spacecraft.IA must be positive")
    _require(bool(np.all(np.linalg.eigvalsh(I0 - s.spacecraft.IA * np.eye(3)) > 0)), source,
             "spacecraft.IA leaves I0 - IA not positive definite")
    for name in ("k_m", "R", "i_max", "V_bus", "Omega_max"):
        _require(getattr(s.motor, name) > 0, source, f"motor.{name} must be positive")
    for name in ("omega", "Omega"):
        _require(len(getattr(s.initial, name)) == 3, source, f"initial.{name} must have 3 components")
    if s.initial.quaternion is not None:
        _require(len(s.initial.quaternion) == 4 and np.linalg.norm(s.initial.quaternion) > 0, source,
                 "initial.quaternion must have 4 components, not all zero")
    _require(s.manoeuvre.t_final > 0, source, "manoeuvre.t_final must be positive")
    _require(s.duration > 0, source, "duration must be positive")
    _require(s.autopilot.rate_hz > 0, source, "autopilot.rate_hz must be positive")
    _require(s.autopilot.guidance in ("open_loop", "discrete"), source,
             f"autopilot.guidance must be 'open_loop' or 'discrete', got {s.autopilot.guidance!r}")
    _require(s.bus.pacing in ("lockstep", "realtime"), source,
             f"bus.pacing must be 'lockstep' or 'realtime', got {s.bus.pacing!r}")
    _require(0 <= s.faults.frame_loss < 1, source, "faults.frame_loss must be in [0, 1)")
    _require(s.faults.command_delay_cycles >= 0, source, "faults.command_delay_cycles must not be negative")
    if not s.manoeuvre.waypoints and not s.autopilot.fallback:
        _require_appendix_c(s, source)


def _require_appendix_c(s: Scenario, source: str) -> None:
    """A terminal slew without a fallback must pass the singularity test of Appendix C."""
    target = quaternion_from_axis_angle(s.manoeuvre.target_axis, s.manoeuvre.target_angle_deg)
    gamma = reduced_attitude(relative_to_target(initial_quaternion(s.initial), target))
    _, gamma_dot = to_transformed(gamma, np.asarray(s.initial.omega, dtype=float))
    report = singularity_test(gamma, gamma_dot, 0.0, s.manoeuvre.t_final)
    _require(report.safe(s.autopilot.min_gamma0), source,
             f"initial.omega: Appendix C rejects the direct slew (gamma0 falls to {report.min_gamma0:.3g}, "
             f"below autopilot.min_gamma0 = {s.autopilot.min_gamma0}) and autopilot.fallback is false")


def load_scenario(path: str | Path) -> Scenario:
    path = Path(path)
    source = str(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError as error:
        raise ScenarioError(f"{source}: no such file") from error
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(f"{source}: not valid TOML: {error}") from error
    data.setdefault("name", path.stem)
    data.setdefault("description", "")
    scenario = _build(Scenario, data, "", source)
    _validate(scenario, source)
    return dataclasses.replace(scenario, path=path)
