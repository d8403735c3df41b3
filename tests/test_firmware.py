"""The firmware model against the paper's printed numbers, closed forms and an independent scipy plant."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from firmware_model.attitude import (
    Gamma,
    Gamma_inv,
    compose,
    direction_cosines,
    inertial_momentum,
    reduced_attitude,
    rotation_angle,
)
from firmware_model.autopilot import Autopilot, AutopilotConfig, Guidance, Measurement
from firmware_model.linearization import to_physical, to_transformed, torque_to_u, u_to_torque
from firmware_model.terminal import CommandGenerator, GuidanceRefusedError, plan_terminal, singularity_test
from firmware_model.wheels import WheelModel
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


def test_command_generator_integrates_to_the_closed_form():
    gamma, gamma_dot = reduced_attitude(PAPER_BETA), to_transformed(reduced_attitude(PAPER_BETA), PAPER_OMEGA)[1]
    generator = CommandGenerator(gamma, gamma_dot, 0.0, 100.0)
    for k in range(1, 1001):
        generator.advance(0.1)
        s = k * 0.1 / 100.0
        x1 = 2 * (1 - s) ** 2 * (0.5 + s) * gamma + (1 - s) ** 2 * s * 100 * gamma_dot  # Eq. 27
        u = 12 / 100**2 * (s - 0.5) * gamma + 6 / 100 * (s - 2 / 3) * gamma_dot  # Eq. 29
        assert np.allclose(generator.x1, x1, atol=1e-12)
        if k < 1000:
            assert np.allclose(generator.u, u, atol=1e-14)
    assert np.allclose(generator.x1, 0, atol=1e-12) and np.allclose(generator.x2, 0, atol=1e-13)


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


def fly(config: AutopilotConfig, seconds: float, I0=PAPER_I0, external=None):
    autopilot = Autopilot(config)
    y, T = paper_state(), config.period
    steps = round(seconds / T)
    for k in range(steps):
        command = autopilot.step(Measurement(k * T, y[4:7].copy(), y[7:10].copy(), y[:4].copy()))
        y = hold_step(y, k * T, T, lambda W, v=command.voltages: wheel_torque(v, W), I0=I0, external=external)
    return rotation_angle(y[:4]), float(np.linalg.norm(y[4:7])), autopilot


@pytest.mark.slow
def test_sampled_10hz_discrete_guidance_is_exact_and_naive_zoh_is_not():
    angle, rate, _ = fly(config(guidance=Guidance.DISCRETE), 100.0)
    naive_angle, naive_rate, _ = fly(config(guidance=Guidance.OPEN_LOOP, zoh_midpoint=False),
                                     100.0)
    assert angle <= 5e-9 and rate <= 5e-10  # the README: 2.8e-9 rad, 1.3e-10 rad/s
    assert naive_angle == pytest.approx(6.3e-3, rel=0.05)  # the README: the paper's law only at the samples


@pytest.mark.slow
def test_regulator_rejects_inertia_error_and_disturbance():
    wrong = config(I0=PAPER_I0 * 1.05, guidance=Guidance.OPEN_LOOP)
    disturbance = np.full(3, 1e-4)
    without, _, _ = fly(wrong, 100.0, external=disturbance)
    with_regulator, _, _ = fly(config(I0=PAPER_I0 * 1.05, guidance=Guidance.OPEN_LOOP, regulator=True),
                               100.0, external=disturbance)
    discrete, _, _ = fly(config(I0=PAPER_I0 * 1.05, guidance=Guidance.DISCRETE), 100.0, external=disturbance)
    # the README's figures: 0.080 rad open loop, 5.3e-4 rad with the regulator, 1.0e-6 rad re-planning
    assert without == pytest.approx(0.080, rel=0.05)
    assert with_regulator == pytest.approx(5.3e-4, rel=0.05)
    assert discrete == pytest.approx(1.0e-6, rel=0.1)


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
    with pytest.raises(GuidanceRefusedError, match="Appendix C"):
        plan_terminal(gamma, tumble, 0.0, 100.0, 0.1, fallback=False)
    plan, _, used_fallback = plan_terminal(gamma, tumble, 0.0, 100.0, 0.1, fallback=True)
    assert used_fallback and np.all(1 - np.sum(plan.sample(2000) ** 2, axis=1) > 0.1**2)
    assert np.allclose(plan.state(100.0)[0], 0, atol=1e-12)


@pytest.mark.slow
def test_saturation_reset_reaches_the_target_in_the_extended_time():
    """The paper's slew in 40 s asks for ~0.5 N m of 0.2 N m wheels."""
    fast = {"guidance": Guidance.OPEN_LOOP, "regulator": True, "t_final": 40.0}
    angle, _, autopilot = fly(config(**fast), 70.0)
    stuck, _, without = fly(config(**fast, saturation_reset=False), 70.0)
    assert 40.0 < autopilot.t_final < 70.0 and autopilot.replans >= 1
    assert angle <= 1e-6
    assert without.replans == 0 and stuck > 1e-4


@pytest.mark.slow
def test_any_target_attitude_is_reached():
    """The attitude is expressed relative to the target frame (the paper's freely chosen inertial frame)."""
    from firmware_model.attitude import conjugate

    target = np.array([np.cos(np.radians(15)), 0.0, 0.0, np.sin(np.radians(15))])  # 30 deg about z
    autopilot = Autopilot(config(guidance=Guidance.DISCRETE, target=target, t_final=60.0))
    y, T = np.concatenate([PAPER_BETA, np.zeros(6)]), 0.1
    for k in range(600):
        command = autopilot.step(Measurement(k * T, y[4:7].copy(), y[7:10].copy(), y[:4].copy()))
        y = hold_step(y, k * T, T, lambda W, v=command.voltages: wheel_torque(v, W))
    assert rotation_angle(compose(y[:4], conjugate(target))) <= 1e-7
    assert rotation_angle(y[:4]) > 0.5  # and not the identity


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


def test_detumble_beyond_the_wheels_is_refused_with_its_reason():
    autopilot = Autopilot(config(t_final=200.0, fallback=True))
    tumble = Measurement(0.0, np.full(3, 0.03), np.zeros(3), PAPER_BETA)
    command = autopilot.step(tumble)
    assert command.mode.name == "SAFE" and np.all(command.voltages == 0)
    assert any("no detumble within the wheels' torque and speed limits" in e for e in command.events)
    gentle = config(t_final=200.0, fallback=True, min_gamma0=0.3)
    command = Autopilot(gentle).step(Measurement(0.0, np.full(3, 0.02), np.zeros(3), PAPER_BETA))
    assert command.mode.name == "SLEW" and any("detumbling first" in e for e in command.events)
