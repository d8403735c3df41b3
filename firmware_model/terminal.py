"""Terminal control: the closed form (Eqs. 27-29), its command generator, the singularity test of
Appendix C and, when that test fails, a prior detumble in the transformed coordinates."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from firmware_model.trajectory import Segment, Trajectory


class GuidanceRefusedError(ValueError):
    """No plan keeps gamma0 > 0; the message says why."""


def terminal_segment(gamma: np.ndarray, gamma_dot: np.ndarray, start: float, end: float) -> Segment:
    """Eq. 27 as a cubic in t - start:
    x1 = gamma (1 - 3s^2 + 2s^3) + T gamma_dot (s - 2s^2 + s^3), s = (t - start)/T."""
    T = end - start
    return Segment(start, end, np.array([gamma, gamma_dot, -3 * gamma / T**2 - 2 * gamma_dot / T,
                                         2 * gamma / T**3 + gamma_dot / T**2]))


class CommandGenerator:
    """Three integrators driven by step inputs (section "Command Generation"): u is a ramp (Eq. 29),
    x2 and x1 its integrals, all propagated exactly between samples."""

    def __init__(self, gamma: np.ndarray, gamma_dot: np.ndarray, start: float, end: float) -> None:
        T = end - start
        self.jerk = 6.0 / T**2 * (2.0 / T * gamma + gamma_dot)  # step amplitudes
        self.u = -2.0 / T * (3.0 / T * gamma + 2.0 * gamma_dot)  # integrator initial conditions
        self.x1, self.x2 = gamma.astype(float).copy(), gamma_dot.astype(float).copy()
        self.time, self.end = start, end

    def advance(self, dt: float) -> None:
        dt = min(dt, self.end - self.time)
        if dt <= 0:
            self.x2[:] = 0.0
            self.u[:] = 0.0
            return
        self.x1 += self.x2 * dt + self.u * dt**2 / 2 + self.jerk * dt**3 / 6
        self.x2 += self.u * dt + self.jerk * dt**2 / 2
        self.u += self.jerk * dt
        self.time += dt
        if self.time >= self.end:
            self.u[:] = 0.0


@dataclass(frozen=True)
class SingularityReport:
    """Appendix C: extrema of |x1|^2 inside the manoeuvre and the smallest gamma0 reached."""

    extrema_times: tuple[float, ...]
    min_gamma0: float

    def safe(self, margin: float) -> bool:
        return self.min_gamma0 > margin


def singularity_test(gamma: np.ndarray, gamma_dot: np.ndarray, start: float, end: float) -> SingularityReport:
    T = end - start
    p = -(gamma_dot + 2 * gamma / T) / T**2  # from Eqs. B10, B11 at t = start
    q = 3 * gamma / T**2 + gamma_dot / T
    a, b, c = 3 * p @ p, 5 * p @ q, 2 * q @ q  # Eq. C1 in sigma = tf - t
    disc = b * b - 4 * a * c
    complex_roots = disc < 0 or a == 0  # Eq. C4: cos^2(p, q) < 24/25: no extremum, the test passes vacuously
    sigmas = [] if complex_roots else [(-b + sign * np.sqrt(disc)) / (2 * a) for sign in (1, -1)]
    inside = sorted(end - s for s in sigmas if 0 < s < T)
    norms = [gamma @ gamma] + [float(np.sum((s**3 * p + s**2 * q) ** 2)) for s in (end - t for t in inside)]  # Eq. C3
    return SingularityReport(tuple(inside), float(np.sqrt(max(0.0, 1.0 - max(norms)))))


def detumble_first(gamma: np.ndarray, gamma_dot: np.ndarray, start: float, end: float,
                   min_gamma0: float) -> Trajectory:
    """Brake gamma_dot to zero at constant u along a straight line, then a rest-to-rest Eq. 27 slew,
    which Appendix C shows never nears the singularity. The braking lasts as long as it can while
    |x1| stays inside the allowed ball, and at most half the manoeuvre."""
    radius2 = 1.0 - min_gamma0**2
    speed2 = gamma_dot @ gamma_dot
    if gamma @ gamma >= radius2:
        raise GuidanceRefusedError(f"the initial attitude already has gamma0 = {np.sqrt(1 - gamma @ gamma):.3g} "
                                   f"<= {min_gamma0} (Eq. 11)")
    along = gamma @ gamma_dot
    reach = (-along + np.sqrt(along**2 - speed2 * (gamma @ gamma - radius2))) / speed2  # |gamma + gamma_dot phi| = r
    brake = min(2.0 * reach, (end - start) / 2.0)
    stop = gamma + gamma_dot * brake / 2.0
    braking = Segment(start, start + brake, np.array([gamma, gamma_dot, -gamma_dot / (2.0 * brake), np.zeros(3)]))
    return Trajectory((braking, terminal_segment(stop, np.zeros(3), start + brake, end)))


def plan_terminal(gamma: np.ndarray, gamma_dot: np.ndarray, start: float, end: float, min_gamma0: float,
                  fallback: bool) -> tuple[Trajectory, SingularityReport, bool]:
    """The Eq. 27 plan if Appendix C passes; otherwise the detumble fallback, or a refusal that says why.
    Returns (trajectory, report, used_fallback)."""
    if end <= start:
        raise GuidanceRefusedError(f"the target time {end} s is not after the start {start} s")
    report = singularity_test(gamma, gamma_dot, start, end)
    if report.safe(min_gamma0):
        return Trajectory((terminal_segment(gamma, gamma_dot, start, end),)), report, False
    why = (f"Appendix C: gamma0 falls to {report.min_gamma0:.3g} (limit {min_gamma0}) at t = "
           + ", ".join(f"{t:.2f}" for t in report.extrema_times) + " s")
    if not fallback:
        raise GuidanceRefusedError(why + "; no fallback enabled")
    return detumble_first(gamma, gamma_dot, start, end, min_gamma0), report, True
