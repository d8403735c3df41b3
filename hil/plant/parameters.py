"""The FMU's parameters and initial state for a scenario: what the physical spacecraft is."""

from __future__ import annotations

from hil.plant.plant import vector
from hil.scenario.schema import Scenario

MOTOR = ("k_m", "R", "i_max", "V_bus", "Omega_max", "friction_coulomb", "friction_viscous", "friction_speed")
SENSORS = ("gyro_noise_density", "gyro_bias_random_walk", "gyro_quantum", "tach_resolution", "st_noise", "st_rate",
           "st_latency", "st_latency_jitter")


def plant_parameters(s: Scenario) -> dict[str, float]:
    """Every Real parameter of the FMU the scenario sets, by the FMU's names."""
    p: dict[str, float] = {"beta0_init": float(s.initial.attitude[0])}
    for name, values in (("beta_init", s.initial.attitude[1:]), ("omega_init", s.initial.omega),
                         ("Omega_init", s.initial.Omega), ("IA", [s.spacecraft.IA] * 3),
                         ("gyro_bias", s.sensors.gyro_bias)):
        p.update(zip(vector(name), map(float, values)))
    for i, row in enumerate(s.spacecraft.I0, start=1):
        p.update({f"I0[{i},{j}]": float(v) for j, v in enumerate(row, start=1)})
    p.update({name: float(getattr(s.motor, name)) for name in MOTOR})
    p["i_max"] *= s.faults.driver_current  # a degraded driver: the plant's, not the firmware's belief
    p.update({name: float(getattr(s.sensors, name)) for name in SENSORS})
    return p
