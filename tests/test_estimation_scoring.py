"""The estimator as the bench sees it: the flight computer's AP_EST_* telemetry decoded to
/flight/estimate, its error against plant truth on /bench/estimation_error checked here with scipy's
rotations (not the bench's quaternion code), and the summary's estimation keys over the hold."""

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from mcap.reader import make_reader
from scipy.spatial.transform import Rotation

from hil.judging.estimation import estimation_error
from hil.running.runner import run_scenario
from hil.scenario.library import library, load_scenario

GOOD_SENSORS = {"sensors.gyro_noise_density": 1e-6, "sensors.gyro_bias_random_walk": 1e-8, "sensors.st_noise": 5.0,
                "sensors.st_rate": 2.0, "sensors.gyro_bias": [3e-6, -2e-6, 1e-6], "sensors.seed": 7}
BELIEF = {"estimator.gyro_noise_density": 1e-6, "estimator.gyro_bias_random_walk": 1e-8, "estimator.st_noise": 5.0,
          "estimator.bias_sigma": 4.8e-6}


def held_run(tmp_path, **values):
    """rest_to_rest's 60 deg slew asked in 60 s (the quickest its wheels give is 59.6 s), then 30 s of hold,
    with good sensors and the firmware's matching belief (or `values` over them); the log kept."""
    s = load_scenario(library()["rest_to_rest"]).with_values(
        {"duration": 90.0, "manoeuvre.t_final": 60.0, **GOOD_SENSORS, **BELIEF, **values})
    result = run_scenario(s, tmp_path, log="all")
    return result, tmp_path / "run.mcap"


def topic(path, name):
    with path.open("rb") as file:
        return [json.loads(m.data) for _, c, m in make_reader(file).iter_messages(topics=[name])]


def scalar_last(q):
    return np.array([q[1], q[2], q[3], q[0]])


def test_the_estimate_and_its_error_are_logged_each_cycle_and_scored_over_the_hold(tmp_path):
    result, log = held_run(tmp_path)
    summary = result.summary
    estimates, errors = topic(log, "/flight/estimate"), topic(log, "/bench/estimation_error")
    truth = {round(r["time"], 6): r for r in topic(log, "/plant/state")}
    assert len(estimates) == len(errors) == summary["cycles"]  # one a cycle, from the first fix on
    for estimate, error in zip(estimates[::50], errors[::50]):
        state = truth[round(estimate["time"], 6)]
        true, believed = Rotation.from_quat(scalar_last(state["beta"])), Rotation.from_quat(
            scalar_last(estimate["attitude"]))
        # the body-axis error C(truth) C(estimate)^T, with scipy's active rotations (a quaternion's matrix is
        # C^T): estimate^-1 * truth
        expected = (believed.inv() * true).as_rotvec()
        assert error["attitude"] == pytest.approx(expected, abs=1e-9)
        assert error["bias"] == pytest.approx(np.array(state["gyro_bias"]) - estimate["bias"], abs=1e-12)
    assert summary["final_mode"] == "HOLD" and summary["fixes_rejected"] == 0
    p50, p99, worst = summary["estimation_error_rad"]
    assert p50 <= p99 <= worst < 3.37 * 4.5e-6 * 1.5  # the Riccati bound's p99 for 5 arcsec at 2 Hz, and slack
    assert 1.0 < summary["nees_mean"] < 6.0  # consistent: one run's 30 s of correlated samples about 3
    assert summary["gyro_bias_within_3sigma"]


def test_a_filter_that_believes_its_star_tracker_ten_times_worse_says_so_in_its_nees(tmp_path):
    """A knowledge error the scoring shows: sigmas far wider than the errors, NEES far below 3."""
    summary = held_run(tmp_path, **{"estimator.st_noise": 50.0})[0].summary
    assert summary["nees_mean"] < 0.5


def wheel_commands(log):
    return [m for m in topic(log, "/can/WHEEL_CMD")]


@pytest.mark.parametrize("lqg", [0.0, 1e-6])
def test_a_wrong_fix_is_refused_and_never_reaches_the_wheels(tmp_path, lqg):
    """The library's outlier case against the same run with that one fix simply missing: the gate refuses
    the wrong fix, and the wheel commands of the two runs are the same, cycle for cycle; with the LQG
    hold too, which takes only the fixes the filter accepted."""
    s = load_scenario(library()["st_outlier"]).with_values({"duration": 55.0,
                                                            "estimator.hold_acceleration_density": lqg})
    wrong = run_scenario(s, tmp_path / "wrong", log="all")
    one_missing = {"faults.st_outlier": None, "faults.st_outage": {"start": 50.0, "duration": 0.1}}
    missing = run_scenario(s.with_values(one_missing), tmp_path / "missing", log="all")
    assert wrong.summary["fixes_rejected"] == 1 and missing.summary["fixes_rejected"] == 0
    assert any("star-tracker fix refused" in text for t, _, text in wrong.events if t == pytest.approx(50.0))
    commands = [wheel_commands(tmp_path / run / "run.mcap") for run in ("wrong", "missing")]
    assert len(commands[0]) == 550 and commands[0] == commands[1]


def test_an_outage_grows_the_estimators_bound_and_the_next_fix_is_taken(tmp_path):
    result = run_scenario(load_scenario(library()["st_outage"]).with_values({"duration": 75.0}), tmp_path, log="none")
    sigma = {round(r["time"], 1): r["attitude_3sigma"][0] for r in result.history.estimation}
    during = [sigma[round(t, 1)] for t in np.arange(40.0, 70.0, 0.1)]
    assert np.all(np.diff(during) >= 0) and during[-1] > 2 * sigma[39.5]  # on the gyro alone (1e-7 rad steps)
    assert sigma[74.9] < 0.6 * during[-1]  # fixes taken again
    assert result.summary["fixes_rejected"] == 0 and result.summary["max_wheel_torque_nm"] <= 0.2
    assert any("star tracker out until t = 70.000 s" in text for _, _, text in result.events)


def test_with_ideal_sensors_the_default_belief_takes_every_fix_of_a_fast_tumble():
    """The envelope's case 274 tumbles at 0.35 rad/s and is braked at full torque from the first cycle:
    the propagation's own error over a cycle (3e-5 rad) is inside the default belief, so no fix is
    refused and each is taken as the attitude (a belief of 1e-5 rad/s/sqrt(Hz) refused four)."""
    from hil.campaign.cases import case
    from hil.campaign.loading import load_campaign

    campaign, base, _ = load_campaign("envelope")
    result = run_scenario(case(campaign, base, 274)[0].with_values({"duration": 3.0}), None, log="none")
    assert result.summary["fixes_rejected"] == 0
    assert max(r["attitude_norm"] for r in result.history.estimation) < 1e-6


def test_an_lqg_hold_points_and_rates_better_than_the_gyro_fed_one():
    """paper_dispersed's first case (tactical gyro, 10 arcsec tracker, 5 % inertia error, a late driver)
    with the hold fed the gyro-stellar estimate, and with the LQG hold it ships with: the true attitude
    and rate errors over the last 15 s of the hold, RMS."""
    from hil.campaign.cases import case
    from hil.campaign.loading import load_campaign

    campaign, base, _ = load_campaign("paper_dispersed")
    s = case(campaign, base, 0)[0]
    assert s.estimator.hold_acceleration_density == 1e-6
    rms = {}
    for lqg in (0.0, 1e-6):
        result = run_scenario(s.with_values({"estimator.hold_acceleration_density": lqg}), None, log="none")
        assert result.summary["final_mode"] == "HOLD"
        history, last = result.history, np.array(result.history.time) >= s.duration - 15.0
        attitude = history.attitude_errors(s.target)[last]
        rate = np.linalg.norm(np.array(history.omega)[last], axis=1)
        rms[lqg] = float(np.sqrt(np.mean(attitude ** 2))), float(np.sqrt(np.mean(rate ** 2)))
    assert rms[1e-6][0] < rms[0.0][0] / 2 and rms[1e-6][1] < rms[0.0][1] / 5, rms
    assert rms[1e-6][0] <= 5e-5 and rms[1e-6][1] <= 1.5e-5, rms


def test_the_late_fixes_picture_script_in_the_docs_draws_from_run_logs(paper_3s, tmp_path, monkeypatch):
    """docs/architecture.md's script for images/late_fixes.png, as written, on a finished run standing in for
    its three: it reads each log's /bench/estimation_error and writes the picture."""
    text = (Path(__file__).parent.parent / "docs" / "architecture.md").read_text()
    script = text.split("#### Late, time-tagged fixes", 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    (tmp_path / "docs" / "images").mkdir(parents=True)
    (tmp_path / "runs").mkdir()
    for name in ("late_zero", "late_tagged", "late_untagged"):
        (tmp_path / "runs" / name).symlink_to(paper_3s)
    monkeypatch.chdir(tmp_path)
    exec(script, {})
    assert (tmp_path / "docs" / "images" / "late_fixes.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@given(arrays(float, 3, elements=st.floats(-1e-2, 1e-2)), arrays(float, 3, elements=st.floats(0.0, 1e-2)))
def test_the_nees_in_floats_is_numpys_sum_of_squares_to_the_bit(tilt, bound):
    attitude = np.concatenate([[1.0], tilt / 2])
    record = estimation_error(0.0, np.array([1.0, 0, 0, 0]), np.zeros(3), attitude, np.zeros(3), bound, np.ones(3))
    error = np.asarray(record["attitude"])
    assert record["nees"] == float(np.sum((error / np.maximum(bound / 3.0, 1e-12)) ** 2))
    assert record["attitude_norm"] == pytest.approx(np.linalg.norm(tilt), rel=1e-3)
