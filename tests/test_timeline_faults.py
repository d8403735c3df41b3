"""Faults begun at their moments by a scenario's timeline, seen in plant truth: the wheel drivers degraded
(each current within its new limit) and one failed open (no current at all, its wheel's torque only its
friction), a window of lost sensor frames, a star-tracker outage; each an event; and a requirement
anchored to a fault judged from when it began."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest
from mcap.reader import make_reader

from hil.icd.database import message
from hil.log.reader import frames
from hil.running.runner import run_scenario
from hil.scenario.schema import parse_scenario

SCENARIO = {
    "name": "timeline_faults", "duration": 40.0, "initial": {"axis": [0.0, 1.0, 0.0], "angle_deg": 30.0},
    "manoeuvre": {"t_final": 40.0},
    "timeline": [
        {"at": 5.0, "fault": "frame_loss", "duration": 2.0, "probability": 1.0},
        {"at": 10.0, "fault": "driver_degradation", "current": 0.5},
        {"at": 15.0, "fault": "st_outage", "duration": 3.0},
        {"at": 20.0, "fault": "driver_failure", "wheel": 2},
    ],
    "requirement": [
        {"id": "ACT-010", "text": "the degraded drivers' torque from their degradation on", "quantity": "wheel_torque",
         "bound": 0.1 + 1e-9, "window": {"anchor": "fault", "fault": 2, "start": 0.1}},  # from the first step under it
        {"id": "ACT-020", "text": "a window before the degradation, ending when it begins", "quantity": "wheel_torque",
         "bound": 0.2, "window": {"anchor": "fault", "fault": 2, "start": -10.0, "end": 0.0}},
    ],
}


@pytest.fixture(scope="module")
def flown(fmu_path):
    result = run_scenario(parse_scenario(SCENARIO, "timeline_faults"), None, log="all")
    states = [json.loads(m.data) for _, _, m in make_reader(io.BytesIO(result.log)).iter_messages(
        topics=["/plant/state"])]
    return result, {k: np.array([x[k] for x in states]) for k in ("time", "i_motor", "tau", "Omega")}


def test_the_drivers_degrade_and_fail_at_their_moments(flown):
    result, truth = flown
    t, i = truth["time"], np.abs(truth["i_motor"])
    assert i[t < 10.0 - 1e-9].max() > 2.5  # the whole 5 A limit used before
    assert i[(t > 10.0 + 1e-9) & (t < 20.0 - 1e-9)].max() <= 2.5 + 1e-12  # half of it from 10 s
    assert i[t > 20.0 + 1e-9][:, 1].max() == 0.0 and i[t > 20.0 + 1e-9][:, [0, 2]].max() <= 2.5 + 1e-12
    said = [(t, text) for t, who, text in result.events if who == "rig"]
    assert (10.0, "every wheel's driver degraded to 0.5 of its current limit") in said
    assert (20.0, "wheel 2's driver failed open: no current") in said
    assert (15.0, "star tracker out until t = 18.000 s") in said


def test_a_window_of_lost_frames_and_the_requirements_anchored_to_a_fault(flown):
    result, _ = flown
    summary = result.summary
    gyro = message("GYRO_1").frame_id
    stamps = [f.timestamp for f in frames(io.BytesIO(result.log))]
    times = np.array([f.timestamp for f in frames(io.BytesIO(result.log)) if f.arbitration_id == gyro]) - stamps[0]
    def cycles(start: float, end: float) -> int:  # the frame's cycles in [start, end)
        return int(((times > start - 0.05) & (times < end - 0.05)).sum())

    assert cycles(5.0, 7.0) == 0 and cycles(4.0, 5.0) == 10 and cycles(7.0, 8.0) == 10  # all lost for 2 s
    assert any("no valid gyro or tachometer data" in text for _, _, text in result.events)  # the firmware saw it
    verdicts = {v["id"]: v for v in summary["requirements"]}
    assert verdicts["ACT-010"]["windows"] == [[pytest.approx(10.1), 40.0]] and verdicts["ACT-010"]["passed"]
    assert verdicts["ACT-020"]["windows"] == [[0.0, 10.0]] and verdicts["ACT-020"]["passed"]
    assert verdicts["ACT-020"]["worst"] > 0.1  # the full torque before the degradation
