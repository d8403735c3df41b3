"""The estimator as the bench sees it: the flight computer's AP_EST_* telemetry decoded to
/flight/estimate, its error against plant truth on /bench/estimation_error checked here with scipy's
rotations (not the bench's quaternion code), and the summary's estimation keys over the hold."""

import json

import numpy as np
import pytest
from mcap.reader import make_reader
from scipy.spatial.transform import Rotation

from hil.runner import run_scenario
from hil.scenario import library, load_scenario

GOOD_SENSORS = {"sensors.gyro_noise_density": 1e-6, "sensors.gyro_bias_random_walk": 1e-8, "sensors.st_noise": 5.0,
                "sensors.st_rate": 2.0, "sensors.gyro_bias": [3e-6, -2e-6, 1e-6], "sensors.seed": 7}
BELIEF = {"estimator.gyro_noise_density": 1e-6, "estimator.gyro_bias_random_walk": 1e-8, "estimator.st_noise": 5.0,
          "estimator.bias_sigma": 4.8e-6}


def held_run(tmp_path, **values):
    """rest_to_rest's 60 deg slew asked in 30 s, then 30 s of hold, with good sensors and the firmware's
    matching belief (or `values` over them); the log kept."""
    s = load_scenario(library()["rest_to_rest"]).with_values(
        {"duration": 60.0, "manoeuvre.t_final": 30.0, **GOOD_SENSORS, **BELIEF, **values})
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
