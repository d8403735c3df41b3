"""The campaign's samplers against their distributions (goodness of fit at fixed seeds), the physics of
what they draw, and the cases drawn from a campaign: the same alone as in order."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from hil import quaternion
from hil.campaign import sampling
from hil.campaign.cases import case, final_momentum, generator
from hil.campaign.loading import load_campaign
from hil.running.runner import run_scenario
from hil.scenario.library import load_scenario

N = 20_000
P_MIN = 1e-3  # a sampler this far from its distribution fails; at fixed seeds the test cannot flicker


def rng(seed: int = 1) -> np.random.Generator:
    return np.random.default_rng(seed)


def rotation_angle(q: np.ndarray) -> np.ndarray:
    return 2 * np.arccos(np.clip(np.abs(q[..., 0]), 0, 1))


@pytest.mark.parametrize("cone_deg", [180.0, 30.0, 2.0])
def test_rotation_angle_has_the_haar_density(cone_deg):
    """Uniform on SO(3): the angle's density is (1 - cos phi)/pi on [0, pi], its CDF (phi - sin phi)/pi;
    within a cone c the same, renormalised."""
    g, c = rng(), math.radians(cone_deg)
    angles = rotation_angle(np.array([sampling.rotation(g, cone_deg) for _ in range(N)]))
    assert angles.max() <= c + 1e-12
    fit = stats.kstest(angles, lambda phi: (phi - np.sin(phi)) / (c - math.sin(c)))
    assert fit.pvalue > P_MIN, fit
    uniform_fit = stats.kstest(angles, stats.uniform(0, c).cdf)  # the test can tell a wrong density apart
    assert uniform_fit.pvalue < 1e-10


def test_rotation_axis_is_uniform_on_the_sphere():
    """Uniform on the sphere: the axis' z is uniform on [-1, 1] (Archimedes) and its azimuth on [-pi, pi]."""
    g = rng(3)
    qs = np.array([sampling.rotation(g) for _ in range(N)])
    axes = qs[:, 1:] / np.linalg.norm(qs[:, 1:], axis=1, keepdims=True)
    assert stats.kstest(axes[:, 2], stats.uniform(-1, 2).cdf).pvalue > P_MIN
    assert stats.kstest(np.arctan2(axes[:, 1], axes[:, 0]), stats.uniform(-math.pi, 2 * math.pi).cdf).pvalue > P_MIN


def test_a_turned_attitude_is_uniform_about_its_nominal():
    nominal = quaternion.from_axis_angle((1, 1, 1), 100.0)
    g = rng(4)
    turned = np.array([sampling.turned(g, nominal, 180.0) for _ in range(N)])
    assert np.allclose(np.linalg.norm(turned, axis=1), 1.0)
    angles = np.array([quaternion.angle_to(q, nominal) for q in turned])
    assert stats.kstest(angles, lambda phi: (phi - np.sin(phi)) / math.pi).pvalue > P_MIN


@pytest.mark.parametrize("truncate", [None, 2.0])
def test_normal_samples_match_their_sigma(truncate):
    sigma = np.array([1e-6, 3.0, 0.5])
    g = rng(5)
    samples = np.array([sampling.normal(g, np.array([0.0, 10.0, -1.0]), sigma, truncate) for _ in range(N)])
    z = (samples - [0.0, 10.0, -1.0]) / sigma
    reference = stats.norm() if truncate is None else stats.truncnorm(-truncate, truncate)
    for column in z.T:
        assert stats.kstest(column, reference.cdf).pvalue > P_MIN
        if truncate is not None:
            assert np.abs(column).max() <= truncate
    assert np.allclose(samples.std(axis=0) / sigma, reference.std(), rtol=0.03)


def test_uniform_directions_are_unit_and_uniform():
    g = rng(6)
    v = np.array([sampling.uniform_direction(g) for _ in range(N)])
    assert np.allclose(np.linalg.norm(v, axis=1), 1.0)
    assert stats.kstest(v[:, 0], stats.uniform(-1, 2).cdf).pvalue > P_MIN


def test_dispersed_inertias_are_physical_and_within_their_percent():
    base = load_scenario("scenarios/vadali_junkins_100deg.toml").spacecraft
    I0, nominal = np.asarray(base.I0), np.linalg.eigvalsh(np.asarray(base.I0))
    g = rng(7)
    for _ in range(2000):
        dispersed = sampling.inertia(g, I0, 20.0, 5.0, base.IA)
        moments = np.linalg.eigvalsh(dispersed)
        assert np.array_equal(dispersed, dispersed.T)
        assert moments.min() > 0 and np.linalg.eigvalsh(dispersed - base.IA * np.eye(3)).min() > 0
        assert moments.max() <= moments.sum() - moments.max()  # the triangle inequality of a rigid body
        assert np.all(np.abs(moments / nominal - 1) <= 0.2 + 1e-12)  # eigh sorts both; scaling keeps the order


def test_a_slender_body_gets_only_physical_draws():
    """+-45 % on a body near the triangle limit: the draws that would break it are drawn again."""
    I0 = np.diag([10.0, 10.0, 19.0])
    g = rng(8)
    for _ in range(200):
        m = np.linalg.eigvalsh(sampling.inertia(g, I0, 45.0, 0.0, 0.05))
        assert m.max() <= m.sum() - m.max()


def test_storage_along_a_direction():
    IA, Omega = 0.05, 600.0
    assert sampling.storage_along(np.array([1.0, 0.0, 0.0]), IA, Omega) == pytest.approx(IA * Omega)
    assert sampling.storage_along(np.ones(3) / math.sqrt(3), IA, Omega) == pytest.approx(math.sqrt(3) * IA * Omega)


def test_a_tumble_in_wheel_storage_is_that_fraction_of_what_the_wheels_hold(tmp_path):
    path = tmp_path / "tumble.toml"
    path.write_text('base = "vadali_junkins_100deg"\nruns = 200\nseed = 3\n[[dispersion]]\nfield = "initial.omega"\n'
                    'direction = { magnitude = { uniform = [0.69, 0.7], of = "wheel_storage" } }\n')
    campaign, base, _ = load_campaign(path)
    IA, Omega_max = base.spacecraft.IA, base.motor.Omega_max
    for k in range(campaign.runs):
        scenario, values = case(campaign, base, k)
        h = final_momentum(scenario, np.asarray(scenario.initial.omega))  # what the wheels hold at the end
        fraction = np.abs(h).max() / (IA * Omega_max)  # the busiest wheel's share of its own storage
        assert 0.69 - 1e-9 <= fraction <= 0.7 + 1e-9
        assert values["initial.omega"] == list(scenario.initial.omega)


def test_a_case_drawn_alone_is_the_case_drawn_in_order():
    campaign, base, _ = load_campaign("smoke")
    in_order = [case(campaign, base, k) for k in range(campaign.runs)]
    assert case(campaign, base, 11) == in_order[11]
    assert in_order[3][0] != in_order[4][0]
    seeds = {s.sensors.seed for s, _ in in_order}
    assert len(seeds) == campaign.runs  # every case its own sensor noise
    assert generator(campaign, 5).integers(1 << 62) == generator(campaign, 5).integers(1 << 62)


def test_final_momentum_is_what_the_wheels_hold_at_rest_at_the_target():
    """Angular momentum is conserved: at rest at the target the wheels hold I0 omega(0), turned into the
    target's body axes (checked through the bench, to a rotated target)."""
    s = load_scenario("scenarios/vadali_junkins_100deg.toml").with_values(
        {"manoeuvre.target_axis": [0.0, 0.3, 1.0], "manoeuvre.target_angle_deg": 40.0})
    result = run_scenario(s, None, log="none")
    held = s.spacecraft.IA * np.asarray(result.history.Omega[-1])
    assert np.allclose(held, final_momentum(s, np.asarray(s.initial.omega)), atol=1e-5)


def test_a_dispersion_axis_says_its_unit():
    from hil.campaign.plots import dispersed_scalar
    from hil.scenario.library import load_scenario
    from tests.support.bench import PAPER_FILE

    base = load_scenario(PAPER_FILE)
    assert dispersed_scalar("motor.k_m", {"motor.k_m": 0.04}, base)[0] == "motor.k_m (N m/A)"
    assert dispersed_scalar("initial.omega", {f"initial.omega[{i}]": 0.01 for i in (1, 2, 3)},
                            base)[0] == "|initial.omega| (rad/s)"
    assert dispersed_scalar("faults.command_delay_cycles", {"faults.command_delay_cycles": 1},
                            base)[0] == "faults.command_delay_cycles (cycles)"
