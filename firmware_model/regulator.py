"""Time-invariant linear regulator on the transformed error x - x_nominal, sampled with zero-order hold."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np


def double_integrator(period: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 21 for one axis, discretised exactly for u held over `period`."""
    return np.array([[1.0, period], [0.0, 1.0]]), np.array([[period**2 / 2.0], [period]])


def regulator_gain(period: float, bandwidth: float) -> np.ndarray:
    """Discrete LQR gain (1 x 2) for one axis; q1 = bandwidth^4, q2 = 0, r = 1 puts the
    continuous-time closed-loop poles near `bandwidth` rad/s, damping 0.71."""
    from scipy.linalg import solve_discrete_are  # on first use, not with the module: 0.12 s of start-up

    A, B = double_integrator(period)
    Q = np.diag([bandwidth**4, 0.0])
    R = np.array([[1.0]])
    P = solve_discrete_are(A, B, Q, R)
    return np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)


def loaded_gain(loaded: Mapping[tuple[float, float], np.ndarray], period: float, bandwidth: float) -> np.ndarray:
    """The gain the software was loaded with for `period` and `bandwidth` (computed on the ground), or
    computed now."""
    gain = loaded.get((period, bandwidth))
    return regulator_gain(period, bandwidth) if gain is None else gain


def correction(gain: np.ndarray, x1: np.ndarray, x2: np.ndarray, x1_nominal: np.ndarray,
               x2_nominal: np.ndarray) -> np.ndarray:
    """Delta-u for the three decoupled axes."""
    return -(gain[0, 0] * (x1 - x1_nominal) + gain[0, 1] * (x2 - x2_nominal))
