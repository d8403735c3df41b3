"""SAFE is safe: a refused manoeuvre leaves the body at rest with its momentum in the wheels, its tumble
never more energetic than at the start. Checked on plant truth against closed forms: the inertial momentum
h^I = C(beta)^T (I0 omega + IA Omega) (Eqs. 1, 6) is conserved, and a body at rest holds none of it; the
body's kinetic energy never rises while SAFE damps (Eqs. 3-4)."""

import numpy as np
import pytest

import firmware_model.planner
from firmware_model.terminal import GuidanceRefusedError
from hil.running.runner import run_scenario
from tests.support.bench import PAPER_FILE

AT_REST = 1e-4  # rad/s: the rest SAFE must reach


def start(**fields):
    """A start beyond the library's envelope (beyond_envelope.toml's cases), from the paper's scenario."""
    from hil.scenario.library import load_scenario

    return load_scenario(PAPER_FILE).with_values({"criteria.terminal_attitude_error_rad": 1e-6,
                                                   "criteria.terminal_rate_error_rad_s": 1e-6, **fields})


# case 27 of beyond_envelope: a 0.23 rad/s tumble, the wheels at (-67, 39, 204) rad/s; its first plan is refused
STORABLE = {"spacecraft.I0": [[86.0427, -1.65878, 0.885705], [-1.65878, 103.228, -7.02629],
                             [0.885705, -7.02629, 147.276]],
            "initial.quaternion": [0.688232, 0.555148, -0.15823, -0.439445],
            "initial.Omega": [-67.2371, 38.9764, 203.945],
            "initial.omega": [0.093224, 0.0250993, 0.204615], "manoeuvre.t_final": 61.1512, "duration": 1500.0,
            "stop_after_hold_s": 20.0}
# case 10 of beyond_envelope: a 0.42 rad/s tumble whose momentum the wheels cannot store at rest at the target
UNSTORABLE = {"spacecraft.I0": [[72.4152, -0.817033, -0.312768], [-0.817033, 67.9178, 0.531602],
                               [-0.312768, 0.531602, 87.0169]],
              "initial.quaternion": [0.549314, 0.177719, -0.611479, 0.541076],
              "initial.Omega": [169.814, -236.698, -106.505], "initial.omega": [0.30351, -0.177309, -0.228478],
              "manoeuvre.t_final": 62.2027, "duration": 400.0}


def direction_cosines(beta: np.ndarray) -> np.ndarray:
    """Inertial to body (Eq. 6), written here from the equation."""
    b0, b = beta[0], beta[1:]
    cross = np.array([[0.0, -b[2], b[1]], [b[2], 0.0, -b[0]], [-b[1], b[0], 0.0]])
    return (b0 * b0 - b @ b) * np.eye(3) + 2.0 * np.outer(b, b) - 2.0 * b0 * cross


def inertial_momentum(s, history) -> np.ndarray:
    I0, IA = np.array(s.spacecraft.I0), s.spacecraft.IA
    return np.array([direction_cosines(b).T @ (I0 @ w + IA * W)
                     for b, w, W in zip(history.beta, history.omega, history.Omega)])


def rates(history) -> np.ndarray:
    return np.linalg.norm(np.array(history.omega), axis=1)


def assert_never_faster_than_at_the_start(s, result) -> None:
    """The tumble's energy 1/2 omega^T J omega never above its start, so |omega| never above
    sqrt(omega0^T J omega0 / lambda_min(J)). |omega| itself can rise a little while the wheels brake: the rate
    precesses through the body under gyroscopic accelerations far above what 0.17 N m can oppose."""
    J = np.array(s.spacecraft.I0) - s.spacecraft.IA * np.eye(3)
    omega = np.array(result.history.omega)
    energy = 0.5 * np.einsum("ni,ij,nj->n", omega, J, omega)
    assert energy.max() <= energy[0] * (1 + 1e-9)
    assert rates(result.history).max() <= np.sqrt(2 * energy[0] / np.linalg.eigvalsh(J).min())


def safe_events(result) -> list[str]:
    return [text for _, who, text in result.events if who == "autopilot" and "SAFE" in text]


def assert_momentum_in_the_wheels(s, result) -> None:
    h = inertial_momentum(s, result.history)
    assert np.linalg.norm(h[-1] - h[0]) <= 1e-6 * np.linalg.norm(h[0]), (h[0], h[-1])
    at_rest = np.array(result.history.Omega[-1]) * s.spacecraft.IA  # the body at rest holds none of it
    assert np.linalg.norm(direction_cosines(result.history.beta[-1]).T @ at_rest - h[0]) <= \
        1e-3 * np.linalg.norm(h[0])


@pytest.mark.slow
def test_a_storable_tumble_whose_first_plan_is_refused_ends_at_the_target(fmu_path):
    s = start(**STORABLE)
    result = run_scenario(s, None, log="none")
    events = safe_events(result)
    assert any("ACQUIRE -> SAFE: guidance refused" in e for e in events), events  # the case this is about
    assert any(e.startswith("SAFE retry") for e in events) and result.summary["final_mode"] == "HOLD", events
    assert result.summary["terminal_attitude_error_rad"] <= 1e-6 and rates(result.history)[-1] <= AT_REST
    assert_momentum_in_the_wheels(s, result)
    assert_never_faster_than_at_the_start(s, result)  # its coasts among them


def test_an_unstorable_tumble_ends_at_rest_in_safe_with_its_reason(fmu_path):
    s = start(**UNSTORABLE)
    result = run_scenario(s, None, log="none")
    events = safe_events(result)
    assert result.summary["final_mode"] == "SAFE"
    last = events[-1]
    assert last.startswith("SAFE: at rest") and "no retry: the wheels cannot store the momentum" in last, events
    bound = float(events[1].split("at rest within ")[1].split(" s")[0])
    omega, time = rates(result.history), np.array(result.history.time)
    assert omega[-1] <= AT_REST and time[np.argmax(omega <= AT_REST)] <= bound
    assert_momentum_in_the_wheels(s, result)
    J = np.array(s.spacecraft.I0) - s.spacecraft.IA * np.eye(3)
    energy = np.array([0.5 * w @ J @ w for w in result.history.omega])
    assert np.all(np.diff(energy) <= 1e-9 * energy[0])  # damping only ever takes energy out of the body
    assert_never_faster_than_at_the_start(s, result)
    assert np.all(np.array(result.history.Omega) ** 2 <= s.motor.Omega_max ** 2)


def test_a_safe_whose_retries_all_fail_holds_the_body_at_rest_and_the_wheels_keep_their_momentum(fmu_path,
                                                                                                monkeypatch):
    def refused(self, *args, **kwargs):
        raise GuidanceRefusedError("refused by the test")
        yield

    monkeypatch.setattr(firmware_model.planner.Planner, "planning", refused)
    s = start(**{"initial.omega": [6e-4, -4e-4, 3e-4], "initial.Omega": [150.0, -120.0, 90.0], "duration": 200.0})
    result = run_scenario(s, None, log="none")
    events = safe_events(result)
    assert result.summary["final_mode"] == "SAFE"
    retries = [e for e in events if e.startswith("SAFE retry")]
    assert len(retries) == 2 * 4 and all("refused by the test" in e for e in retries[1::2]), events  # every 60 s
    omega, time = rates(result.history), np.array(result.history.time)
    rest = np.argmax(omega <= AT_REST)
    assert time[rest] <= 5.0 and np.all(omega[rest:] <= AT_REST)
    assert np.all(np.diff(omega[rest:]) <= 1e-6)  # never adds momentum to the body
    assert_momentum_in_the_wheels(s, result)
    assert np.linalg.norm(result.history.Omega[-1]) >= 0.99 * np.linalg.norm([150.0, -120.0, 90.0])


@pytest.mark.slow
def test_a_start_only_steering_the_momentum_at_rest_can_fly_reaches_the_target_from_safe():
    """beyond_envelope's case 54: a 0.26 rad/s tumble whose momentum the wheels can store at the target
    (18.7, 23.1, 23.4 N m s, each within the 29.85 a wheel holds at its margin), refused at first and by
    every coasting retry; at rest in SAFE the wheels hold it at (9.6, -22.1, -29.1) N m s in body axes,
    and the direct and the half-way slews would take a wheel past its limit at any pace (the release
    before ended there, in SAFE). SAFE's retry from rest steers the momentum through the octants'
    corners, turns about it to the target, and arrives: at rest at the target, the momentum conserved
    and all in the wheels, the tumble's energy never above its start's."""
    from hil.campaign.cases import case
    from hil.campaign.loading import load_campaign

    campaign, base, _ = load_campaign("beyond_envelope")
    s = case(campaign, base, 54)[0]
    result = run_scenario(s, None, log="none")
    texts = [text for _, _, text in result.events]
    assert any("ACQUIRE -> SAFE: guidance refused" in t for t in texts)
    assert any(t.startswith("arrival moved") and "steering the momentum at rest through" in t for t in texts), texts
    assert result.summary["final_mode"] == "HOLD" and result.summary["terminal_attitude_error_rad"] <= 1e-6
    assert rates(result.history)[-1] <= AT_REST and result.summary["max_wheel_speed_rad_s"] <= 628.3
    assert_momentum_in_the_wheels(s, result)
    assert_never_faster_than_at_the_start(s, result)
