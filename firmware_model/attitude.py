"""Reduced Euler parameters and the angular-momentum representation (Eqs. 6, 11-17, A1)."""

from __future__ import annotations

import math

import numpy as np

IDENTITY = np.eye(3)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for 3-vectors (numpy's general cross costs ten times more per call)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def skew(v: np.ndarray) -> np.ndarray:
    """Matrix of the cross product v x (Appendix A)."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def scalar_part(gamma: np.ndarray) -> float:
    return math.sqrt(max(0.0, 1.0 - float(gamma @ gamma)))  # Eq. 11


def direction_cosines(gamma: np.ndarray) -> np.ndarray:
    """C(gamma), inertial to body (Eq. 14)."""
    g0 = scalar_part(gamma)
    return 2.0 * np.outer(gamma, gamma) + (g0 * g0 - gamma @ gamma) * IDENTITY - 2.0 * g0 * skew(gamma)


def reduced_attitude(beta: np.ndarray) -> np.ndarray:
    """gamma = beta' for the sign of the quaternion with beta0 > 0 (Eq. 11)."""
    beta = np.asarray(beta, dtype=float)
    beta = beta / math.sqrt(float(beta @ beta))
    return beta[1:] if beta[0] >= 0 else -beta[1:]


def compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Quaternion of C(a) @ C(b), scalar first, in the convention of Eq. 6."""
    a0, av, b0, bv = a[0], a[1:], b[0], b[1:]
    return np.concatenate([[a0 * b0 - av @ bv], a0 * bv + b0 * av - cross(av, bv)])


def conjugate(beta: np.ndarray) -> np.ndarray:
    return np.concatenate([[beta[0]], -beta[1:]])  # Eq. 12


def relative_to_target(beta: np.ndarray, beta_target: np.ndarray) -> np.ndarray:
    """Attitude of the body relative to the target frame, the paper's freely chosen inertial frame."""
    return compose(beta, conjugate(beta_target))


def Gamma(gamma: np.ndarray) -> np.ndarray:
    return 0.5 * (scalar_part(gamma) * IDENTITY + skew(gamma))  # Eq. 17


def Gamma_inv(gamma: np.ndarray) -> np.ndarray:
    g0 = scalar_part(gamma)
    return 2.0 * (g0 * IDENTITY + np.outer(gamma, gamma) / g0 - skew(gamma))  # Eq. A1


def inertial_momentum(gamma: np.ndarray, omega: np.ndarray, Omega: np.ndarray, I0: np.ndarray,
                      IA: np.ndarray) -> np.ndarray:
    """h^I from the first measurements (Eq. 13)."""
    return direction_cosines(-gamma) @ (I0 @ omega + IA * Omega)


def body_momentum(gamma: np.ndarray, h_inertial: np.ndarray) -> np.ndarray:
    """h = C(gamma) h^I (Eq. 15), with Eq. 14 applied to the vector."""
    g0 = scalar_part(gamma)
    h = h_inertial
    return 2.0 * gamma * (gamma @ h) + (g0 * g0 - gamma @ gamma) * h - 2.0 * g0 * cross(gamma, h)


def rotation_angle(beta: np.ndarray) -> float:
    """Angle of the rotation a quaternion represents, in [0, pi]."""
    return float(2.0 * np.arctan2(np.linalg.norm(beta[1:]), abs(beta[0])))
