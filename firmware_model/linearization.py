"""The linearising change of coordinates and feedback (Eqs. 19-24)."""

from __future__ import annotations

import numpy as np

from firmware_model.attitude import Gamma, body_momentum, cross, scalar_part

# Matrix products written out as vector operations: the autopilot calls these every sample.


def to_transformed(gamma: np.ndarray, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(x1, x2) = (gamma, Gamma(gamma) omega) = (gamma, (gamma0 omega + gamma x omega) / 2) (Eqs. 17, 19)."""
    return gamma.copy(), 0.5 * (scalar_part(gamma) * omega + cross(gamma, omega))


def to_physical(x1: np.ndarray, x2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(gamma, omega) from (x1, x2) (Eqs. 22, 23)."""
    x0 = scalar_part(x1)
    return x1.copy(), 2.0 * (x0 * x2 + x1 * (x1 @ x2) / x0 - cross(x1, x2))


def torque_to_u(gamma: np.ndarray, omega: np.ndarray, tau: np.ndarray, J: np.ndarray,
                h_inertial: np.ndarray) -> np.ndarray:
    h = body_momentum(gamma, h_inertial)
    return Gamma(gamma) @ np.linalg.solve(J, cross(h, omega) - tau) - 0.25 * (omega @ omega) * gamma  # Eq. 20


def u_to_torque(gamma: np.ndarray, omega: np.ndarray, u: np.ndarray, J: np.ndarray,
                h_inertial: np.ndarray) -> np.ndarray:
    """The fundamental inversion formula (Eq. 24)."""
    g0 = scalar_part(gamma)
    h = body_momentum(gamma, h_inertial)
    return (-2.0 * J @ (g0 * u + gamma * (gamma @ u) / g0 - cross(gamma, u))
            - 0.5 / g0 * (omega @ omega) * (J @ gamma) + cross(h, omega))
