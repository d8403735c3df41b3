"""The flight computer's execution-time monitor and its background planning: every control step timed by
the flight node and reported in AP_TIMING, scored by the bench from the frames; no control step does more
than its slice of planning, counted in units of work, not measured in time; a plan not made by its
deadline is said and counted; a step over its budget fails the run by default."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from firmware_model.autopilot import Autopilot, Measurement
from hil.flight.config import autopilot_config
from hil.icd.codec import Codec
from hil.icd.database import AP_TIMING, database, machine_frame_ids
from hil.log.reader import read_run
from hil.running.runner import run_scenario
from tests.support.bench import FIX_TAKEN_AS_TRUE, PAPER_FILE, short
from tests.support.reference_plant import PAPER_BETA, PAPER_OMEGA

TUMBLE = np.asarray(PAPER_OMEGA) / np.linalg.norm(PAPER_OMEGA) * 0.12  # rad/s: the user's big tumble


def test_every_cycle_reports_its_step_and_the_bench_scores_it_from_the_frames(paper, tmp_path):
    result = run_scenario(short(paper, 3.0), tmp_path, source=PAPER_FILE)
    codec = Codec()
    timing = [d.signals for f in read_run(tmp_path / "run.mcap").frames
              if (d := codec.decode(f)) and d.name == AP_TIMING]
    assert len(timing) == result.summary["cycles"] == 30
    cpu = np.array([t["step_cpu"] for t in timing])
    assert np.all(cpu > 0) and {t["step_budget"] for t in timing} == {20.0}  # 20 % of the 100 ms period
    assert result.summary["firmware_step_ms"] == pytest.approx(list(np.percentile(cpu, (50, 99, 100))), abs=1e-9)
    assert result.summary["firmware_step_budget_ms"] == 20.0 and result.summary["firmware_overruns"] == 0
    assert machine_frame_ids() == {database().get_message_by_name(AP_TIMING).frame_id}


def test_a_step_over_its_budget_is_an_overrun_counted_said_and_failed_by_default(paper):
    s = short(paper, 2.0, autopilot__step_budget_ms=0.1)  # the first step plans the slew: more than 0.1 ms
    result = run_scenario(s, None, log="none")
    summary = result.summary
    assert summary["firmware_step_budget_ms"] == 0.1 and 1 <= summary["firmware_overruns"] <= summary["cycles"]
    assert any(f.startswith("firmware_step_ms max = ") and "wanted <= 0.1" in f for f in summary["failures"])
    assert len([e for e in result.events if "overran its budget" in e[2]]) == 1  # said once, counted always
    relaxed = run_scenario(short(s, 2.0, criteria__max_firmware_step_ms=1e3), None, log="none").summary
    assert not any(f.startswith("firmware_step_ms") for f in relaxed["failures"])


def work_per_step(autopilot: Autopilot, steps: int, measurement: Measurement) -> list[int]:
    """Plan checks (half a plan's samples checked against the wheels) in each control step: a count of the
    planner's work, which was a whole plan per check inline before."""
    calls = [0]
    check = autopilot.planner.excess_at

    def counted(*args, **kwargs):
        calls[0] += 1
        return check(*args, **kwargs)

    autopilot.planner.excess_at = counted  # type: ignore[method-assign]
    per_step = []
    for k in range(steps):
        before = calls[0]
        autopilot.step(dataclasses.replace(measurement, time=k * autopilot.config.period))
        per_step.append(calls[0] - before)
    return per_step


def test_no_control_step_plans_more_than_its_slice(paper):
    """The big tumble's first plan takes 30 plan checks and a predicted detumble: once inline in the first
    step; now a slice a step, bounded by a count (the work is the same on any machine)."""
    autopilot = Autopilot(autopilot_config(paper))
    slice_ = autopilot.config.planning_slice
    per_step = work_per_step(autopilot, 60, Measurement(0.0, TUMBLE, np.zeros(3), np.asarray(PAPER_BETA)))
    assert max(per_step) <= slice_ and sum(per_step) > 3 * slice_  # the work was spread over many steps
    assert autopilot.mode.name == "DETUMBLE"


def test_the_wait_is_said_flown_as_braking_and_a_late_plan_counted():
    from hil.scenario.library import load_scenario
    from tests.support.bench import LIBRARY

    config = dataclasses.replace(autopilot_config(load_scenario(LIBRARY["vadali_junkins_100deg"])), plan_deadline=0.5)
    autopilot = Autopilot(config)
    events, commands = [], []
    for k in range(60):
        command = autopilot.step(Measurement(k * 0.1, TUMBLE, np.zeros(3), np.asarray(PAPER_BETA)))
        events += command.events
        commands.append(command)
    waiting = [c for c in commands if c.planning]
    assert waiting and all(c.mode.name == "ACQUIRE" for c in waiting)
    assert all(np.all(np.sign(c.torque) == np.sign(TUMBLE)) for c in waiting)  # braking against the tumble
    assert "planning the manoeuvre in the background; braking on meanwhile" in events[0]
    late = [e for e in events if "late: not made" in e]
    assert len(late) == 1 and commands[-1].late_plans == 1
    assert any("the manoeuvre planned in" in e for e in events)


def test_lock_step_takes_a_plan_up_at_the_same_cycle_in_every_run(paper):
    s = short(paper, 4.0, initial__omega=TUMBLE.tolist())
    runs = [run_scenario(s, None, log="none") for _ in range(2)]
    planned = [[e for e in r.events if "planned in" in e[2]] for r in runs]
    assert planned[0] and planned[0] == planned[1]  # the same time and the same units of work


def test_safe_tries_again_in_silence_until_a_plan_fits():
    """SAFE after a refusal plans again once a retry_period, each attempt in the background; a refusal the
    retry meets again is not said again (the event stream carries each fact once)."""
    from hil.campaign.cases import case
    from hil.campaign.loading import load_campaign

    campaign, base, _ = load_campaign("envelope")
    scenario = case(campaign, base, 9)[0]  # a spin, its attitude fixed: a stream to drive the mode machine; no
    # manoeuvre within the wheels' limits reaches the target by 150 s, braking at once or after a coast
    autopilot = Autopilot(dataclasses.replace(autopilot_config(scenario), belief=FIX_TAKEN_AS_TRUE,
                                              latest_arrival=150.0))
    m = Measurement(0.0, np.asarray(scenario.initial.omega), np.asarray(scenario.initial.Omega),
                    scenario.initial.attitude)
    events = []
    for k in range(200):
        events += autopilot.step(dataclasses.replace(m, time=k * 0.1)).events
    assert autopilot.mode.name == "SAFE"
    assert len([e for e in events if "guidance refused" in e]) == 1
    assert len([e for e in events if "planning the manoeuvre in the background" in e]) == 1, events


def test_the_step_is_timed_without_the_interpreters_collections():
    """A collection of the whole process (in a Dask worker, up to 80 ms of the bench's heap) is not the
    firmware's work: the flight node times the step with the collector off, and turns it on after."""
    import gc

    import can

    from hil.flight.node import AutopilotNode
    from hil.icd.database import RIG
    from hil.scenario.library import load_scenario

    bus = can.Bus(interface="virtual", channel="gc-test", receive_own_messages=False)
    node = AutopilotNode(bus, autopilot_config(short(load_scenario(PAPER_FILE), 1.0)))
    seen = []
    step = node.firmware.step
    node.firmware.step = lambda m: seen.append(gc.isenabled()) or step(m)  # type: ignore[method-assign]
    rig = Codec(RIG)
    for name, signals in (("GYRO_1", {"rate_x": 0.01, "rate_y": 0.005}), ("GYRO_2", {"rate_z": 0.001}),
                          ("TACH_1", {"speed_1": 0.0, "speed_2": 0.0}), ("TACH_2", {"speed_3": 0.0}),
                          ("ATTITUDE_1", {"q0": PAPER_BETA[0], "q1": PAPER_BETA[1]}),
                          ("ATTITUDE_2", {"q2": PAPER_BETA[2], "q3": PAPER_BETA[3]}),
                          ("SYNC", {"cycle": 0, "period_us": 100_000})):
        node.handle(rig.encode(name, signals))
    bus.shutdown()
    assert seen == [False] and gc.isenabled()


def test_a_tumbles_first_plan_costs_the_same_work_at_100_hz_as_at_10_hz():
    """The detumble is predicted in steps of at least 0.1 s whatever the control period: at 100 Hz (one
    unit of planning a step) the first plan of the library's real-time tumble is made within its 1 s
    deadline, not ten times the work later."""
    from hil.scenario.library import library, load_scenario

    s = short(load_scenario(library()["realtime_tumble_150deg"]), 1.5, bus__pacing="lockstep")
    units = {}
    for rate in (10.0, 100.0):
        result = run_scenario(s.with_values({"autopilot.rate_hz": rate}), None, log="none")
        planned = next((text for _, _, text in result.events if "the manoeuvre planned in" in text), "")
        assert planned, f"no plan made by 1.5 s at {rate:g} Hz"
        units[rate] = int(planned.split("(")[1].split()[0])
        # made by its deadline (a count of units, the same on any machine; a step's CPU time is not)
        assert not any("late: not made" in text for _, _, text in result.events), rate
    assert abs(units[100.0] - units[10.0]) <= 0.1 * units[10.0]


@pytest.mark.parametrize("pacing, collecting", [("realtime", False), ("lockstep", True)])
def test_a_real_time_run_is_paced_with_the_cyclic_collector_off(paper, monkeypatch, pacing, collecting):
    import gc

    from hil.judging.score import History

    seen = []
    add = History.add
    monkeypatch.setattr(History, "add", lambda self, *a: seen.append(gc.isenabled()) or add(self, *a))
    run_scenario(short(paper, 0.5, bus__pacing=pacing), None, log="none")
    assert seen and set(seen) == {collecting} and gc.isenabled()
