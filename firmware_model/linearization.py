"""The linearising change of coordinates and feedback (Eqs. 19-24)."""

from __future__ import annotations

import numpy as np

from firmware_model.attitude import Gamma, Gamma_inv, body_momentum, cross, scalar_part


def to_transformed(gamma: np.ndarray, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(x1, x2) = (gamma, Gamma(gamma) omega) (Eq. 19)."""
    return gamma.copy(), Gamma(gamma) @ omega


def to_physical(x1: np.ndarray, x2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(gamma, omega) from (x1, x2) (Eqs. 22, 23)."""
    x0 = scalar_part(x1)
    return x1.copy(), 2.0 * (x0 * x2 + np.outer(x1, x1) @ x2 / x0 - cross(x1, x2))


def torque_to_u(gamma: np.ndarray, omega: np.ndarray, tau: np.ndarray, J: np.ndarray,
                h_inertial: np.ndarray) -> np.ndarray:
    h = body_momentum(gamma, h_inertial)
    return Gamma(gamma) @ np.linalg.solve(J, cross(h, omega) - tau) - 0.25 * (omega @ omega) * gamma  # Eq. 20


def u_to_torque(gamma: np.ndarray, omega: np.ndarray, u: np.ndarray, J: np.ndarray,
                h_inertial: np.ndarray) -> np.ndarray:
    """The fundamental inversion formula (Eq. 24, in the form of Eq. A9)."""
    h = body_momentum(gamma, h_inertial)
    return -J @ Gamma_inv(gamma) @ (u + 0.25 * (omega @ omega) * gamma) + cross(h, omega)
