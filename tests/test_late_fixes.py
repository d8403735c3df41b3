"""Late, time-tagged star-tracker fixes in the gyro-stellar filter (firmware_model.mekf): a fix taken at its
exposure and carried to now is the fix an in-time filter took, to rounding; the history's and the tag's
limits; the estimator's late first fix. Independent references: the same filter fed the same samples in
time, a constant rate's closed-form turn."""

import math

import numpy as np
import pytest
from scipy.stats import chi2

from firmware_model.attitude import compose, conjugate, rotation_angle
from firmware_model.estimator import AttitudeEstimator, Measurement
from firmware_model.mekf import GyroStellarFilter, rotation
from tests.test_mekf import GOOD, PERIOD, TACTICAL, simulate

START = np.array([0.9, 0.1, -0.3, 0.2]) / np.linalg.norm([0.9, 0.1, -0.3, 0.2])


def motion(n: int, rng: np.random.Generator) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """A body whose rate ramps, as under the wheels' held torque: the gyro's samples (with a bias and noise)
    and the true attitude at each cycle (its rate's mean over the cycle: exact for a rate ramping about
    a fixed axis, near enough here for fixes of 10 arcsec)."""
    rates = [np.array([0.01, -0.02, 0.015]) + k * np.array([2e-4, 1e-4, -3e-4]) for k in range(n + 1)]
    truth = [START]
    for k in range(1, n + 1):
        truth.append(compose(rotation((rates[k - 1] + rates[k]) / 2 * PERIOD), truth[-1]))
    return [w + 3e-6 + 1e-5 * rng.normal(size=3) for w in rates[1:]], truth


def same(a: GyroStellarFilter, b: GyroStellarFilter) -> None:
    assert b.attitude == pytest.approx(a.attitude, abs=1e-12)
    assert b.bias == pytest.approx(a.bias, abs=1e-15)
    assert b.covariance == pytest.approx(a.covariance, rel=1e-9, abs=1e-24)


@pytest.mark.parametrize("late, every", [(1, 5), (2, 5), (4, 5), (9, 10)])
def test_a_late_fix_taken_at_its_tag_is_the_fix_taken_in_time(late, every):
    """Fixes exposed every `every` cycles, one filter given each as it is exposed, the other `late` cycles
    later with its tag: after every late fix the two filters agree (attitude to 1e-12, covariance to 1e-9)."""
    rng = np.random.default_rng(38)
    gyro, truth = motion(200, rng)
    fixes = {k: compose(rotation(rng.normal(0, 2e-5, 3)), truth[k]) for k in range(every, 200, every)}
    in_time, tagged = GyroStellarFilter(TACTICAL), GyroStellarFilter(TACTICAL)
    in_time.start(START, 0.0)
    tagged.start(START, 0.0)
    compared = 0
    for k, g in enumerate(gyro, start=1):
        in_time.propagate(g, PERIOD)
        tagged.propagate(g, PERIOD)
        if k in fixes:
            assert in_time.update(fixes[k]).accepted
        if k - late in fixes:
            update = tagged.update(fixes[k - late], (k - late) * PERIOD)
            assert update.accepted and update.age == pytest.approx(late * PERIOD)
            same(in_time, tagged)
            compared += 1
    assert compared == len([k for k in fixes if k + late <= 200])


def test_a_fix_exposed_between_two_cycles_is_taken_at_its_exposure():
    """A constant rate (the gyro's samples all alike): a fix exposed 0.037 s into a cycle, arriving two
    cycles later, leaves the filter as one that stepped to the exposure, took the fix and stepped on."""
    w = np.array([0.02, -0.01, 0.03])
    fix = compose(rotation(np.array([1e-5, -2e-5, 0.5e-5])), compose(rotation(w * 1.037), START))
    late, split = GyroStellarFilter(GOOD), GyroStellarFilter(GOOD)
    for f in (late, split):
        f.start(START, 0.0)
        for _ in range(10):
            f.propagate(w, PERIOD)
    split.propagate(w, 0.037)
    split.update(fix)
    split.propagate(w, PERIOD - 0.037)
    split.propagate(w, PERIOD)
    split.propagate(w, PERIOD)
    for _ in range(3):
        late.propagate(w, PERIOD)
    assert late.update(fix, 1.037).accepted
    same(split, late)


def test_the_fix_carried_to_now_is_where_the_gyro_says_the_body_turned_since():
    """No noise, a constant rate: the late fix as it stands now is the true attitude now (the hold takes it)."""
    w = np.array([0.05, 0.0, -0.02])
    truth = [compose(rotation(w * k * PERIOD), START) for k in range(30)]
    f = GyroStellarFilter(GOOD)
    f.start(START, 0.0)
    for _ in range(29):
        f.propagate(w, PERIOD)
    update = f.update(truth[27], 2.7)
    assert update.accepted and update.fix_now is not None
    assert rotation_angle(compose(update.fix_now, conjugate(truth[29]))) < 1e-12
    assert rotation_angle(compose(truth[27], conjugate(truth[29]))) > 0.01  # as it came, it is 2 cycles old


def test_a_fix_older_than_the_history_or_tagged_after_now_is_refused_and_changes_nothing():
    f = GyroStellarFilter(GOOD)
    f.start(START, 0.0)
    past = [START]
    for _ in range(30):
        f.propagate(np.array([0.01, 0.0, 0.0]), PERIOD)
        past.append(f.attitude)
    attitude, covariance = f.attitude.copy(), f.covariance.copy()
    old = f.update(START, 3.0 - 1.5)  # 1.5 s old, the default history 1 s
    assert not old.accepted and "1.500 s old, older than the 1 s of history the filter keeps" in old.refused
    future = f.update(START, 3.2)
    assert not future.accepted and "after now" in future.refused
    assert f.rejected == 0  # neither is the gate's
    assert np.array_equal(f.attitude, attitude) and np.array_equal(f.covariance, covariance)
    assert f.update(past[21], 3.0 - 0.9).accepted  # within the history: the attitude it had then


def test_a_filter_that_ignores_tags_takes_every_fix_as_of_now():
    ignoring = GyroStellarFilter(GOOD.__class__(**{**vars(GOOD), "time_tagged": False}))
    now = GyroStellarFilter(ignoring.belief)
    for f in (ignoring, now):
        f.start(START, 0.0)
        for _ in range(10):
            f.propagate(np.array([0.01, 0.02, 0.0]), PERIOD)
    fix = compose(rotation(np.array([2e-5, 0.0, 0.0])), now.attitude)
    ignoring.update(fix, 0.5)
    now.update(fix)
    same(now, ignoring)


def test_the_estimators_late_first_fix_is_carried_to_now_on_the_gyro():
    """The filter starts from a first fix exposed 0.2 s ago: the attitude it gives is that fix turned by
    the gyro over the 0.2 s (a constant rate's closed form), not the fix as it came."""
    w = np.array([0.0, 0.03, 0.0])
    estimator = AttitudeEstimator(PERIOD, 3, GOOD)
    estimate = estimator.update(Measurement(1.0, w, np.zeros(3), START, exposure=0.8))
    assert estimate is not None
    assert rotation_angle(compose(estimate.attitude, conjugate(compose(rotation(w * 0.2), START)))) < 1e-12
    assert math.isclose(estimator.filter.time, 1.0)


@pytest.mark.parametrize("tagged", [True, False])
def test_fixes_two_cycles_late_keep_the_filter_consistent_only_when_taken_at_their_tags(tagged):
    """50 runs of 60 s with the tactical set's noise, every fix 0.2 s late: with its tag the mean NEES over
    the last 20 s is inside the 95 % chi-square band, as in time (test_mekf), and the gate refuses what it
    refuses of consistent fixes (1e-4 of 15 000); taken as of its arrival, each fix is off by the body's
    turn in 0.2 s (5e-3 rad, 100 sigma) and the gate refuses nearly all (the filter flies on its gyro)."""
    belief = TACTICAL if tagged else TACTICAL.__class__(**{**vars(TACTICAL), "time_tagged": False})
    rng = np.random.default_rng(22)
    late, refused = [], 0
    for _ in range(50):
        f, nees, _, _ = simulate(belief, rng.normal(0, belief.bias_sigma, 3), 600, 2, rng, latency=2)
        late.extend(nees[-100:])
        refused += f.rejected
    low, high = chi2.ppf([0.025, 0.975], 6 * 50) / 50
    if tagged:
        assert low <= np.mean(late) <= high and refused <= 6
    else:
        assert refused > 0.9 * 50 * 300


def test_fixes_refused_in_a_row_as_too_old_are_said_once_and_counted_when_one_is_taken_again():
    """Three fixes older than the history, then one within it: one event at the first, none for the next
    two, and one saying how many and since when as the fourth is taken; a gate refusal is still said."""
    estimator = AttitudeEstimator(PERIOD, 3, GOOD)
    w = np.zeros(3)
    estimator.update(Measurement(0.0, w, w, START))
    said = []
    for k, exposure in ((40, 1.0), (45, 1.5), (50, 2.0), (55, 5.4)):
        estimator.update(Measurement(k * PERIOD, w, w, START, exposure=exposure))
        said.append(estimator.said(k * PERIOD))
    assert "refused: 3.000 s old, older than the 1 s of history" in said[0] and said[1:3] == [None, None]
    assert said[3] == "3 star-tracker fixes in a row since t=4.000 s refused as older than the filter's history"
    wrong = compose(rotation(np.array([0.01, 0.0, 0.0])), START)
    estimator.update(Measurement(5.6, w, w, wrong, exposure=5.6))
    assert "beyond the gate" in estimator.said(5.6)


def wrong_fixes_then_a_good_one(wrong: int) -> list[str | None]:
    """What the estimator says of `wrong` fixes in a row 0.01 rad off (each refused by the gate), one
    every other cycle, then of a good one."""
    estimator = AttitudeEstimator(PERIOD, 3, GOOD)
    w = np.zeros(3)
    estimator.update(Measurement(0.0, w, w, START))
    off = compose(rotation(np.array([0.01, 0.0, 0.0])), START)
    said = []
    for n in range(wrong + 1):
        k = 2 * n + 2
        estimator.update(Measurement((k - 1) * PERIOD, w, w, None))  # a cycle without a fix
        estimator.update(Measurement(k * PERIOD, w, w, off if n < wrong else START))
        said.append(estimator.said(k * PERIOD))
    return said


def test_fixes_refused_by_the_gate_in_a_row_are_said_once_and_counted_when_one_is_taken():
    """Five fixes the gate refuses, then a good one: the first said with its chi-square, the next four
    counted, their number said as the good one is taken (not 300 events for a star tracker taken as
    current, docs/architecture.md); one refused alone is said alone, as before."""
    said = wrong_fixes_then_a_good_one(5)
    assert "beyond the gate" in said[0] and "(1 refused so far)" in said[0] and said[1:5] == [None] * 4
    assert said[5] == "5 star-tracker fixes in a row since t=0.200 s refused by the gate"
    alone = wrong_fixes_then_a_good_one(1)
    assert "beyond the gate" in alone[0] and alone[1] is None


def test_a_run_ended_by_another_refusal_is_counted_and_the_new_one_said_in_one_event():
    """Two fixes too old, then one the gate refuses: the count of the old ones is not lost for the gate's."""
    estimator = AttitudeEstimator(PERIOD, 3, GOOD)
    w = np.zeros(3)
    estimator.update(Measurement(0.0, w, w, START))
    for k, exposure in ((40, 1.0), (45, 1.5)):
        estimator.update(Measurement(k * PERIOD, w, w, START, exposure=exposure))
        estimator.said(k * PERIOD)
    estimator.update(Measurement(5.0, w, w, compose(rotation(np.array([0.01, 0.0, 0.0])), START), exposure=5.0))
    said = estimator.said(5.0)
    assert said.startswith("2 star-tracker fixes in a row since t=4.000 s refused as older than the filter's "
                           "history; star-tracker fix refused: chi-square") and "beyond the gate" in said


def test_after_the_rate_sensors_were_silent_the_filter_is_carried_over_the_whole_gap():
    """A constant rate; no gyro for longer than the estimator's timeout, then the gyro again: the filter is
    for the measurement's time, the attitude turned by the rate over the whole silence (as the body was),
    not by one cycle."""
    w = np.array([0.0, 0.0, 0.02])
    estimator = AttitudeEstimator(PERIOD, 3, GOOD)
    estimator.update(Measurement(0.0, w, np.zeros(3), START))
    for k in range(1, 6):
        assert estimator.update(Measurement(k * PERIOD, None, None, None)) is None or k < 3
    back = estimator.update(Measurement(0.6, w, np.zeros(3), None))
    assert back is not None and math.isclose(estimator.filter.time, 0.6)
    assert rotation_angle(compose(back.attitude, conjugate(compose(rotation(w * 0.6), START)))) < 1e-12
