"""The firmware's configuration for a scenario: what flight software would be loaded with. It knows its
wheels and its (possibly wrong) inertia from the scenario, and nothing of the plant's state."""

from __future__ import annotations

import dataclasses

import numpy as np

from firmware_model.attitude import reduced_attitude, relative_to_target
from firmware_model.config import ARCSEC, AutopilotConfig, Guidance
from firmware_model.linearization import to_transformed
from firmware_model.mekf import SensorBelief
from firmware_model.terminal import singularity_test
from firmware_model.wheels import WheelModel
from hil.flight.gains import ground_gains
from hil.scenario.limits import T_FINAL_LIMIT
from hil.scenario.messages import ScenarioError
from hil.scenario.schema import Scenario

STEP_BUDGET_SHARE = 0.2  # of the control period, the control step's budget when the scenario sets none
# s: the latest arrival a plan takes before SAFE looks for a faster route; its retries from rest take any route
# AP_STATUS can announce (T_FINAL_LIMIT)
PLANNING_HORIZON = 1048.575


def autopilot_config(s: Scenario) -> AutopilotConfig:
    wheels = WheelModel(IA=s.spacecraft.IA, k_m=s.motor.k_m, R=s.motor.R, i_max=s.motor.i_max, V_bus=s.motor.V_bus,
                        Omega_max=s.motor.Omega_max, friction_coulomb=s.motor.friction_coulomb,
                        friction_viscous=s.motor.friction_viscous, friction_speed=s.motor.friction_speed)
    e = s.estimator
    belief = SensorBelief(gyro_noise_density=e.gyro_noise_density, gyro_bias_random_walk=e.gyro_bias_random_walk,
                          st_noise=e.st_noise * ARCSEC, bias_sigma=e.bias_sigma, gate=e.gate,
                          time_tagged=e.time_tagged, fix_history=e.fix_history)
    c = AutopilotConfig(I0=np.asarray(s.autopilot.I0 or s.spacecraft.I0) * s.autopilot.inertia_scale, wheels=wheels,
                      belief=belief, hold_acceleration_density=e.hold_acceleration_density,
                      period=s.period, target=s.target, t_final=s.manoeuvre.t_final,
                      waypoints=tuple((w.time, w.attitude) for w in s.manoeuvre.waypoints),
                      guidance=Guidance(s.autopilot.guidance), regulator=s.autopilot.regulator,
                      saturation_reset=s.autopilot.saturation_reset, fallback=s.autopilot.fallback,
                      min_gamma0=s.autopilot.min_gamma0, latest_arrival=T_FINAL_LIMIT,
                      planning_horizon=PLANNING_HORIZON,
                      step_budget_share=STEP_BUDGET_SHARE if s.autopilot.step_budget_ms is None
                      else s.autopilot.step_budget_ms * 1e-3 / s.period)
    gains = ground_gains(c.period, (c.regulator_bandwidth, c.hold_bandwidth))
    return dataclasses.replace(c, regulator_gains={(c.period, bandwidth): gain for bandwidth, gain in gains.items()})


def check_flyable(s: Scenario, source: str) -> None:
    """A terminal slew without a fallback must pass the singularity test of Appendix C: refuse the
    scenario before anything runs rather than fly to SAFE."""
    if s.manoeuvre.waypoints or s.autopilot.fallback:
        return
    gamma = reduced_attitude(relative_to_target(s.initial.attitude, s.target))
    _, gamma_dot = to_transformed(gamma, np.asarray(s.initial.omega, dtype=float))
    report = singularity_test(gamma, gamma_dot, 0.0, s.manoeuvre.t_final)
    if not report.safe(s.autopilot.min_gamma0):
        raise ScenarioError(f"{source}: initial.omega: Appendix C rejects the direct slew (gamma0 falls to "
                            f"{report.min_gamma0:.3g}, below autopilot.min_gamma0 = {s.autopilot.min_gamma0}) and "
                            "autopilot.fallback is false")


def firmware_record(s: Scenario) -> dict[str, str]:
    """The firmware's configuration for the log, field by field: what the flight software believed."""
    c = autopilot_config(s)
    record = {f"I0[{i + 1},{j + 1}]": repr(float(c.I0[i, j])) for i in range(3) for j in range(3)}
    record.update({f"wheels.{name}": repr(float(value)) for name, value in vars(c.wheels).items()})
    record.update({f"target[{k}]": repr(float(v)) for k, v in enumerate(c.target)})
    record.update(period=repr(c.period), step_budget=repr(c.step_budget), t_final=repr(c.t_final),
                  guidance=c.guidance.value,
                  regulator=str(c.regulator), saturation_reset=str(c.saturation_reset), fallback=str(c.fallback),
                  min_gamma0=repr(c.min_gamma0), waypoints=str(len(c.waypoints)))
    record.update({f"estimator.{name}": repr(float(value)) for name, value in vars(c.belief).items()})
    record["estimator.hold_acceleration_density"] = repr(float(c.hold_acceleration_density))
    record.update({f"regulator_gain[{bandwidth!r}]": repr(gain[0].tolist()) for (_, bandwidth), gain in
                   c.regulator_gains.items()})
    return record
