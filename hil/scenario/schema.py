"""The schema of a scenario file: typed, frozen sections (pydantic), each field with the bounds that
follow from the ICD (what its frames can carry) and the physics. Defaults of the plant's parameters are
the FMU's own start values (modelDescription.xml)."""

from __future__ import annotations

import functools
import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from importlib.resources import files
from typing import Annotated, Any, Literal

import can
import numpy as np
from pydantic import BaseModel, Field, Strict, field_validator, model_validator

from hil import quaternion
from hil.errors import BadInputError
from hil.icd.bus import BusChoice, parse_bus
from hil.icd.database import mode_numbers
from hil.scenario.fields import (
    Angle,
    BodyRate,
    Count,
    Flag,
    GyroBias,
    NonNegative,
    Real,
    Section,
    Text,
    Time,
    Torque,
    Vector,
    WheelRate,
)
from hil.scenario.limits import PERIOD_LIMIT, SEED_LIMIT, TACH_LIMIT, VOLTAGE_LIMIT
from hil.scenario.messages import ScenarioError, validated
from hil.scenario.timeline import Requirement, TimelineEntry, check_timeline

LOCKSTEP: Literal["lockstep"] = "lockstep"  # how the bus is paced: in step with the simulation
REALTIME: Literal["realtime"] = "realtime"  # or with the wall clock


@functools.cache
def plant_defaults() -> dict[str, float]:
    """Start values of the FMU's parameters, by name (modelDescription.xml)."""
    root = ET.parse(str(files("hil.plant.fmu") / "modelDescription.xml")).getroot()
    return {v.get("name", ""): float(next(iter(v)).get("start") or "nan") for v in root.iter("ScalarVariable")
            if v.get("causality") == "parameter"}


def _default(name: str) -> Any:
    return Field(default_factory=lambda: plant_defaults()[name])


def _default_inertia() -> tuple[Vector, Vector, Vector]:
    d = plant_defaults()
    row = [(d[f"I0[{i},1]"], d[f"I0[{i},2]"], d[f"I0[{i},3]"]) for i in (1, 2, 3)]
    return row[0], row[1], row[2]


class Spacecraft(Section):
    I0: tuple[Vector, Vector, Vector] = Field(default_factory=lambda: _default_inertia())
    IA: Annotated[Real, Field(gt=0, le=1e3)] = _default("IA[1]")

    @model_validator(mode="after")
    def _physical(self) -> Spacecraft:
        check_inertia(np.asarray(self.I0), self.IA, "I0", "IA")
        return self


def check_inertia(I0: np.ndarray, IA: float, field: str, blamed_for_IA: str) -> None:
    """A body's inertia: symmetric, positive definite, bounded, and I0 - IA positive definite (Eq. 4; the
    field `blamed_for_IA` is named when that fails)."""
    if not np.allclose(I0, I0.T, rtol=0, atol=1e-12 * abs(np.trace(I0))):
        raise ValueError(f"{field}: must be symmetric")
    moments = np.linalg.eigvalsh(I0)
    if not moments.min() > 0:
        raise ValueError(f"{field}: must be positive definite")
    if moments.max() > 1e9:
        raise ValueError(f"{field}: principal moments up to 1e9 kg m2, got {moments.max():.3g}")
    if not np.linalg.eigvalsh(I0 - IA * np.eye(3)).min() > 0:
        raise ValueError(f"{blamed_for_IA}: leaves I0 - IA not positive definite (Eq. 4 needs it)")


class Motor(Section):
    k_m: Annotated[Real, Field(gt=0, le=100)] = _default("k_m")
    R: Annotated[Real, Field(gt=0, le=1e4)] = _default("R")
    i_max: Annotated[Real, Field(gt=0, le=1e3)] = _default("i_max")
    V_bus: Annotated[Real, Field(gt=0, le=VOLTAGE_LIMIT)] = _default("V_bus")
    Omega_max: Annotated[Real, Field(gt=0, le=TACH_LIMIT)] = _default("Omega_max")
    friction_coulomb: Annotated[Real, Field(ge=0, le=10)] = _default("friction_coulomb")
    friction_viscous: Annotated[Real, Field(ge=0, le=10)] = _default("friction_viscous")
    friction_speed: Annotated[Real, Field(gt=0, le=1e3)] = _default("friction_speed")


class Initial(Section):
    quaternion: tuple[Real, Real, Real, Real] | None = None
    axis: Vector | None = None
    angle_deg: Angle | None = None
    omega: tuple[BodyRate, BodyRate, BodyRate] = (0.0, 0.0, 0.0)
    Omega: tuple[WheelRate, WheelRate, WheelRate] = (0.0, 0.0, 0.0)

    @model_validator(mode="after")
    def _one_attitude(self) -> Initial:
        if self.quaternion is not None:
            if self.axis is not None or self.angle_deg is not None:
                raise ValueError("quaternion: give either quaternion or axis and angle_deg, not both")
            if not np.linalg.norm(self.quaternion) > 1e-9:
                raise ValueError("quaternion: must not be all zero")
        elif (self.axis is None) != (self.angle_deg is None):
            raise ValueError("axis: axis and angle_deg go together")
        elif self.axis is not None and not np.linalg.norm(self.axis) > 1e-9:
            raise ValueError("axis: must not be the zero vector")
        return self

    @property
    def attitude(self) -> np.ndarray:
        if self.quaternion is not None:
            return quaternion.normalized(self.quaternion)
        if self.axis is not None and self.angle_deg is not None:
            return quaternion.from_axis_angle(self.axis, self.angle_deg)
        return np.array([1.0, 0.0, 0.0, 0.0])


class Waypoint(Section):
    time: Time
    axis: Vector
    angle_deg: Angle

    @field_validator("axis")
    @classmethod
    def _axis(cls, axis: tuple[float, float, float]) -> tuple[float, float, float]:
        if not np.linalg.norm(axis) > 1e-9:
            raise ValueError("must not be the zero vector")
        return axis

    @property
    def attitude(self) -> np.ndarray:
        return quaternion.from_axis_angle(self.axis, self.angle_deg)


class Manoeuvre(Section):
    t_final: Time
    target_axis: Vector = (1.0, 0.0, 0.0)
    target_angle_deg: Angle = 0.0
    waypoints: tuple[Waypoint, ...] = ()

    @model_validator(mode="after")
    def _consistent(self) -> Manoeuvre:
        if not np.linalg.norm(self.target_axis) > 1e-9:
            raise ValueError("target_axis: must not be the zero vector")
        times = [w.time for w in self.waypoints]
        if times != sorted(set(times)) or (times and times[-1] >= self.t_final):
            raise ValueError("waypoints: times must increase and come before t_final")
        return self


class Autopilot(Section):
    rate_hz: Annotated[Real, Field(ge=1.0 / PERIOD_LIMIT, le=1000.0)] = 10.0
    guidance: Literal["open_loop", "discrete"] = "discrete"
    regulator: Flag = False
    saturation_reset: Flag = True
    fallback: Flag = True
    min_gamma0: Annotated[Real, Field(gt=0, le=0.99)] = 0.1
    I0: tuple[Vector, Vector, Vector] | None = None  # the firmware's belief of I0; default the true one
    inertia_scale: Annotated[Real, Field(ge=0.5, le=2.0)] = 1.0  # the firmware's I0 is its belief times this
    step_budget_ms: Annotated[Real, Field(gt=0, le=102.3)] | None = None  # a control step's; default 20 % of the period


class Sensors(Section):
    seed: Annotated[int, Strict(), Field(ge=0, le=SEED_LIMIT)] = 1
    gyro_noise_density: Annotated[Real, Field(ge=0, le=1)] = _default("gyro_noise_density")
    gyro_bias: tuple[GyroBias, GyroBias, GyroBias] = (0.0, 0.0, 0.0)
    gyro_bias_random_walk: Annotated[Real, Field(ge=0, le=1)] = _default("gyro_bias_random_walk")
    gyro_quantum: Annotated[Real, Field(ge=0, le=0.1)] = _default("gyro_quantum")
    tach_resolution: Annotated[Real, Field(ge=0, le=10)] = _default("tach_resolution")
    st_noise: Annotated[Real, Field(ge=0, le=3600)] = _default("st_noise")
    st_rate: Annotated[Real, Field(ge=0, le=1000)] = _default("st_rate")
    st_latency: Annotated[Real, Field(ge=0, le=10)] = _default("st_latency")  # s, exposure to delivery
    st_latency_jitter: Annotated[Real, Field(ge=0, le=10)] = _default("st_latency_jitter")  # s, uniform +-

    @model_validator(mode="after")
    def _jitter_within_latency(self) -> Sensors:
        if self.st_latency_jitter > self.st_latency:
            raise ValueError(f"st_latency_jitter ({self.st_latency_jitter:g} s) must not exceed st_latency "
                             f"({self.st_latency:g} s): a fix is never out before its exposure")
        return self


class Estimator(Section):
    """The firmware's belief of its sensors, its gyro-stellar filter's tuning; the defaults are the
    firmware's own (firmware_model.config.DEFAULT_BELIEF: the bench's ideal sensors). Not read from
    [sensors]: a knowledge error is a test."""

    gyro_noise_density: Annotated[Real, Field(gt=0, le=1)] = 1e-3
    gyro_bias_random_walk: Annotated[Real, Field(gt=0, le=1)] = 1e-9
    st_noise: Annotated[Real, Field(gt=0, le=3600)] = 0.012
    bias_sigma: Annotated[Real, Field(gt=0, le=1)] = 1e-7
    gate: Annotated[Real, Field(gt=0, le=1e6)] = 21.1075
    time_tagged: Flag = True  # each fix taken at its time tag (ATTITUDE_TAG); false: as of the cycle it arrives in
    fix_history: Annotated[Real, Field(ge=0, le=60)] = 1.0  # s of states kept for late fixes
    # rad/s^2/sqrt(Hz): the LQG hold's belief of the unmodelled acceleration; 0 (the default) feeds the hold the
    # filter's estimate as it is
    hold_acceleration_density: Annotated[Real, Field(ge=0, le=10)] = 0.0


class Disturbance(Section):
    torque: tuple[Torque, Torque, Torque] = (0.0, 0.0, 0.0)


class StarTrackerOutage(Section):
    start: NonNegative  # s
    duration: Annotated[Real, Field(gt=0, le=1e7)]  # s


class StarTrackerOutlier(Section):
    time: NonNegative  # s: the first fix from then on is wrong
    angle_deg: Annotated[Real, Field(gt=0, le=180)]  # its error, about the body's x axis


class Faults(Section):
    frame_loss: Annotated[Real, Field(ge=0, lt=1)] = 0.0  # a sensor frame's chance of loss
    corrupt_every: Count = 0  # every n-th cycle four frames a receiver must reject
    autopilot_crash_at: NonNegative | None = None  # s
    command_delay_cycles: Annotated[int, Strict(), Field(ge=0, le=10_000)] = 0  # the driver applies commands late
    driver_current: Annotated[Real, Field(gt=0, le=1)] = 1.0  # of motor.i_max a degraded driver gives; unknown to
    # the firmware, which plans with motor.i_max
    st_outage: StarTrackerOutage | None = None  # no star-tracker fix from start for duration
    st_outlier: StarTrackerOutlier | None = None  # one wrong but well-formed fix


class Bus(Section):
    mode: Text = "virtual"  # virtual | processes | INTERFACE:CHANNEL
    bitrate: Annotated[int, Strict(), Field(ge=10_000, le=1_000_000)] = 1_000_000
    pacing: Literal["lockstep", "realtime"] = LOCKSTEP
    command_timeout: Annotated[Real, Field(gt=0, le=60)] = 2.0  # s the rig waits in lock-step
    watchdog_cycles: Annotated[int, Strict(), Field(ge=1, le=1000)] = 3

    @field_validator("mode")
    @classmethod
    def _mode(cls, mode: str) -> str:
        try:
            parse_bus(mode)
        except BadInputError:
            raise ValueError(f"must be virtual, processes or INTERFACE:CHANNEL with INTERFACE one of python-can's "
                             f"({', '.join(sorted(can.VALID_INTERFACES))}), got {mode!r}") from None
        return mode

    @property
    def choice(self) -> BusChoice:
        return parse_bus(self.mode)


MODES = tuple(mode_numbers())


class PassCriteria(Section):
    terminal_attitude_error_rad: NonNegative | None = None
    terminal_rate_error_rad_s: NonNegative | None = None
    max_wheel_torque_nm: NonNegative | None = None
    max_wheel_speed_rad_s: NonNegative | None = None
    max_bus_load_percent: NonNegative | None = None
    max_replans: Count | None = None
    min_replans: Count | None = None
    final_mode: Literal[MODES] | None = None  # type: ignore[valid-type]
    frames_rejected_min: Count | None = None
    watchdog_trips_min: Count | None = None
    fixes_rejected_min: Count | None = None
    max_firmware_step_ms: Annotated[Real, Field(gt=0)] | None = None  # thread CPU time; default: the step budget


NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}")
FIELD_UNITS = {  # the unit of every number a scenario holds, by dotted field (a vector's: each component's)
    "duration": "s", "stop_after_hold_s": "s",
    "manoeuvre.t_final": "s", "manoeuvre.target_axis": "1", "manoeuvre.target_angle_deg": "deg",
    "spacecraft.I0": "kg m2", "spacecraft.IA": "kg m2",
    "motor.k_m": "N m/A", "motor.R": "ohm", "motor.i_max": "A", "motor.V_bus": "V", "motor.Omega_max": "rad/s",
    "motor.friction_coulomb": "N m", "motor.friction_viscous": "N m s/rad", "motor.friction_speed": "rad/s",
    "initial.quaternion": "1", "initial.axis": "1", "initial.angle_deg": "deg", "initial.omega": "rad/s",
    "initial.Omega": "rad/s",
    "autopilot.rate_hz": "Hz", "autopilot.min_gamma0": "1", "autopilot.I0": "kg m2", "autopilot.inertia_scale": "1",
    "sensors.seed": "1", "sensors.gyro_noise_density": "rad/s/sqrt(Hz)", "sensors.gyro_bias": "rad/s",
    "sensors.gyro_bias_random_walk": "rad/s/sqrt(s)", "sensors.gyro_quantum": "rad/s",
    "sensors.tach_resolution": "rad/s", "sensors.st_noise": "arcsec", "sensors.st_rate": "Hz",
    "sensors.st_latency": "s", "sensors.st_latency_jitter": "s", "estimator.fix_history": "s",
    "estimator.gyro_noise_density": "rad/s/sqrt(Hz)", "estimator.gyro_bias_random_walk": "rad/s/sqrt(s)",
    "estimator.st_noise": "arcsec", "estimator.bias_sigma": "rad/s", "estimator.gate": "1",
    "estimator.hold_acceleration_density": "rad/s^2/sqrt(Hz)",
    "disturbance.torque": "N m",
    "faults.frame_loss": "1", "faults.corrupt_every": "cycles", "faults.autopilot_crash_at": "s",
    "faults.command_delay_cycles": "cycles", "faults.driver_current": "1",
    "faults.st_outage.start": "s", "faults.st_outage.duration": "s", "faults.st_outlier.time": "s",
    "faults.st_outlier.angle_deg": "deg",
    "bus.bitrate": "bit/s", "bus.command_timeout": "s", "bus.watchdog_cycles": "cycles",
    "criteria.terminal_attitude_error_rad": "rad", "criteria.terminal_rate_error_rad_s": "rad/s",
    "criteria.max_wheel_torque_nm": "N m", "criteria.max_wheel_speed_rad_s": "rad/s",
    "criteria.max_bus_load_percent": "%", "criteria.max_replans": "count", "criteria.min_replans": "count",
    "criteria.frames_rejected_min": "count", "criteria.watchdog_trips_min": "count",
    "criteria.fixes_rejected_min": "count",
    "criteria.max_firmware_step_ms": "ms", "autopilot.step_budget_ms": "ms",
}


def field_unit(column: str) -> str | None:
    """The unit of a scenario field or of a table column made from one (`initial.omega[2]`)."""
    return FIELD_UNITS.get(column.split("[", 1)[0])


class Scenario(Section):
    name: Text
    description: Text = ""
    duration: Annotated[Real, Field(gt=0, le=1e7)]  # s; the run-length limit (HIL_MAX_CYCLES) bounds it further
    stop_after_hold_s: Annotated[Real, Field(gt=0)] | None = None  # end this long after the firmware says HOLD
    manoeuvre: Manoeuvre
    spacecraft: Spacecraft = Field(default_factory=Spacecraft)
    motor: Motor = Field(default_factory=Motor)
    initial: Initial = Field(default_factory=Initial)
    autopilot: Autopilot = Field(default_factory=Autopilot)
    sensors: Sensors = Field(default_factory=Sensors)
    estimator: Estimator = Field(default_factory=Estimator)
    disturbance: Disturbance = Field(default_factory=Disturbance)
    faults: Faults = Field(default_factory=Faults)
    bus: Bus = Field(default_factory=Bus)
    criteria: PassCriteria = Field(default_factory=PassCriteria)
    timeline: tuple[TimelineEntry, ...] = ()  # telecommands and faults at their times
    requirement: tuple[Requirement, ...] = ()  # numbered requirements judged over windows

    @field_validator("name")
    @classmethod
    def _name(cls, name: str) -> str:
        if not NAME.fullmatch(name):
            raise ValueError("must be letters, digits, '_', '.' or '-' (it names the run's directory), "
                             f"got {name!r}")
        return name

    @model_validator(mode="after")
    def _wheels_reach(self) -> Scenario:
        if max(abs(w) for w in self.initial.Omega) > self.motor.Omega_max:
            raise ValueError("initial.Omega: a wheel starts beyond motor.Omega_max")
        if self.autopilot.I0 is not None:
            check_inertia(np.asarray(self.autopilot.I0), self.spacecraft.IA, "autopilot.I0", "autopilot.I0")
        check_timeline(self.timeline, self.requirement, self.duration)
        if self.faults.autopilot_crash_at is not None and any(e.fault == "crash" for e in self.timeline):
            raise ValueError("timeline: a crash is given both here and as faults.autopilot_crash_at")
        return self

    @property
    def period(self) -> float:
        """The control period, a whole number of microseconds (what SYNC carries)."""
        return round(1e6 / self.autopilot.rate_hz) / 1e6

    @property
    def cycles(self) -> int:
        return max(1, round(self.duration / self.period))

    @property
    def target(self) -> np.ndarray:
        return quaternion.from_axis_angle(self.manoeuvre.target_axis, self.manoeuvre.target_angle_deg)

    def with_values(self, values: Mapping[str, object], source: str = "") -> Scenario:
        """A copy with fields set by dotted name (`motor.k_m`, `initial.omega`), validated afresh."""
        data = self.model_dump()
        for dotted, value in values.items():
            *parents, leaf = dotted.split(".")
            table = data
            for key in parents:
                if not isinstance(table.get(key), dict):
                    raise ScenarioError(f"{source or self.name}: no field {dotted}")
                table = table[key]
            if leaf not in table:
                raise ScenarioError(f"{source or self.name}: no field {dotted}")
            table[leaf] = value
        return parse_scenario(data, source or self.name)


def field_value(s: Scenario, dotted: str, source: str = "") -> Any:
    """A scenario's field by dotted name (`motor.k_m`); ScenarioError when it has none."""
    value: Any = s
    for part in dotted.split("."):
        if not isinstance(value, BaseModel) or part not in type(value).model_fields:
            raise ScenarioError(f"{source or s.name}: a scenario has no field {dotted}")
        value = getattr(value, part)
    return value


def parse_scenario(data: Mapping[str, Any], source: str) -> Scenario:
    """A scenario from a TOML table (or its JSON twin); ScenarioError naming `source` and the field."""
    return validated(Scenario, data, source)
