"""Scoring a run from plant truth, with the bench's own quaternion arithmetic (never the firmware's):
the terminal errors, the peaks, the arrival time, and the verdict against the scenario's criteria. A
run that could not have shown anything (no cycle, a dead flight computer, no firmware frame, a state
that is not finite, frames lost) is never a pass."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from hil import quaternion

if TYPE_CHECKING:  # the plotter process unpickles a History: it does not load the scenario models
    from hil.scenario.schema import Scenario

ARRIVAL_DEFAULT = 1e-6  # rad: the arrival threshold when the scenario sets no terminal attitude criterion

@dataclass
class History:
    """The plant's truth at each communication point, kept for the summary and the plots."""

    time: list[float] = field(default_factory=list)
    beta: list[np.ndarray] = field(default_factory=list)
    omega: list[np.ndarray] = field(default_factory=list)
    Omega: list[np.ndarray] = field(default_factory=list)
    tau: list[np.ndarray] = field(default_factory=list)
    voltage: list[np.ndarray] = field(default_factory=list)
    estimation: list[dict] = field(default_factory=list)  # /bench/estimation_error, each cycle the estimator said

    def add(self, sample, voltages: np.ndarray) -> None:
        self.time.append(sample.time)
        self.beta.append(sample.beta)
        self.omega.append(sample.omega)
        self.Omega.append(sample.Omega)
        self.tau.append(sample.tau)
        self.voltage.append(np.array(voltages))

    def attitude_errors(self, target: np.ndarray) -> np.ndarray:
        return quaternion.angle_to(np.array(self.beta), target)


def arrival_time(history: History, target: np.ndarray, threshold: float) -> float | None:
    """The first time after which the attitude error stays below `threshold`; None if it never does."""
    errors = history.attitude_errors(target)
    above = np.flatnonzero(~(errors < threshold))
    if not above.size:
        return history.time[0]
    return history.time[above[-1] + 1] if above[-1] + 1 < len(errors) else None


def arrival_lower_bound(s: Scenario) -> float:
    """A bound from the torque limit alone: the body's momentum |I0 omega(0)| over the largest torque the
    wheel triad gives (sqrt(3) times one wheel's stall torque, along a diagonal), plus the bang-bang
    rest-to-rest slew of the initial angle to the target, 2 sqrt(angle I / tau), about the largest
    principal axis with that torque. Friction and back-EMF only lengthen a real manoeuvre."""
    m = s.motor
    torque = math.sqrt(3) * m.k_m * min(m.i_max * s.faults.driver_current, m.V_bus / m.R)
    I0 = np.asarray(s.spacecraft.I0)
    momentum = float(np.linalg.norm(I0 @ np.asarray(s.initial.omega)))
    angle = float(quaternion.angle_to(s.initial.attitude, s.target))
    return momentum / torque + 2 * math.sqrt(angle * float(np.linalg.eigvalsh(I0).max()) / torque)


def peak(values: list[np.ndarray]) -> float:
    return float(np.abs(np.array(values)).max()) if values else float("nan")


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
    "fixes_rejected_min": ("fixes_rejected", ">="),
}


@dataclass(frozen=True)
class Criterion:
    """One of the scenario's criteria judged on a summary: what it wants, what was measured (None: not
    measured, never met), and the failure's line when it is not met."""

    name: str
    wanted: str
    measured: object
    met: bool
    failure: str


def criteria(s: Scenario, summary: dict) -> list[Criterion]:
    """Every criterion the scenario sets, judged on the summary (the step time's by default: its budget)."""
    judged = []
    for name, (key, op) in CRITERIA.items():
        limit = getattr(s.criteria, name)
        if limit is None:
            continue
        value = summary[key]
        met = value is not None and (value <= limit if op == "<=" else value >= limit)
        shown = "none" if value is None else f"{value:.6g}"
        judged.append(Criterion(name, f"{op} {limit:.6g}", value, met, f"{key} = {shown}, wanted {op} {limit:.6g}"))
    if s.criteria.final_mode is not None:
        mode = summary["final_mode"]
        judged.append(Criterion("final_mode", s.criteria.final_mode, mode, mode == s.criteria.final_mode,
                                f"final_mode = {mode}, wanted {s.criteria.final_mode}"))
    limit = s.criteria.max_firmware_step_ms or summary["firmware_step_budget_ms"]  # default: the step's budget
    step = summary["firmware_step_ms"]
    if limit is not None and step is not None:
        judged.append(Criterion("max_firmware_step_ms", f"<= {limit:.4g}", step[2], step[2] <= limit,
                                f"firmware_step_ms max = {step[2]:.4g} (thread CPU time), wanted <= {limit:.4g}"))
    return judged


def failed_criteria(s: Scenario, summary: dict) -> list[str]:
    return [c.failure for c in criteria(s, summary) if not c.met]


def honest(summary: dict) -> list[str]:
    """What makes a run unable to pass whatever its criteria say."""
    problems = []
    if not summary["cycles"]:
        problems.append("the run had no control cycle")
    if summary["autopilot_died"]:
        problems.append(f"the flight computer died: {summary['autopilot_died']}")
    if not summary["frames_from_autopilot"]:
        problems.append("the flight computer sent no frame")
    finite = [summary[k] for k in ("terminal_attitude_error_rad", "terminal_rate_error_rad_s", "max_wheel_torque_nm",
                                   "max_wheel_speed_rad_s")]
    if not all(np.isfinite(v) for v in finite):
        problems.append("the plant state is not finite")
    if summary["frames_logged"] < summary["frames_sent"]:
        problems.append(f"frames lost: {summary['frames_sent']} sent by the bench's nodes, "
                        f"{summary['frames_logged']} logged")
    return problems
