"""Planned x1(t) = gamma*(t) as piecewise polynomials; x2 and u are its derivatives (Eq. 21)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np


@dataclass(frozen=True)
class Segment:
    """x1(t) = sum_k coeffs[k] (t - start)^k on [start, end]; coeffs has shape (degree + 1, 3)."""

    start: float
    end: float
    coeffs: np.ndarray

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = t - self.start
        c = self.coeffs
        k = np.arange(len(c))
        x1 = (s ** k) @ c
        x2 = (k[1:] * s ** (k[1:] - 1)) @ c[1:]
        u = (k[2:] * (k[2:] - 1) * s ** (k[2:] - 2)) @ c[2:]
        return x1, x2, u

    def states(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`state` at many times at once, arrays of shape (len(times), 3)."""
        s = (np.asarray(times, dtype=float) - self.start)[:, None]
        c, k = self.coeffs, np.arange(len(self.coeffs))
        return (s ** k) @ c, (k[1:] * s ** (k[1:] - 1)) @ c[1:], (k[2:] * (k[2:] - 1) * s ** (k[2:] - 2)) @ c[2:]


@dataclass(frozen=True)
class Trajectory:
    """Segments end to end; the discrete guidance tracks it (dead-beat on the deviation), it does not
    re-solve it from the measured state."""

    segments: tuple[Segment, ...]
    resolvable: ClassVar[bool] = False

    @property
    def start(self) -> float:
        return self.segments[0].start

    @property
    def end(self) -> float:
        return self.segments[-1].end

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Planned (x1, x2, u) at t; at rest at the target after the end."""
        if t >= self.end:
            x1, _, _ = self.segments[-1].state(self.end)
            return x1, np.zeros(3), np.zeros(3)
        for segment in self.segments:
            if t < segment.end:
                return segment.state(max(t, segment.start))
        raise AssertionError("unreachable")

    def states(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`state` at many times at once, arrays of shape (len(times), 3) (the planner's check)."""
        times = np.asarray(times, dtype=float)
        x1, x2, u = (np.zeros((times.size, 3)) for _ in range(3))
        ends = np.array([segment.end for segment in self.segments])
        which = np.searchsorted(ends, times, side="right")  # the first segment with t < its end
        for i, segment in enumerate(self.segments):
            here = which == i
            if here.any():
                x1[here], x2[here], u[here] = segment.states(np.maximum(times[here], segment.start))
        after = which >= len(self.segments)  # at rest at the target after the end
        if after.any():
            x1[after] = self.segments[-1].states(np.array([self.end]))[0][0]
        return x1, x2, u

    def sample(self, n: int = 200) -> np.ndarray:
        """x1 at n evenly spaced times over the whole trajectory, shape (n, 3)."""
        return self.states(np.linspace(self.start, self.end, n))[0]


def quintic(start: float, end: float, initial: tuple[np.ndarray, np.ndarray, np.ndarray],
            final: tuple[np.ndarray, np.ndarray, np.ndarray]) -> Segment:
    """Minimum-jerk segment meeting position, rate and acceleration at both ends."""
    T = end - start
    (p0, v0, a0), (p1, v1, a1) = initial, final
    c0, c1, c2 = p0, v0, a0 / 2.0
    # remaining coefficients from the end conditions
    M = np.array([[T**3, T**4, T**5], [3 * T**2, 4 * T**3, 5 * T**4], [6 * T, 12 * T**2, 20 * T**3]])
    rhs = np.array([p1 - c0 - c1 * T - c2 * T**2, v1 - c1 - 2 * c2 * T, a1 - 2 * c2])
    c3, c4, c5 = np.linalg.solve(M, rhs)
    return Segment(start, end, np.array([c0, c1, c2, c3, c4, c5]))
