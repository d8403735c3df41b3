"""SAFE's part of the mode machine: its law's state from its first estimate (firmware_model.safe), the
events that say what it does and why, and its retries of the manoeuvre (from rest on a cadence, while a
tumbling start coasts, or once the sensors are back), with what it remembers across entries."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from firmware_model.config import AutopilotConfig
from firmware_model.estimator import Estimate
from firmware_model.modes import Mode, Waiting
from firmware_model.planner import StorageExceededError
from firmware_model.safe import Phase, SafeMode, coast_rate_bound

if TYPE_CHECKING:
    from firmware_model.autopilot import Autopilot, Step

STORAGE_CHANGE = 1e-3  # a storage refusal is tried again once an external torque changed |h| by this fraction


class SafeHandler:
    def __init__(self, config: AutopilotConfig) -> None:
        self.config = config
        self.state: SafeMode | None = None  # SAFE's law, from its first estimate in SAFE
        self.start_rate: float | None = None  # |omega| at the first estimate: SAFE never coasts faster
        self.reacquire = False  # SAFE was entered blind: plan again at the first estimate
        self.entered_from = Mode.ACQUIRE
        self.unstorable: np.ndarray | None = None  # the momentum a storage refusal was for: no retry while it holds
        self.commanded = False  # SAFE by telecommand: at rest, no retry, until RESUME

    def entered(self, mode: Mode) -> None:
        """SAFE entered from `mode`: its law begins afresh at its first estimate."""
        self.entered_from, self.state = mode, None

    def unstorable_still(self, h_inertial: np.ndarray | None) -> bool:
        """The momentum is what the wheels could not store: planning again would be refused again."""
        if self.unstorable is None or h_inertial is None:
            return False
        return bool(np.linalg.norm(h_inertial - self.unstorable) <= STORAGE_CHANGE * np.linalg.norm(self.unstorable))

    def fly(self, ap: Autopilot, e: Estimate) -> Step:
        """SAFE's step: its law (coasting while a tumbling start's retries brake from further along the tumble,
        else damping into the wheels, then the hold at rest), and its retries when they are due."""
        cfg = self.config
        safe = self.state
        if safe is None:
            safe = self.state = self._begin(ap, e)
        if safe.overdue(e.time):
            safe.short_of_rest_said = True
            bound = "no bound holds" if safe.bound is None else f"its bound {safe.bound:.1f} s"
            ap.note(e.time, f"SAFE: not at rest {e.time - safe.damping_since:.1f} s into damping ({bound}): "
                    f"|omega| = {np.linalg.norm(e.omega):.3g} rad/s with the wheels at "
                    f"{np.round(e.Omega, 1).tolist()} rad/s of {cfg.wheels.Omega_max:.0f}: they cannot "
                    "store the body's momentum here; damping goes on at the wheels' margin")
        if safe.coastable(e.omega, cfg.J):
            safe.coast(e.time)
            safe.next_retry = e.time
            ap.note(e.time, f"SAFE: coasting from now (zero wheel torque): no coast can turn the body faster "
                    f"than {coast_rate_bound(e.omega, cfg.J):.3g} rad/s, its kinetic energy kept, and it "
                    f"turned at {safe.coast_limit:.3g} rad/s at the start; a retry every "
                    f"{cfg.retry_period:g} s, each braking from further along the tumble, for "
                    f"{cfg.safe_coast_limit:g} s at most")
        tau = safe.torque(e.time, e.attitude, e.omega, e.Omega, cfg.I0, cfg.J, cfg.wheels, cfg.period,
                          ap.saturation.margin, cfg.safe_hold_bandwidth)
        if safe.hold_lost is not None and not safe.hold_lost_said:
            safe.hold_lost_said = True
            ap.note(e.time, f"SAFE: the hold lets the body turn at {np.linalg.norm(e.omega):.3g} rad/s, a wheel at "
                    f"the margin of its speed ({np.round(e.Omega, 1).tolist()} rad/s of "
                    f"{cfg.wheels.Omega_max:.0f}): the wheels cannot store the body's momentum here; "
                    "damping from now on, as near rest as they allow; no retry")
        if safe.phase == Phase.RESTING and safe.next_retry == -np.inf:
            safe.next_retry = e.time
            ap.note(e.time, f"SAFE: at rest (|omega| = {np.linalg.norm(e.omega):.2g} rad/s) "
                    f"{e.time - safe.damping_since:.1f} s after damping began, holding the attitude "
                    f"reached; the momentum in the wheels, at {np.round(e.Omega, 1).tolist()} rad/s; "
                    + self.retries_said())
        if self.reacquire:
            self.reacquire = False
            safe.retries += 1
            ap.note(e.time, f"SAFE retry {safe.retries}: the sensors are back: planning the manoeuvre from the "
                    "measured state")
            if (transition := ap.acquire(e)) is not None:
                return transition
        elif e.time >= safe.next_retry and safe.phase != Phase.DAMPING and not self.commanded and \
                not self.unstorable_still(ap.h_inertial):
            safe.retries += 1
            coasting = safe.phase == Phase.COASTING
            brake_at = e.time + cfg.coast_lead if coasting else None
            ap.note(e.time, f"SAFE retry {safe.retries}: planning the manoeuvre "
                    + (f"while coasting, to brake at t = {brake_at:.2f} s" if coasting else
                       f"from rest, any route arriving by {cfg.latest_arrival:g} s, the momentum steered at rest "
                       "if need be"))
            if (transition := ap.acquire(e, brake_at, Waiting.COAST if coasting else Waiting.SAFE,
                                         last_resort=not coasting)) is not None:
                return transition
        if ap.planning is not None:
            return None
        return ap.body_axes(e, tau)

    def _begin(self, ap: Autopilot, e: Estimate) -> SafeMode:
        """SAFE's state from its first estimate: a tumbling start whose first plan was refused damps until no
        coast can turn the body faster than it turned at the start, then coasts while its retries brake
        from further along the tumble (safe_coast_limit at most); anything else damps to rest."""
        cfg = self.config
        tumbling = bool(np.linalg.norm(e.omega) > cfg.detumbled_rate)
        # only a plan with its fallback brakes after a coast
        coast = tumbling and self.entered_from == Mode.ACQUIRE and cfg.fallback and cfg.coast_lead > 0 and \
            cfg.safe_coast_limit > 0 and self.unstorable is None and not self.commanded
        safe = SafeMode(e.time, e.omega, e.Omega, cfg.J, cfg.wheels, ap.saturation.margin,
                        self.start_rate if coast else None)
        if coast and not safe.coastable(e.omega, cfg.J):
            ap.note(e.time, f"SAFE: damping the body rate (|omega| = {np.linalg.norm(e.omega):.3g} rad/s) into the "
                    f"wheels until no coast can turn it faster than {safe.coast_limit:.3g} rad/s, as it "
                    "turned at the start; then coasting while retries brake from further along the tumble")
        elif not coast:
            self._say_damping(ap, e, safe)
        return safe

    def _say_damping(self, ap: Autopilot, e: Estimate, safe: SafeMode) -> None:
        bound = "no bound: a wheel gives no torque one way at its speed" if safe.bound is None else \
            f"at rest within {safe.bound:.1f} s"
        ap.note(e.time, f"SAFE: damping the body rate (|omega| = {np.linalg.norm(e.omega):.3g} rad/s) into the "
                f"wheels, {bound}; then holding the attitude reached; " + self.retries_said())

    def retries_said(self) -> str:
        if self.commanded:
            return "no retry: SAFE was commanded, and holds until RESUME"
        if self.unstorable is not None:
            return ("no retry: the wheels cannot store the momentum at rest at the target until an external torque "
                    "changes it")
        return f"retrying from rest every {self.config.safe_retry_period:g} s"

    def retry_refused(self, ap: Autopilot, e: Estimate, error: Exception) -> None:
        """A SAFE retry refused: the next one while coasting, or damping from now, or the next from rest."""
        cfg, safe = self.config, self.state
        assert safe is not None
        if isinstance(error, StorageExceededError):
            self.unstorable = error.momentum
            ap.note(e.time, f"SAFE retry {safe.retries} refused: {error}; no retry until an external torque "
                    "changes the momentum")
            if safe.phase == Phase.COASTING:
                safe.damp(e.time, e.omega, e.Omega, cfg.J, cfg.wheels, ap.saturation.margin)
                self._say_damping(ap, e, safe)
            return
        coasting_on = safe.phase == Phase.COASTING and safe.coast_since is not None and \
            e.time + cfg.retry_period <= safe.coast_since + cfg.safe_coast_limit
        ap.note(e.time, f"SAFE retry {safe.retries} refused: {error}")
        if coasting_on:
            safe.next_retry = e.time + cfg.retry_period
        elif safe.phase == Phase.COASTING:
            safe.damp(e.time, e.omega, e.Omega, cfg.J, cfg.wheels, ap.saturation.margin)
            safe.next_retry = -np.inf  # the first retry from rest, as soon as at rest
            self._say_damping(ap, e, safe)
        else:
            safe.next_retry = e.time + cfg.safe_retry_period
