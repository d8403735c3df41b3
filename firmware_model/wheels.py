"""The wheel interface: voltage from the wanted torque through the inverse of the motor model."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class WheelModel:
    """What the firmware believes of its wheels and drivers (SI units), from its configuration: it has no
    defaults of its own."""

    IA: float
    k_m: float  # N m/A = V s/rad
    R: float
    i_max: float
    V_bus: float
    Omega_max: float
    friction_coulomb: float
    friction_viscous: float
    friction_speed: float

    def friction(self, Omega: np.ndarray) -> np.ndarray:
        return self.friction_coulomb * np.tanh(Omega / self.friction_speed) + self.friction_viscous * Omega

    def available_torque(self, Omega: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """Largest |torque| each wheel can give in the sign of `direction` at speed Omega."""
        back_emf = self.k_m * Omega * np.sign(direction)
        current = np.minimum(self.i_max, (self.V_bus - back_emf) / self.R)
        at_limit = (np.abs(Omega) >= self.Omega_max) & (Omega * direction > 0)
        return np.where(at_limit, 0.0, np.maximum(0.0, self.k_m * current - self.friction(Omega) * np.sign(direction)))

    def voltage_for_torque(self, tau: np.ndarray, Omega: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
        """Voltages that deliver `tau` on average over the next `period` (back-EMF at the speed the wheel
        reaches half-way), clamped to the driver's limits; returns (voltages, clamped flags)."""
        Omega_mid = Omega + tau * period / (2.0 * self.IA)
        wanted = (tau + self.friction(Omega_mid)) / self.k_m
        current = np.minimum(np.maximum(wanted, -self.i_max), self.i_max)
        volts = self.R * current + self.k_m * Omega_mid
        bounded = np.minimum(np.maximum(volts, -self.V_bus), self.V_bus)
        speeding = (np.abs(Omega) >= self.Omega_max) & (tau * Omega > 0)
        clamped = (current != wanted) | (bounded != volts) | speeding
        return np.where(speeding, self.k_m * Omega, bounded), clamped
