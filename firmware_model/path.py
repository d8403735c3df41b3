"""Path following (Eq. 25): a planned gamma*(t) of minimum-jerk segments through waypoints."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from firmware_model.attitude import scalar_part
from firmware_model.terminal import GuidanceRefusedError
from firmware_model.trajectory import Trajectory, quintic


def path_trajectory(gamma: np.ndarray, gamma_dot: np.ndarray, start: float,
                    waypoints: Sequence[tuple[float, np.ndarray]], end: float, min_gamma0: float) -> Trajectory:
    """Quintic segments from the measured state through each (time, gamma) waypoint to rest at the
    target (gamma = 0) at `end`; rates at interior waypoints are the mean of the adjacent chords,
    accelerations zero. Refused when gamma0* would fall to `min_gamma0`."""
    times = [start, *(t for t, _ in waypoints), end]
    points = [gamma, *(np.asarray(g, dtype=float) for _, g in waypoints), np.zeros(3)]
    if any(b <= a for a, b in zip(times, times[1:])):
        raise GuidanceRefusedError(f"waypoint times must increase from {start} s to {end} s, got {times}")
    chords = [(points[k + 1] - points[k]) / (times[k + 1] - times[k]) for k in range(len(points) - 1)]
    rates = [gamma_dot, *((chords[k] + chords[k + 1]) / 2 for k in range(len(chords) - 1)), np.zeros(3)]
    zero = np.zeros(3)
    segments = tuple(quintic(times[k], times[k + 1], (points[k], rates[k], zero), (points[k + 1], rates[k + 1], zero))
                     for k in range(len(points) - 1))
    trajectory = Trajectory(segments)
    lowest = scalar_part(max(trajectory.sample(400), key=lambda x1: x1 @ x1))  # the smallest gamma0* on the path
    if lowest <= min_gamma0:
        raise GuidanceRefusedError(f"the path through the waypoints brings gamma0* down to {lowest:.3g} "
                                   f"(limit {min_gamma0})")
    return trajectory
