"""The firmware model against the paper's printed numbers, closed forms and an independent scipy plant."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from firmware_model.attitude import (
    Gamma,
    Gamma_inv,
    compose,
    conjugate,
    direction_cosines,
    inertial_momentum,
    reduced_attitude,
    rotation_angle,
)
from firmware_model.autopilot import Autopilot, AutopilotConfig, Command, Guidance, Measurement
from firmware_model.estimator import Estimate
from firmware_model.linearization import to_physical, to_transformed, torque_to_u, u_to_torque
from firmware_model.planner import TORQUE_MARGIN, Planner, halfway
from firmware_model.terminal import CommandGenerator, SampledTerminalPlan, discrete_terminal_input, singularity_test
from firmware_model.wheels import WheelModel
from tests.support.bench import FIX_TAKEN_AS_TRUE
from tests.support.reference_plant import (
    I_MAX,
    IA,
    K_M,
    OMEGA_MAX,
    PAPER_BETA,
    PAPER_I0,
    PAPER_OMEGA,
    R_W,
    V_BUS,
    hold_step,
    paper_state,
    wheel_torque,
)

J = PAPER_I0 - IA * np.eye(3)
WHEELS = WheelModel(IA=IA, k_m=K_M, R=R_W, i_max=I_MAX, V_bus=V_BUS, Omega_max=OMEGA_MAX, friction_coulomb=0.0,
                    friction_viscous=0.0, friction_speed=0.5)  # the reference plant's wheels


def config(**settings) -> AutopilotConfig:
    """The firmware configured for the reference plant: the paper's inertia, its wheels."""
    return AutopilotConfig(**{"I0": PAPER_I0, "wheels": WHEELS, **settings})
H_PAPER = np.array([0.22030, 1.90914, 0.28042])


def test_appendix_d_initial_values():
    gamma = reduced_attitude(PAPER_BETA)
    _, gamma_dot = to_transformed(gamma, PAPER_OMEGA)
    assert np.allclose(gamma, 0.44227597) and np.sqrt(1 - gamma @ gamma) == pytest.approx(0.64278761, abs=1e-8)
    assert np.allclose(gamma_dot, [0.0023294, 0.0035972, -0.0007843], atol=5e-8)


def test_paper_h_inertial_second_component_is_a_typo():
    h = inertial_momentum(reduced_attitude(PAPER_BETA), PAPER_OMEGA, np.zeros(3), PAPER_I0, IA * np.ones(3))
    # physics: the magnitude of h^I is that of I0 omega(0) (wheels at rest), whatever the frame
    assert np.linalg.norm(h) == pytest.approx(np.linalg.norm(PAPER_I0 @ PAPER_OMEGA), rel=1e-12)
    magnitude = np.linalg.norm(PAPER_I0 @ PAPER_OMEGA)
    assert np.linalg.norm(H_PAPER) > 1.9 * magnitude  # the printed vector is twice too long
    assert np.linalg.norm(H_PAPER - [0, 1, 0]) == pytest.approx(magnitude, rel=1e-5)  # 0.90914 fits
    assert h[[0, 2]] == pytest.approx(H_PAPER[[0, 2]], abs=5e-6)
    assert h[1] == pytest.approx(0.90914, abs=5e-6)  # the paper prints 1.90914


def test_compose_matches_direction_cosines():
    rng = np.random.default_rng(3)
    a, b = (q / np.linalg.norm(q) for q in rng.normal(size=(2, 4)))
    a, b = (q if q[0] > 0 else -q for q in (a, b))
    assert np.allclose(direction_cosines(reduced_attitude(compose(a, b))),
                       direction_cosines(a[1:]) @ direction_cosines(b[1:]), atol=1e-14)


def small_gammas():
    return st.lists(st.floats(-0.57, 0.57), min_size=3, max_size=3).map(np.array).filter(
        lambda g: 1 - g @ g >= 0.05**2)


vectors = st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3).map(np.array)


@settings(max_examples=200, deadline=None)
@given(small_gammas(), vectors, vectors)
def test_transformations_round_trip(gamma, omega, tau):
    h_inertial = np.array([0.2, -0.9, 0.3])
    x1, x2 = to_transformed(gamma, omega)
    g, w = to_physical(x1, x2)
    assert np.allclose(g, gamma, rtol=0, atol=1e-12) and np.allclose(w, omega, rtol=0, atol=1e-12)
    assert np.allclose(Gamma_inv(gamma) @ Gamma(gamma), np.eye(3), atol=1e-12)
    u = torque_to_u(gamma, omega, tau, J, h_inertial)
    assert np.allclose(u_to_torque(gamma, omega, u, J, h_inertial), tau, rtol=0, atol=1e-12)


quaternions = st.lists(st.floats(-1, 1), min_size=4, max_size=4).map(np.array).filter(
    lambda q: np.linalg.norm(q) > 0.1 and abs(q[0]) / np.linalg.norm(q) >= 0.05)


@settings(max_examples=200, deadline=None)
@given(quaternions)
def test_reduced_attitude_is_sign_free_and_keeps_the_rotation(q):
    beta = q / np.linalg.norm(q)
    gamma = reduced_attitude(beta)
    assert np.array_equal(gamma, reduced_attitude(-beta))  # Eq. 11: either sign of the quaternion
    b0, bv = beta[0], beta[1:]
    C_beta = 2 * np.outer(bv, bv) + (b0 * b0 - bv @ bv) * np.eye(3) - 2 * b0 * np.array(
        [[0, -bv[2], bv[1]], [bv[2], 0, -bv[0]], [-bv[1], bv[0], 0]])  # Eq. 6
    assert np.allclose(direction_cosines(gamma), C_beta, rtol=0, atol=1e-12)  # Eq. 14
    assert np.allclose(direction_cosines(gamma) @ direction_cosines(-gamma), np.eye(3), atol=1e-12)  # Eq. 12


def test_command_generator_is_the_closed_form_and_its_integrators():
    """state(t) is Eq. 27 and Eq. 29, and x2, x1 are the integrals of u (trapezoids on a fine grid)."""
    gamma, gamma_dot = reduced_attitude(PAPER_BETA), to_transformed(reduced_attitude(PAPER_BETA), PAPER_OMEGA)[1]
    generator = CommandGenerator(gamma, gamma_dot, 0.0, 100.0)
    times = np.linspace(0.0, 100.0, 20001)
    states = [generator.state(t) for t in times]
    x1, x2, u = (np.array([s[i] for s in states]) for i in range(3))
    s = times[:, None] / 100.0
    assert np.allclose(x1, 2 * (1 - s) ** 2 * (0.5 + s) * gamma + (1 - s) ** 2 * s * 100 * gamma_dot, atol=1e-12)
    assert np.allclose(u[:-1], (12 / 100**2 * (s - 0.5) * gamma + 6 / 100 * (s - 2 / 3) * gamma_dot)[:-1], atol=1e-14)
    dt, ramp, rate = times[1] - times[0], u[:-1], x2[:-1]  # u drops to zero at the end itself
    assert np.allclose(gamma_dot + np.cumsum((ramp[1:] + ramp[:-1]) / 2, axis=0) * dt, rate[1:], atol=1e-12)
    assert np.allclose(gamma + np.cumsum((rate[1:] + rate[:-1]) / 2, axis=0) * dt, x1[1:-1], atol=1e-8)
    assert np.allclose(x1[-1], 0, atol=1e-12) and np.all(x2[-1] == 0) and np.all(u[-1] == 0)
    assert generator.state(150.0)[0] == pytest.approx(x1[-1])  # at rest at the target after the end


@given(x1=st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3), x2=st.lists(st.floats(-0.01, 0.01), min_size=3,
       max_size=3), steps=st.integers(2, 60))
def test_the_kept_terminal_plan_is_the_sampled_double_integrator_under_its_inputs(x1, x2, steps):
    """SampledTerminalPlan's states are those the exact zero-order-hold propagation of its own inputs gives
    (Eq. 21 sampled), it is at rest at the origin after `steps` samples, and its first input is the one
    discrete_terminal_input re-solves from the same state."""
    T, start = 0.1, 97.0
    plan = SampledTerminalPlan(np.array(x1), np.array(x2), start, T, steps)
    p, v = np.array(x1), np.array(x2)
    for k in range(steps + 1):
        planned1, planned2, u = plan.state(start + k * T + T / 2 * (k % 2))  # any time inside the sample
        assert np.allclose(planned1, p, atol=1e-9) and np.allclose(planned2, v, atol=1e-9)
        p, v = p + T * v + T * T / 2 * u, v + T * u
    assert np.allclose(plan.state(start + steps * T)[0], 0, atol=1e-9)
    assert np.allclose(plan.state(start + steps * T)[1], 0, atol=1e-9)
    assert np.array_equal(plan.state(start)[2], discrete_terminal_input(np.array(x1), np.array(x2), T, steps))


def test_continuous_closed_loop_reaches_target_exactly():
    """Eq. 24 fed with Eq. 29 continuously, on the independent plant: the target at rest at t_f."""
    gamma0 = reduced_attitude(PAPER_BETA)
    _, gamma_dot0 = to_transformed(gamma0, PAPER_OMEGA)
    h_inertial = inertial_momentum(gamma0, PAPER_OMEGA, np.zeros(3), PAPER_I0, IA * np.ones(3))
    generator_u = lambda t: 12 / 100**2 * (t / 100 - 0.5) * gamma0 + 6 / 100 * (t / 100 - 2 / 3) * gamma_dot0  # noqa: E731

    def rhs(t, y):
        beta, w, W = y[:4], y[4:7], y[7:10]
        tau = u_to_torque(reduced_attitude(beta), w, generator_u(t), J, h_inertial)
        h = PAPER_I0 @ w + IA * W
        w_dot = np.linalg.solve(J, np.cross(h, w) - tau)
        beta_dot = np.concatenate([[-0.5 * w @ beta[1:]], 0.5 * (beta[0] * w + np.cross(beta[1:], w))])
        return np.concatenate([beta_dot, w_dot, tau / IA - w_dot])

    y = solve_ivp(rhs, (0, 100), paper_state(), method="DOP853", rtol=1e-13, atol=1e-15).y[:, -1]
    assert np.linalg.norm(reduced_attitude(y[:4])) <= 1e-10
    assert np.linalg.norm(y[4:7]) <= 1e-10


def fly(config: AutopilotConfig, seconds: float, I0=PAPER_I0, external=None, state=None,
        torque=lambda v: lambda W: wheel_torque(v, W), events: list[str] | None = None,
        noise: np.random.Generator | None = None):
    """The firmware on the reference plant: (angle to the target, body rate, the autopilot); its events
    appended to `events`. With `noise`, a 10 arcsec star tracker and a gyro of 1e-4 rad/s per sample."""
    autopilot = Autopilot(config)
    y, T = paper_state() if state is None else state, config.period
    for k in range(round(seconds / T)):
        gyro, attitude = y[4:7].copy(), y[:4].copy()
        if noise is not None:
            gyro += noise.normal(0.0, 1e-4, 3)
            attitude = compose(attitude, np.r_[1.0, noise.normal(0.0, 2.4e-5, 3)])  # 10 arcsec = 2 x 2.4e-5
        command = autopilot.step(Measurement(k * T, gyro, y[7:10].copy(), attitude / np.linalg.norm(attitude)))
        if events is not None:
            events.extend(command.events)
        y = hold_step(y, k * T, T, torque(command.voltages), I0=I0, external=external)
    return rotation_angle(compose(y[:4], conjugate(config.target))), float(np.linalg.norm(y[4:7])), autopilot


@pytest.mark.slow
def test_sampled_10hz_discrete_guidance_is_exact_and_naive_zoh_is_not():
    exact, exact_rate, _ = fly(config(guidance=Guidance.DISCRETE, terminal_horizon=0.0), 100.0)
    angle, rate, _ = fly(config(guidance=Guidance.DISCRETE), 100.0)
    naive_angle, naive_rate, _ = fly(config(guidance=Guidance.OPEN_LOOP, zoh_midpoint=False),
                                     100.0)
    assert exact <= 5e-9 and exact_rate <= 5e-10  # docs/results.md: re-solved to the last sample
    assert angle <= 3e-8 and rate <= 2e-8  # docs/results.md: the last 3 s flown as planned, the hold's gains
    assert naive_angle == pytest.approx(6.3e-3, rel=0.05)  # docs/results.md: the paper's law only at the samples


@pytest.mark.slow
def test_regulator_rejects_inertia_error_and_disturbance():
    wrong = config(I0=PAPER_I0 * 1.05, guidance=Guidance.OPEN_LOOP)
    disturbance = np.full(3, 1e-4)
    without, _, _ = fly(wrong, 100.0, external=disturbance)
    with_regulator, _, _ = fly(config(I0=PAPER_I0 * 1.05, guidance=Guidance.OPEN_LOOP, regulator=True),
                               100.0, external=disturbance)
    discrete, _, _ = fly(config(I0=PAPER_I0 * 1.05, guidance=Guidance.DISCRETE), 100.0, external=disturbance)
    to_the_end, _, _ = fly(config(I0=PAPER_I0 * 1.05, guidance=Guidance.DISCRETE, terminal_horizon=0.0), 100.0,
                           external=disturbance)
    held, _, _ = fly(config(I0=PAPER_I0 * 1.05, guidance=Guidance.DISCRETE), 120.0, external=disturbance)
    # docs/results.md: 0.080 rad open loop, 5.3e-4 rad with the regulator, 5.5e-5 rad re-planning (1.0e-6 rad
    # re-planning to the last sample), 1.9e-6 rad after 20 s of HOLD
    assert without == pytest.approx(0.080, rel=0.05)
    assert with_regulator == pytest.approx(5.3e-4, rel=0.05)
    assert discrete == pytest.approx(5.5e-5, rel=0.1)
    assert to_the_end == pytest.approx(1.0e-6, rel=0.1)
    assert held == pytest.approx(1.9e-6, rel=0.1)


def test_appendix_c_accepts_the_paper_case_and_rejects_a_high_tumble():
    gamma = reduced_attitude(PAPER_BETA)
    _, gamma_dot = to_transformed(gamma, PAPER_OMEGA)
    assert singularity_test(gamma, gamma_dot, 0.0, 100.0).safe(0.1)
    tumble = to_transformed(gamma, np.array([0.2, 0.15, -0.1]))[1]
    report = singularity_test(gamma, tumble, 0.0, 100.0)
    assert not report.safe(0.1) and report.extrema_times
    # the Appendix C prediction agrees with a dense evaluation of Eq. 27
    t = np.linspace(0, 100, 20001)[:, None]
    s = t / 100
    x1 = 2 * (1 - s) ** 2 * (0.5 + s) * gamma + (1 - s) ** 2 * s * 100 * tumble
    assert report.min_gamma0 == pytest.approx(np.sqrt(max(0, 1 - np.max(np.sum(x1**2, axis=1)))), abs=1e-6)


def arrival_error(autopilot: Autopilot, events: list[str]) -> float:
    """The attitude error the firmware measured when it declared HOLD."""
    return float(next(e for e in events if "-> HOLD: at the target:" in e).split("target: ")[1].split(" rad")[0])


@pytest.mark.slow
def test_saturation_reset_re_plans_while_saturated_and_arrives_at_the_target():
    """Drivers that give half their rated current: the plan, made for the rated wheels, saturates them; the
    reset re-plans from the saturated state while they are saturated, at most once a second, asking less
    of them each time, and arrives on the target where without it the regulator arrives 5e-5 rad off."""
    degraded = lambda v: lambda W: wheel_torque(v, W, current_limit=I_MAX / 2)  # noqa: E731
    fast = {"guidance": Guidance.OPEN_LOOP, "regulator": True, "t_final": 40.0}
    events: list[str] = []
    angle, _, autopilot = fly(config(**fast), 120.0, torque=degraded, events=events)
    plain: list[str] = []
    _, _, without = fly(config(**fast, saturation_reset=False), 120.0, torque=degraded, events=plain)
    replans = [float(e.split()[0][2:]) for e in events if "saturated: re-planned" in e]
    assert len(replans) == autopilot.replans >= 1 and np.all(np.diff(replans) >= 1.0)
    assert arrival_error(autopilot, events) <= 1e-6 and angle <= 1e-6 and autopilot.mode.name == "HOLD"
    assert without.replans == 0 and arrival_error(without, plain) > 1e-5


@pytest.mark.slow
def test_noisy_sensors_do_not_drive_the_last_samples_of_a_slew_into_saturation():
    """Re-solved from each measurement, the terminal input's gain on sensor noise grows as 1 / (time to
    go)^2: over the last half second a 10 arcsec star tracker and a tactical gyro asked for more torque
    than the wheels give. Over its last seconds the firmware flies the plan as it stands with the hold's
    gains on its deviation: no saturation, HOLD at the planned 100 s, and a body rate there no larger
    than the gyro's noise lets one know it."""
    events: list[str] = []
    angle, rate, autopilot = fly(config(guidance=Guidance.DISCRETE), 100.5, events=events,
                                 noise=np.random.default_rng(7))
    assert not [e for e in events if "saturated" in e] and autopilot.replans == 0
    assert any(e.startswith("t=100.000 s SLEW -> HOLD") for e in events), events
    assert angle < 2e-4 and rate < 2e-4


@pytest.mark.slow
def test_any_target_attitude_is_reached():
    """The attitude is expressed relative to the target frame (the paper's freely chosen inertial frame)."""
    target = np.array([np.cos(np.radians(15)), 0.0, 0.0, np.sin(np.radians(15))])  # 30 deg about z
    cfg = config(guidance=Guidance.DISCRETE, target=target, t_final=60.0)
    planner, k = Autopilot(cfg), 0
    while (command := planner.step(Measurement(k * cfg.period, np.zeros(3), np.zeros(3), PAPER_BETA))).planning:
        k += 1  # the arrival is announced once the plan, made in the background, is made
    angle, _, autopilot = fly(cfg, command.t_final + 1.0, state=np.concatenate([PAPER_BETA, np.zeros(6)]))
    assert angle <= 1e-7 and autopilot.mode.name == "HOLD"
    assert rotation_angle(compose(PAPER_BETA, conjugate(target))) > 0.5  # and not the identity


def test_modes_safe_on_missing_data_and_back():
    autopilot = Autopilot(config())
    good = dict(gyro=PAPER_OMEGA, tach=np.zeros(3), attitude=PAPER_BETA)
    assert autopilot.step(Measurement(0.0, **good)).mode.name == "SLEW"
    for k in range(1, 4):
        command = autopilot.step(Measurement(0.1 * k, None, None, None))
    assert command.mode.name == "SAFE" and np.all(command.voltages == 0)
    assert any("no valid gyro or tachometer data for 3 cycles" in e for e in command.events)
    command = autopilot.step(Measurement(0.4, **good))
    assert command.mode.name == "SLEW" and any("SAFE -> SLEW" in e for e in command.events)


def test_momentum_beyond_the_wheels_storage_is_refused_at_once_with_the_numbers():
    """|h| above what a wheel can hold at rest at the target: SAFE at t = 0, the refusal saying why."""
    omega = np.array([0.0, 0.0, 1.0]) * 0.97 * IA * OMEGA_MAX / PAPER_I0[2, 2]  # wheel 3 would need 97 %
    command = Autopilot(config(t_final=200.0)).step(Measurement(0.0, omega, np.zeros(3), np.array([1.0, 0, 0, 0])))
    assert command.mode.name == "SAFE" and command.torque @ omega > 0  # damping: the wheels take the momentum
    refusal = next(e for e in command.events if "guidance refused" in e)
    assert "exceeds what the wheels can store" in refusal and "wheel 3 would turn at 6" in refusal
    assert f"0.95 x Omega_max = {0.95 * OMEGA_MAX:.6g} rad/s" in refusal  # the digits that show the difference


def test_a_refusal_the_wheels_cannot_mend_is_said_once_and_not_planned_again():
    """In SAFE for momentum beyond the wheels' storage, with the momentum unchanged: one refusal and
    transition, one note that SAFE damps and will not retry, one that it is not at rest by its bound (the
    measurements here never change), no note repeated (past t_final too), and no planning after the first."""
    omega = np.array([0.0, 0.0, 1.0]) * 0.97 * IA * OMEGA_MAX / PAPER_I0[2, 2]
    autopilot = Autopilot(config(t_final=100.0, belief=FIX_TAKEN_AS_TRUE))  # a spin with a fixed attitude
    plans = []
    planned = autopilot.planner.planning
    autopilot.planner.planning = lambda *a, **k: plans.append(a) or planned(*a, **k)
    events = []
    for k in range(3000):  # 300 s, past the damping's bound of 268 s
        events += autopilot.step(Measurement(k * 0.1, omega, np.zeros(3), np.array([1.0, 0, 0, 0]))).events
    assert autopilot.mode.name == "SAFE"
    assert len(events) == 3 and "guidance refused" in events[0], events
    assert "SAFE: damping the body rate" in events[1] and "no retry: the wheels cannot store" in events[1]
    assert "SAFE: not at rest" in events[2] and "they cannot store the body's momentum here" in events[2]
    assert len(plans) == 1


def estimate(attitude=PAPER_BETA, omega=PAPER_OMEGA, time=0.0):
    return Estimate(time, np.asarray(attitude, float), np.asarray(omega, float), np.zeros(3))


def h_target(e: Estimate) -> np.ndarray:
    return inertial_momentum(reduced_attitude(e.attitude), e.omega, e.Omega, PAPER_I0, IA * np.ones(3))


def until_planned(autopilot: Autopilot, measurement: Measurement) -> tuple[Command, list[str], float]:
    """Steps on the same measurement, time going on, until the plan made in the background is taken up:
    the command then, every event until then, and when it was."""
    events, k, period = [], 0, autopilot.config.period
    while True:
        command = autopilot.step(dataclasses.replace(measurement, time=measurement.time + k * period))
        events += command.events
        if not command.planning:
            return command, events, measurement.time + k * period
        k += 1


def test_every_plan_is_within_the_wheels_and_an_arrival_they_cannot_meet_is_moved():
    planner = Planner(config(t_final=40.0))
    e = estimate()
    flight = planner.plan(e, h_target(e), 40.0)
    assert 60.0 < flight.arrival < 90.0 and flight.why.startswith("the wheels cannot give")
    (leg,) = flight.legs
    assert planner.excess(leg.plan, leg.h) <= 1.0
    assert planner.excess(CommandGenerator(*to_transformed(reduced_attitude(PAPER_BETA), PAPER_OMEGA), 0.0,
                                           0.98 * flight.arrival), leg.h) > 1.0  # and not much earlier
    autopilot = Autopilot(config(t_final=40.0))
    command, events, when = until_planned(autopilot, Measurement(0.0, PAPER_OMEGA, np.zeros(3), PAPER_BETA))
    # the body held still while time went on: the slew is made from the state of the step it is taken up in,
    # as long again from then, and within the wheels
    (flown,) = autopilot.legs
    assert 0.0 < when < 1.0 and flown.plan.start == when and autopilot.planner.excess(flown.plan, flown.h) <= 1.0
    assert command.t_final == pytest.approx(when + flight.arrival, rel=0.01) and command.arrival_moved
    assert command.late_plans == 0  # made within the plan's deadline
    assert any(f"arrival moved from 40.00 s to {command.t_final:.2f} s" in e for e in events)
    paper = planner.plan(e, h_target(e), 100.0)
    assert paper.arrival == 100.0 and paper.why == ""  # the paper's case flies as asked


def test_braking_torque_is_bang_bang_within_the_envelope_and_takes_energy_out():
    from firmware_model.detumble import braking_torque

    omega, Omega = np.array([0.1, -0.05, 0.08]), np.array([100.0, -300.0, 590.0])
    tau = braking_torque(omega, Omega, J, WHEELS, 0.1, TORQUE_MARGIN)
    available = WHEELS.available_torque(Omega, tau)
    assert np.allclose(np.abs(tau), TORQUE_MARGIN * available)  # each wheel as hard as it can
    assert np.all(np.sign(tau) == np.sign(omega)) and available[2] < available[0]  # wheel 3 near its top speed
    h = PAPER_I0 @ omega + IA * Omega
    omega_dot = np.linalg.solve(J, np.cross(h, omega) - tau)  # Eq. 3
    assert omega @ J @ omega_dot == pytest.approx(-omega @ tau) and omega @ tau > 0  # the energy falls
    slow = np.array([1e-5, -2e-5, 0.0])
    assert np.allclose(braking_torque(slow, Omega, J, WHEELS, 0.1, TORQUE_MARGIN), np.diag(J) / 0.2 * slow)


def test_a_predicted_coast_is_the_torque_free_motion_integrated_here():
    """predict_coast against DOP853 on Eqs. 1-4 and 9 with no wheel torque: 30 s of a 0.35 rad/s tumble with
    the wheels spinning, to the model's RK4 accuracy, and the inertial momentum kept (Eq. 13)."""
    from firmware_model.detumble import Stop, predict_coast
    from firmware_model.work import finished

    start = Stop(2.0, PAPER_BETA, np.array([-0.14, -0.31, 0.06]), np.array([40.0, -120.0, 250.0]))
    end = finished(predict_coast(start, 32.05, PAPER_I0, J, WHEELS, 0.1))
    y = hold_step(np.concatenate([start.attitude, start.omega, start.Omega]), 2.0, 30.05, lambda W: np.zeros(3))
    assert end.time == 32.05
    assert np.allclose(end.omega, y[4:7], atol=1e-8) and np.allclose(end.Omega, y[7:10], atol=1e-6)
    assert rotation_angle(compose(end.attitude, conjugate(y[:4]))) < 1e-7

    def h_inertial(s: Stop) -> np.ndarray:
        gamma = reduced_attitude(s.attitude)
        return inertial_momentum(gamma, s.omega, s.Omega, PAPER_I0, IA * np.ones(3))
    assert np.allclose(h_inertial(end), h_inertial(start), atol=1e-8)


def test_a_planned_detumble_after_a_coast_is_the_detumble_from_the_coasted_state():
    """A plan asked to brake later: the body coasts until then (predict_coast) and the detumble and slew
    are what a plan asked at that state would be; the flight carries when its braking starts."""
    from firmware_model.detumble import Stop, predict_coast
    from firmware_model.work import finished

    omega = PAPER_OMEGA / np.linalg.norm(PAPER_OMEGA) * 0.12
    e = Estimate(0.0, PAPER_BETA, omega, np.zeros(3))
    cfg = config(guidance=Guidance.DISCRETE)
    planner = Planner(cfg)
    later = planner.plan(e, h_target(e), 100.0, brake_at=10.0)
    coasted = finished(predict_coast(Stop(0.0, PAPER_BETA, omega, np.zeros(3)), 10.0, cfg.I0, cfg.J, cfg.wheels,
                                     cfg.period))
    there = planner.plan(Estimate(10.0, coasted.attitude, coasted.omega, coasted.Omega), h_target(e), 100.0)
    assert later.detumble and later.brake_at == 10.0 and there.brake_at is None
    assert later.arrival == there.arrival and later.legs[0].plan.start == there.legs[0].plan.start
    assert planner.plan(e, h_target(e), 100.0).brake_at is None


@pytest.mark.slow
def test_a_tumble_ten_times_the_papers_is_braked_then_slewed_to_the_target():
    """The user's case: |omega(0)| = 0.12 rad/s, a third of a wheel's storage: braked at once (not SAFE),
    the arrival it can meet announced once planned, braking meanwhile, then the target at rest at that time."""
    omega = PAPER_OMEGA / np.linalg.norm(PAPER_OMEGA) * 0.12
    state = np.concatenate([PAPER_BETA, omega, np.zeros(3)])
    first, _, when = until_planned(Autopilot(config(guidance=Guidance.DISCRETE)),
                                   Measurement(0.0, omega, np.zeros(3), PAPER_BETA))
    assert first.mode.name == "DETUMBLE" and first.t_final > 100.0 and first.arrival_moved
    assert when <= 5.0  # 150 units of planning at 5 a step: braking meanwhile, long before the body stops
    angle, rate, autopilot = fly(config(guidance=Guidance.DISCRETE), first.t_final + 10.0, state=state)
    assert angle <= 1e-6 and rate <= 1e-6 and autopilot.mode.name == "HOLD" and autopilot.replans == 0
    assert autopilot.t_final == pytest.approx(first.t_final, abs=1.0)  # the arrival announced at t = 0 held


@pytest.mark.slow
def test_a_start_near_180_deg_flies_through_an_intermediate_attitude():
    """At rest 179 deg from the target (gamma0 = 0.009): two legs of about 90 deg each, not a refusal."""
    start = np.concatenate([[np.cos(np.radians(89.5))], np.sin(np.radians(89.5)) * np.array([0.0, 0.6, 0.8])])
    flight = Planner(config(t_final=60.0)).plan(estimate(start, np.zeros(3)), np.zeros(3), 60.0)
    assert len(flight.legs) == 2 and np.allclose(flight.legs[0].frame, halfway(start, np.array([1.0, 0, 0, 0])))
    assert rotation_angle(compose(flight.legs[0].frame, conjugate(start))) == pytest.approx(np.radians(89.5))
    state = np.concatenate([start, np.zeros(6)])
    angle, rate, autopilot = fly(config(guidance=Guidance.DISCRETE, t_final=60.0), flight.arrival + 10.0,
                                 state=state)
    assert angle <= 1e-6 and rate <= 1e-6 and autopilot.mode.name == "HOLD"


def test_at_the_planned_arrival_off_the_target_it_re_plans_rather_than_hold():
    autopilot = Autopilot(config(t_final=60.0, belief=FIX_TAKEN_AS_TRUE))  # the attitude jumps, the gyro still
    rest = dict(gyro=np.zeros(3), tach=np.zeros(3))
    first, _, _ = until_planned(autopilot, Measurement(0.0, attitude=np.array([np.cos(0.1), np.sin(0.1), 0.0, 0.0]),
                                                       **rest))
    assert first.t_final == 60.0 and not first.arrival_moved
    command, events, _ = until_planned(autopilot, Measurement(60.0, attitude=np.array([np.cos(0.05), np.sin(0.05),
                                                                                        0.0, 0.0]), **rest))
    assert command.mode.name == "SLEW" and command.replans == 1 and command.t_final > 60.0
    assert any("at the planned arrival 0.1 rad" in e and "re-planned" in e for e in events)
    command = autopilot.step(Measurement(command.t_final, attitude=np.array([1.0, 0, 0, 0]), **rest))
    assert command.mode.name == "HOLD"


def test_the_planners_check_of_all_samples_at_once_is_the_per_sample_arithmetic():
    """The planner checks a plan on all its samples at once; the same check written sample by sample with
    the firmware's own functions (Eqs. 2, 15, 22-24) gives the same excess."""
    from firmware_model.attitude import body_momentum
    from firmware_model.planner import SPEED_MARGIN, sample_times

    cfg = config(t_final=60.0)
    planner, w = Planner(cfg), cfg.wheels
    e = estimate()
    h = h_target(e)
    x1, x2 = to_transformed(reduced_attitude(e.attitude), e.omega)
    for end in (30.0, 60.0, 100.0):
        plan = CommandGenerator(x1, x2, 0.0, end)
        worst = 0.0
        for t in sample_times(plan):
            p1, p2, u = plan.state(t)
            gamma, omega = to_physical(p1, p2)
            tau = u_to_torque(gamma, omega, u, cfg.J, h)
            Omega = (body_momentum(gamma, h) - cfg.I0 @ omega) / w.IA
            available = np.maximum(w.available_torque(Omega, tau), 1e-12)
            speed = float(np.max(np.abs(Omega))) / (SPEED_MARGIN * w.Omega_max)
            worst = max(worst, float(np.max(np.abs(tau) / available)) / TORQUE_MARGIN, speed * speed)
        assert planner.excess(plan, h) == pytest.approx(worst, rel=1e-12)


def test_the_planners_samples_find_a_plans_largest_torque():
    """Eq. 29's ramp of u ends at its largest the instant before the plan's end (at the end it is at rest):
    the planner's check sees it, to 0.1 % of what a dense grid of the plan finds. Checked at 64 points
    from start to end alone, a short slew's last second went unseen (envelope case 316 peaked at 0.1723
    N m against the 0.17 margin)."""
    from firmware_model.attitude import body_momentum

    cfg = config(t_final=60.0)
    planner, e = Planner(cfg), estimate()
    h = h_target(e)
    x1 = np.array([0.3, 0.2, 0.1])
    for end in (30.0, 60.0, 100.0):
        plan = CommandGenerator(x1, -1.5 * x1 / end, 0.0, end)  # turning towards the target: u ramps from 0
        dense = 0.0
        for t in np.linspace(0.0, end - 1e-6, 4001):
            p1, p2, u = plan.state(t)
            gamma, omega = to_physical(p1, p2)
            tau = u_to_torque(gamma, omega, u, cfg.J, h)
            Omega = (body_momentum(gamma, h) - cfg.I0 @ omega) / cfg.wheels.IA
            dense = max(dense, float(np.max(np.abs(tau) / cfg.wheels.available_torque(Omega, tau))) / TORQUE_MARGIN)
        assert dense <= planner.excess(plan, h) * (1 + 1e-3)


def test_a_plans_states_at_many_times_are_its_state_at_each():
    """The planner's vectorised sampling of a plan against `state(t)`, for the command generator, a
    quintic restart and a path of several segments, before, inside and after the plan."""
    from firmware_model.path import path_trajectory
    from firmware_model.trajectory import Trajectory, quintic

    x1, x2 = to_transformed(reduced_attitude(PAPER_BETA), PAPER_OMEGA)
    zero = np.zeros(3)
    plans = [CommandGenerator(x1, x2, 0.0, 100.0),
             Trajectory((quintic(5.0, 60.0, (x1, x2, np.full(3, 1e-5)), (zero, zero, zero)),)),
             path_trajectory(x1, x2, 0.0, [(30.0, 0.5 * x1), (60.0, 0.2 * x1)], 100.0, 0.1)]
    for plan in plans:
        times = np.concatenate([np.linspace(plan.start - 1.0, plan.end + 1.0, 97), [plan.start, plan.end]])
        vectorised = plan.states(times)
        for j, t in enumerate(times):
            for a, b in zip(plan.state(t), vectorised):
                assert np.allclose(a, b[j], rtol=1e-12, atol=1e-15), (type(plan).__name__, t)
