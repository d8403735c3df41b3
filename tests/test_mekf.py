"""The gyro-stellar filter (firmware_model.mekf) against independent computations: the discrete Riccati
equation of the one-axis attitude + bias model (Farrenkopf), the filter's consistency over simulated
noise of its own belief (NEES in its chi-square band), a bias it must learn, the gate, an outage."""

import math

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are
from scipy.stats import chi2

from firmware_model.attitude import compose, rotation_angle
from firmware_model.config import ARCSEC, DEFAULT_BELIEF
from firmware_model.estimator import AttitudeEstimator, Measurement
from firmware_model.hold import HoldFilter
from firmware_model.mekf import GyroStellarFilter, SensorBelief, attitude_error, rotation

PERIOD = 0.1
OMEGA = np.array([0.01, -0.02, 0.015])  # rad/s, the simulated body's
TACTICAL = SensorBelief(gyro_noise_density=4.4e-5, gyro_bias_random_walk=1e-7, st_noise=10 * ARCSEC,
                        bias_sigma=4.8e-6, gate=chi2.ppf(1 - 1e-4, 3))  # issue 21's set T, fixes at 5 Hz
GOOD = SensorBelief(gyro_noise_density=1e-6, gyro_bias_random_walk=1e-8, st_noise=5 * ARCSEC, bias_sigma=4.8e-6,
                    gate=chi2.ppf(1 - 1e-4, 3))  # set N, fixes at 2 Hz


def riccati_posterior(belief: SensorBelief, interval: float) -> np.ndarray:
    """The steady-state posterior covariance of one axis's (attitude, bias) after a fix, from scipy's DARE."""
    phi = np.array([[1.0, -interval], [0.0, 1.0]])
    q = belief.process_noise(interval)[np.ix_([0, 3], [0, 3])]
    h, r = np.array([[1.0, 0.0]]), np.array([[belief.st_noise ** 2]])
    prior = solve_discrete_are(phi.T, h.T, q, r)
    return prior - prior @ h.T @ np.linalg.solve(h @ prior @ h.T + r, h @ prior)


@pytest.mark.parametrize("belief, every, bound", [(TACTICAL, 2, 2.8e-5), (GOOD, 5, 4.4e-6)])
def test_the_steady_state_covariance_is_the_discrete_riccati_solution(belief, every, bound):
    """A constant rate about one axis, a fix every `every` cycles: after a fix the filter's sigmas are the
    DARE's to 1 %, and the attitude's is issue 21's printed bound."""
    f = GyroStellarFilter(belief)
    f.start(np.array([1.0, 0.0, 0.0, 0.0]))
    for k in range(1, 20001):  # 2000 s: the bias's covariance settles over minutes
        f.propagate(np.array([0.02, 0.0, 0.0]), PERIOD)
        if k % every == 0:
            f.update(f.attitude)
    expected = np.sqrt(np.diag(riccati_posterior(belief, every * PERIOD)))
    assert f.sigma[0] == pytest.approx(expected[0], rel=0.01) and f.sigma[3] == pytest.approx(expected[1], rel=0.01)
    assert f.sigma[:3] == pytest.approx(f.sigma[0], rel=0.01)  # the other axes, turned about x, alike
    assert expected[0] == pytest.approx(bound, rel=0.02)


def simulate(belief: SensorBelief, bias: np.ndarray, steps: int, every: int, rng: np.random.Generator,
             outliers: dict[int, float] | None = None,
             latency: int = 0) -> tuple[GyroStellarFilter, list[float], np.ndarray, np.ndarray]:
    """The filter on a body turning at a constant rate with a gyro and star tracker drawn from `belief`
    (the plant's noise model: a white sample of density / sqrt(period), the bias walking), each fix
    handed to the filter `latency` cycles after its exposure with its tag; returns the filter, the NEES of
    the attitude and bias after each fix, and the true attitude and bias at the end."""
    omega = OMEGA
    truth = np.array([1.0, 0.0, 0.0, 0.0])
    f, nees = GyroStellarFilter(belief), []
    f.start(compose(rotation(rng.normal(0, belief.st_noise, 3)), truth))
    in_flight: list[tuple[int, float, np.ndarray]] = []  # (cycle due, exposure, fix)
    for k in range(1, steps + 1):
        truth = compose(rotation(omega * PERIOD), truth)
        bias = bias + belief.gyro_bias_random_walk * math.sqrt(PERIOD) * rng.normal(size=3)
        f.propagate(omega + bias + belief.gyro_noise_density / math.sqrt(PERIOD) * rng.normal(size=3), PERIOD)
        if k % every == 0:
            error = rotation(rng.normal(0, belief.st_noise, 3) + np.eye(3)[0] * (outliers or {}).get(k, 0.0))
            in_flight.append((k + latency, k * PERIOD, compose(error, truth)))
        if in_flight and in_flight[0][0] == k:
            _, exposure, fix = in_flight.pop(0)
            f.update(fix, exposure)
            e = np.concatenate([attitude_error(truth, f.attitude), bias - f.bias])
            nees.append(float(e @ np.linalg.solve(f.covariance, e)))
    return f, nees, truth, bias


def test_the_filter_is_consistent_with_its_own_noise():
    """50 runs of 60 s with the tactical set's noise: the mean NEES (6 states) at the last fix inside the
    two-sided 95 % chi-square band of 6 x 50 degrees of freedom, and over the last 20 s of every run."""
    rng = np.random.default_rng(21)
    last, late = [], []
    for _ in range(50):
        _, nees, _, _ = simulate(TACTICAL, rng.normal(0, TACTICAL.bias_sigma, 3), 600, 2, rng)
        last.append(nees[-1])
        late.extend(nees[-100:])
    low, high = chi2.ppf([0.025, 0.975], 6 * 50) / 50
    assert low <= np.mean(last) <= high
    assert low <= np.mean(late) <= high


def test_a_turn_on_bias_is_learned_and_the_rate_handed_on_is_the_gyro_less_it():
    f, _, _, bias = simulate(GOOD, np.array([4e-6, -6e-6, 2e-6]), 3000, 5, np.random.default_rng(3))
    assert np.all(np.abs(f.bias - bias) <= 3 * f.sigma[3:])
    assert np.all(f.sigma[3:] < 0.2 * GOOD.bias_sigma)  # it knows the bias far better than at turn-on
    assert f.rate(np.array([1e-3, 0.0, 0.0])) == pytest.approx(np.array([1e-3, 0.0, 0.0]) - f.bias)


def test_the_gate_refuses_a_fix_inconsistent_with_the_prediction():
    """A fix 0.05 deg off along x at cycle 400, among consistent ones: refused and counted, the estimate
    as the gyro carried it; the consistent fixes of 60 s all taken (a gate at 1e-4 refuses none of 300)."""
    f, _, _, _ = simulate(TACTICAL, np.zeros(3), 600, 2, np.random.default_rng(5), outliers={400: math.radians(0.05)})
    assert f.rejected == 1


def test_an_outage_grows_the_covariance_and_the_next_fix_recovers_the_attitude():
    """30 s without fixes, the body turning on: the attitude's sigma grows every cycle; the next fix is
    taken and brings the estimate back towards the truth."""
    rng = np.random.default_rng(8)
    f, _, truth, bias = simulate(GOOD, np.zeros(3), 600, 5, rng)
    before = f.sigma[0]
    grown = []
    for _ in range(300):
        truth = compose(rotation(OMEGA * PERIOD), truth)
        f.propagate(OMEGA + bias + GOOD.gyro_noise_density / math.sqrt(PERIOD) * rng.normal(size=3), PERIOD)
        grown.append(f.sigma[0])
    assert np.all(np.diff(grown) > 0) and grown[-1] > 2 * before
    drifted = rotation_angle(compose(f.attitude, np.concatenate([[truth[0]], -truth[1:]])))
    update = f.update(truth)
    assert update.accepted and f.sigma[0] < grown[-1]
    assert rotation_angle(compose(f.attitude, np.concatenate([[truth[0]], -truth[1:]]))) < drifted


def test_the_estimator_starts_at_the_first_fix_and_reports_its_fixes():
    estimator = AttitudeEstimator(PERIOD, 3, DEFAULT_BELIEF)
    still = np.zeros(3)
    assert estimator.update(Measurement(0.0, still, still, None)) is None  # no attitude yet
    first = estimator.update(Measurement(0.1, still, still, np.array([0.0, 1.0, 0.0, 0.0])))
    assert first is not None and first.attitude == pytest.approx([0.0, 1.0, 0.0, 0.0]) and estimator.fix is None
    estimator.update(Measurement(0.2, still, still, np.array([0.0, 1.0, 0.0, 0.0])))
    assert estimator.fix is not None and estimator.fix.accepted


def test_a_scenario_without_an_estimator_section_loads_the_firmwares_default_belief():
    from hil.flight.config import autopilot_config
    from hil.scenario.library import library, load_scenario

    assert autopilot_config(load_scenario(library()["rest_to_rest"])).belief == DEFAULT_BELIEF


def test_the_lqg_holds_steady_state_covariance_is_the_discrete_riccati_solution():
    """The hold's filter with a fix and a gyro sample every cycle: its covariance before each update
    settles where scipy's discrete Riccati solution puts it (the tactical gyro and 10 arcsec tracker of
    paper_dispersed, the LQG hold's belief of 1e-6 rad/s^2/sqrt(Hz))."""
    held = HoldFilter(0.1, 4.4e-5, 10 * ARCSEC, 1e-6)
    held.start(np.zeros(3), np.zeros(3))
    for _ in range(5000):
        held.correct(np.zeros(3), np.zeros(3))
        held.predict(np.zeros(3))
    prior = solve_discrete_are(held.A.T, np.eye(2), held.Q, np.diag([held.r_fix, held.r_rate]))
    assert held.P == pytest.approx(prior, rel=0.01)
    assert math.sqrt(prior[1, 1]) < 0.1 * math.sqrt(held.r_rate)  # its rate: ten times better than a gyro sample
