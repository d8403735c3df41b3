"""Terminal guidance: the closed form (Eqs. 27-29), its command generator, its sampled-data twin (the
discrete minimum-energy input), and the singularity test of Appendix C."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


class GuidanceRefusedError(ValueError):
    """No plan keeps gamma0 > 0; the message says why."""


class CommandGenerator:
    """Three integrators driven by step inputs (section "Command Generation"): u is a ramp (Eq. 29), x2
    and x1 its integrals, in closed form at any time; at rest at the target after the end. The plan the
    discrete guidance may re-solve from each measured state, being Eq. 27 from the state it was made at."""

    resolvable = True

    def __init__(self, gamma: np.ndarray, gamma_dot: np.ndarray, start: float, end: float) -> None:
        T = end - start
        self.jerk = 6.0 / T**2 * (2.0 / T * gamma + gamma_dot)  # step amplitudes
        self.u0 = -2.0 / T * (3.0 / T * gamma + 2.0 * gamma_dot)  # integrator initial conditions
        self.x1_0, self.x2_0 = np.array(gamma, dtype=float), np.array(gamma_dot, dtype=float)
        self.start, self.end = start, end
        self._half_u0, self._half_jerk, self._sixth_jerk = self.u0 / 2, self.jerk / 2, self.jerk / 6

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = min(max(t - self.start, 0.0), self.end - self.start)
        x1 = self.x1_0 + s * (self.x2_0 + s * (self._half_u0 + s * self._sixth_jerk))  # Horner: the integrals
        if t >= self.end:
            return x1, np.zeros(3), np.zeros(3)
        return x1, self.x2_0 + s * (self.u0 + s * self._half_jerk), self.u0 + self.jerk * s

    def states(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`state` at many times at once, arrays of shape (len(times), 3) (the planner's check)."""
        s = np.clip(np.asarray(times, dtype=float) - self.start, 0.0, self.end - self.start)[:, None]
        moving = (np.asarray(times) < self.end)[:, None]
        x1 = self.x1_0 + s * (self.x2_0 + s * (self._half_u0 + s * self._sixth_jerk))
        return x1, np.where(moving, self.x2_0 + s * (self.u0 + s * self._half_jerk), 0.0), \
            np.where(moving, self.u0 + self.jerk * s, 0.0)


def discrete_terminal_input(x1: np.ndarray, x2: np.ndarray, period: float, steps: int) -> np.ndarray:
    """First input of the minimum-energy sequence that brings the sampled double integrator exactly to
    rest at the origin in `steps` samples (dead-beat at two); with one sample left, the least-squares
    input, which continues a dead-beat plan exactly."""
    return _input_ramp(x1, x2, period, steps)[0]


def _input_ramp(x1: np.ndarray, x2: np.ndarray, period: float, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """The minimum-energy sequence is a ramp, u_j = first + slope j (j < steps): (first, slope). Input j
    acts through A^(N-1-j) B = T ((N-j-1/2) T, 1)."""
    T, N = period, steps
    free1, free2 = x1 + N * T * x2, x2  # A^N x
    if N <= 1:
        b1, b2 = T * T / 2, T
        return -(b1 * free1 + b2 * free2) / (b1 * b1 + b2 * b2), np.zeros(3)
    # Gram matrix G G^T / T^2 in closed form: sums of (j + 1/2)^2, (j + 1/2) and 1 over j < N
    w11, w12, w22 = T * T * N * (4 * N * N - 1) / 12, T * N * N / 2, N
    det = w11 * w22 - w12 * w12
    y1, y2 = (w22 * free1 - w12 * free2) / det, (w11 * free2 - w12 * free1) / det
    return -((N - 0.5) * T * y1 + y2) / T, y1


class SampledTerminalPlan:
    """The discrete minimum-energy sequence made once from a state and then kept: its inputs and the
    sampled states they give, in closed form, with the same state(t) as the other plans (the input of
    the sample that holds t)."""

    def __init__(self, x1: np.ndarray, x2: np.ndarray, start: float, period: float, steps: int) -> None:
        self.first, self.slope = _input_ramp(x1, x2, period, steps)
        self.x1_0, self.x2_0 = np.array(x1, dtype=float), np.array(x2, dtype=float)
        self.start, self.period, self.steps = start, period, steps
        self.end = start + steps * period

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        T = self.period
        k = min(self.steps, max(0, math.floor((t - self.start) / T + 1e-6)))
        u = self.first + self.slope * k if k < self.steps else np.zeros(3)
        x2 = self.x2_0 + T * (k * self.first + self.slope * (k * (k - 1) / 2))  # sums of the inputs so far
        x1 = self.x1_0 + k * T * self.x2_0 \
            + T * T * (self.first * (k * k / 2) + self.slope * (k * (k - 1) * (2 * k - 1) / 12))
        return x1, x2, u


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
