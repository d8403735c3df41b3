"""Time-invariant linear regulator on the transformed error x - x_nominal, sampled with zero-order hold."""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_discrete_are


def double_integrator(period: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 21 for one axis, discretised exactly for u held over `period`."""
    return np.array([[1.0, period], [0.0, 1.0]]), np.array([[period**2 / 2.0], [period]])


def regulator_gain(period: float, bandwidth: float) -> np.ndarray:
    """Discrete LQR gain (1 x 2) for one axis; q1 = bandwidth^4, q2 = 0, r = 1 puts the
    continuous-time closed-loop poles near `bandwidth` rad/s, damping 0.71."""
    A, B = double_integrator(period)
    Q = np.diag([bandwidth**4, 0.0])
    R = np.array([[1.0]])
    P = solve_discrete_are(A, B, Q, R)
    return np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)


def correction(gain: np.ndarray, x1: np.ndarray, x2: np.ndarray, x1_nominal: np.ndarray,
               x2_nominal: np.ndarray) -> np.ndarray:
    """Delta-u for the three decoupled axes."""
    return -(gain[0, 0] * (x1 - x1_nominal) + gain[0, 1] * (x2 - x2_nominal))


def discrete_terminal_input(x1: np.ndarray, x2: np.ndarray, period: float, steps: int) -> np.ndarray:
    """First input of the minimum-energy sequence that brings the sampled double integrator exactly to
    rest at the origin in `steps` samples (dead-beat at two); with one sample left, the least-squares
    input, which continues a dead-beat plan exactly. Input j acts through A^(N-1-j) B = T ((N-j-1/2) T, 1)."""
    T, N = period, steps
    free1, free2 = x1 + N * T * x2, x2  # A^N x
    if N <= 1:
        b1, b2 = T * T / 2, T
        return -(b1 * free1 + b2 * free2) / (b1 * b1 + b2 * b2)
    # Gram matrix G G^T / T^2 in closed form: sums of (j + 1/2)^2, (j + 1/2) and 1 over j < N
    w11, w12, w22 = T * T * N * (4 * N * N - 1) / 12, T * N * N / 2, N
    det = w11 * w22 - w12 * w12
    y1, y2 = (w22 * free1 - w12 * free2) / det, (w11 * free2 - w12 * free1) / det
    return -((N - 0.5) * T * y1 + y2) / T
