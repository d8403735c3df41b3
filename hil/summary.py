"""The run summary's schema: every key of summary.json once, with its unit, the label a person reads it
by, whether the machine decides it rather than the flight (shown, never compared between runs of the
same case), whether it is the verdict, and how it is reported. The runner, the scoring, the comparison,
the campaigns, their plots and the CLI read it: a new metric is one entry here and the code that
measures it."""

from __future__ import annotations

import enum
from dataclasses import dataclass

TEXT, COUNT = "text", "count"
NOT_MEASURED = "not_measured"  # the keys this run could not measure (a flight computer seen only on the bus)


class Shape(enum.Enum):
    VALUE = "value"  # a number, a flag or a text
    VECTOR = "vector"  # one number an axis
    SPREAD = "spread"  # p50, p99 and max over the run
    COUNTS = "counts"  # a count by name
    BY_ID = "by id"  # a value per requirement, by its id
    RECORDS = "records"  # a record per requirement: its verdict, worst value and when, its windows


@dataclass(frozen=True)
class Key:
    unit: str
    label: str = ""  # how a table or a plot names it; empty: the key itself
    shape: Shape = Shape.VALUE
    machine: bool = False  # measures the machine (wall time, step times): differs between runs of one case
    verdict: bool = False  # the verdict itself, which follows from the criteria (timing's among them)
    flight: bool = False  # the flight computer's account of itself: one seen only on the bus cannot give it
    campaign: bool = False  # a campaign gives its percentiles
    plotted: bool = False  # and plots it against the case
    estimator: bool = False  # the estimator's consistency against plant truth (a table of its own in the report)


SPREAD, VECTOR = Shape.SPREAD, Shape.VECTOR
KEYS: dict[str, Key] = {
    "scenario": Key(TEXT),
    "passed": Key("true/false", verdict=True),
    "status": Key(TEXT, verdict=True),
    "terminal_attitude_error_rad": Key("rad", "terminal attitude error", campaign=True, plotted=True),
    "terminal_rate_error_rad_s": Key("rad/s", "terminal rate error", campaign=True, plotted=True),
    "max_wheel_torque_nm": Key("N m", "peak wheel torque", campaign=True, plotted=True),
    "max_wheel_speed_rad_s": Key("rad/s", "peak wheel speed", campaign=True),
    "max_wheel_voltage_v": Key("V"),
    "arrival_time_s": Key("s", "arrival time", campaign=True, plotted=True),
    "planned_arrival_s": Key("s"), "arrival_lower_bound_s": Key("s"), "detumble_time_s": Key("s"),
    "h_inertial": Key("N m s", shape=VECTOR, flight=True), "gamma_dot_0": Key("1/s", shape=VECTOR),
    "saturation_events": Key(COUNT, flight=True), "replans": Key(COUNT), "final_mode": Key(TEXT), "t_final_s": Key("s"),
    "cycles": Key(COUNT), "frames_sent": Key(COUNT), "frames_logged": Key(COUNT), "frames_foreign": Key(COUNT),
    "frames_from_autopilot": Key(COUNT), "frames_received_by_autopilot": Key(COUNT, flight=True),
    "frames_received_by_rig": Key(COUNT), "frames_rejected": Key(COUNT),
    "rejected_by_reason": Key(COUNT, shape=Shape.COUNTS, flight=True), "watchdog_trips": Key(COUNT),
    "sensor_saturated_cycles": Key(COUNT), "autopilot_died": Key(TEXT), "autopilot_crashed_at_s": Key("s"),
    "bus_load_percent": Key("%"), "sim_time_s": Key("s"),
    "wall_time_s": Key("s", machine=True), "real_time_factor": Key("1", machine=True),
    "firmware_step_ms": Key("ms", "control step, thread CPU", SPREAD, machine=True),
    "firmware_step_wall_ms": Key("ms", "control step, wall", SPREAD, machine=True),
    "command_latency_ms_p50_p99_max": Key("ms", "command latency", SPREAD, machine=True),
    "cycle_jitter_ms_p50_p99_max": Key("ms", "cycle jitter", SPREAD, machine=True),
    "deadline_misses": Key(COUNT, machine=True), "arrival_ratio": Key("1"),
    "failures": Key(TEXT, verdict=True),
    "firmware_step_budget_ms": Key("ms"), "firmware_overruns": Key(COUNT, machine=True),
    "estimation_error_rad": Key("rad", shape=SPREAD, estimator=True), "nees_mean": Key("1", estimator=True),
    "gyro_bias_error_rad_s": Key("rad/s", shape=VECTOR, estimator=True),
    "gyro_bias_within_3sigma": Key("true/false", estimator=True), "fixes_rejected": Key(COUNT, estimator=True),
    "requirements": Key(TEXT, shape=Shape.RECORDS),
    "requirement_verdicts": Key(TEXT, "requirement", shape=Shape.BY_ID),
    NOT_MEASURED: Key(TEXT),
}
UNITS = {name: key.unit for name, key in KEYS.items()}
MACHINE = frozenset(name for name, key in KEYS.items() if key.machine)
VERDICT = tuple(name for name, key in KEYS.items() if key.verdict)
UNCOMPARED = MACHINE | set(VERDICT)  # shown beside a comparison, never held against it
FLIGHT = tuple(name for name, key in KEYS.items() if key.flight)
CAMPAIGN = tuple(name for name, key in KEYS.items() if key.campaign)
PLOTTED = tuple(name for name, key in KEYS.items() if key.plotted)
TIMING = tuple(name for name, key in KEYS.items() if key.machine and key.shape == SPREAD)  # a run's timing table
ESTIMATOR = tuple(name for name, key in KEYS.items() if key.estimator)


def base(column: str) -> str:
    """The summary key a table column or a leaf of a summary stands for (`h_inertial[2]`,
    `rejected_by_reason.crc`)."""
    return column.split("[", 1)[0].split(".", 1)[0]


def unit_of(column: str) -> str | None:
    """The unit of a summary key or of a column made from one; None for a name no summary has."""
    key = KEYS.get(base(column))
    return None if key is None else key.unit


def label(name: str) -> str:
    """A key as a person reads it, with its unit."""
    key = KEYS[name]
    return f"{key.label or name} ({key.unit})"
