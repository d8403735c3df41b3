"""The star tracker as it keeps time (issue 38): each fix delivered `st_latency` (+- `st_latency_jitter`)
after its exposure, with the exposure's time tag, in both FMI versions; ATTITUDE_TAG on the bus; the
flight computer's estimate with late fixes against truth at the estimate's own time."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hil.icd.codec import Codec
from hil.icd.time_tag import TAG, exposure_time, time_tag
from hil.plant.build import build_fmu
from hil.plant.plant import Plant, PlantError
from hil.scenario.library import library, load_scenario
from hil.scenario.messages import ScenarioError
from hil.summary import MACHINE
from tests.test_estimation_scoring import held_run

STEP = 0.1


def deliveries(fmu, seconds: float, **parameters: float) -> tuple[list, dict[float, np.ndarray]]:
    """The fixes a still-turning plant delivers over `seconds`: (delivered at, sample) and truth by time."""
    with Plant(fmu, {"omega_init[1]": 0.05, "omega_init[3]": -0.02, "st_rate": 2.0, **parameters}, step=STEP) as plant:
        out = [plant.sample()] + [plant.step(np.zeros(3)) for _ in range(round(seconds / STEP))]
    return [s for s in out if s.st_valid], {round(s.time, 6): s.beta for s in out}


@pytest.mark.parametrize("fmi", [2, 3])
def test_each_fix_is_delivered_its_latency_after_its_exposure_with_the_exposures_attitude(fmi):
    fmu = build_fmu(fmi=fmi)
    fixes, truth = deliveries(fmu, 20.0, st_latency=0.3)
    assert len(fixes) == 40  # exposed every 0.5 s from 0, the first out at 0.3 s, the last exposed at 19.5 s
    for s in fixes:
        assert s.time - s.st_time == pytest.approx(0.3)
        assert round(s.st_time / 0.5, 9).is_integer()
        assert np.array_equal(s.st_beta, truth[round(s.st_time, 6)])  # st_noise 0: the exposure's truth
        assert not np.allclose(s.st_beta, s.beta, atol=1e-3)  # the body turned on since


def test_a_zero_latency_fix_is_tagged_with_the_step_it_is_delivered_in(fmu_path):
    fixes, _ = deliveries(fmu_path, 5.0)
    assert [s.st_time for s in fixes] == pytest.approx([s.time for s in fixes], abs=1e-12)
    assert np.array_equal(fixes[-1].st_beta, fixes[-1].beta)


def test_jittered_fixes_come_in_order_within_their_spread_and_deterministically(fmu_path):
    fixes, _ = deliveries(fmu_path, 60.0, st_latency=0.2, st_latency_jitter=0.15)
    again, _ = deliveries(fmu_path, 60.0, st_latency=0.2, st_latency_jitter=0.15)
    ages = np.array([s.time - s.st_time for s in fixes])
    assert [s.time for s in fixes] == [s.time for s in again]
    assert len(fixes) == 120 and np.all(np.diff([s.st_time for s in fixes]) > 0)  # none lost, in order
    assert ages.min() >= 0.05 - 1e-9 and ages.max() <= 0.35 + STEP + 1e-9  # a step end at or after its due
    assert len(set(np.round(ages, 6))) >= 3  # spread, not one latency


@pytest.mark.parametrize("parameters, said", [
    ({"st_latency": 0.1, "st_latency_jitter": 0.2}, "st_latency_jitter must not exceed st_latency"),
    ({"st_latency": -0.1}, "st_latency must be non-negative"),
])
def test_the_fmu_refuses_a_latency_it_cannot_keep(fmu_path, parameters, said):
    with pytest.raises(PlantError, match=said):
        deliveries(fmu_path, 1.0, **parameters)


def test_more_fixes_in_flight_than_the_head_holds_stop_the_step_with_the_reason(fmu_path):
    with pytest.raises(PlantError, match="st_latency of 10 s holds more than 64 fixes in flight"):
        deliveries(fmu_path, 10.0, st_latency=10.0, st_rate=0.0)


def test_a_scenario_with_a_jitter_beyond_its_latency_is_refused_before_anything_flies():
    s = load_scenario(library()["rest_to_rest"])
    with pytest.raises(ScenarioError, match="st_latency_jitter .* must not exceed st_latency"):
        s.with_values({"sensors.st_latency": 0.1, "sensors.st_latency_jitter": 0.2})


@given(exposure=st.floats(0.0, 4e5), period=st.sampled_from([0.001, 0.01, 0.05, 0.1, 0.25, 1.0]))
def test_the_time_tag_on_the_bus_gives_the_exposure_to_its_microsecond(exposure, period):
    codec = Codec()
    decoded = codec.decode(codec.encode(TAG, time_tag(exposure, period)))
    assert decoded is not None and decoded.name == TAG
    assert exposure_time(decoded.signals, period) == pytest.approx(exposure, abs=0.5e-6 + 1e-9 * exposure)


def late(tmp_path, **values):
    return held_run(tmp_path, **{"sensors.st_latency": 0.2, "sensors.st_latency_jitter": 0.02, **values})


def test_late_fixes_taken_at_their_tags_keep_the_estimate_at_its_bound_and_consistent(tmp_path):
    """rest_to_rest's slew (up to 0.06 rad/s: a 0.2 s old fix is 1e-2 rad behind) with good sensors, fixes
    0.2 +- 0.02 s late: the hold's estimation error, NEES and fixes taken as with no latency; with the tag
    ignored, the gate refuses fixes and the estimate is far worse."""
    tagged = late(tmp_path / "tagged")[0].summary
    in_time = held_run(tmp_path / "in_time")[0].summary
    ignored = late(tmp_path / "ignored", **{"estimator.time_tagged": False})[0].summary
    assert tagged["final_mode"] == "HOLD" and tagged["fixes_rejected"] == in_time["fixes_rejected"] == 0
    assert tagged["estimation_error_rad"][1] <= 3.37 * 4.5e-6 * 1.5  # the Riccati bound's p99, and slack
    assert 1.0 < tagged["nees_mean"] < 6.0 and tagged["gyro_bias_within_3sigma"]
    assert ignored["fixes_rejected"] > 10
    assert ignored["estimation_error_rad"][1] > 10 * tagged["estimation_error_rad"][1]


def test_a_fix_older_than_the_filters_history_is_refused_with_an_event(tmp_path):
    """Fixes 0.2 +- 0.02 s late (out at the step end after: 0.2 or 0.3 s old), a history of 0.15 s: the
    first refused said with its age, the 18 after it (every fix but the first, which started the filter)
    refused in silence; none by the gate."""
    result = late(tmp_path, **{"estimator.fix_history": 0.15, "duration": 10.0})[0]
    said = [text for _, _, text in result.events if "older than the 0.15 s of history the filter keeps" in text]
    assert len(said) == 1 and float(said[0].split("fix refused: ")[1].split(" s old")[0]) in (0.2, 0.3)
    assert result.summary["fixes_rejected"] == 0


def test_without_latency_the_tag_changes_nothing(tmp_path):
    """The library's good-sensor run with the tag ignored and with it taken: the same summary, digit for digit."""
    taken = held_run(tmp_path / "taken")[0].summary
    ignored = held_run(tmp_path / "ignored", **{"estimator.time_tagged": False})[0].summary
    assert {k: v for k, v in taken.items() if k not in MACHINE} == \
        {k: v for k, v in ignored.items() if k not in MACHINE}
