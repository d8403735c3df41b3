"""Numbered requirements over timelines, through the whole bench: the imaging sequence meets every one;
the same sequence with one re-target's arrival made impossible fails exactly what depends on it, the
refusal's reason in its answer frame; a flight computer that never answers telecommands fails the answer
requirements and every window anchored to an answer as never anchored; the worst values agree with an
independent computation (scipy's rotations) from the log's truth and frames; JUnit names each by its id."""

from __future__ import annotations

import json
import threading
import tomllib
from pathlib import Path
from xml.etree import ElementTree

import can
import numpy as np
import pytest
from mcap.reader import make_reader
from scipy.spatial.transform import Rotation

from hil.flight.config import autopilot_config
from hil.flight.node import AutopilotNode
from hil.icd.bus import BusChoice
from hil.icd.database import TC_ACK, message, signals
from hil.log.reader import frames
from hil.running.runner import run_scenario
from hil.scenario.library import load_scenario
from hil.scenario.schema import Scenario, parse_scenario
from tests.support.bench import LIBRARY, hil

IMAGING = LIBRARY["imaging_sequence"]


def variant(path: Path, name: str, old: str, new: str) -> Scenario:
    text = path.read_text()
    assert old in text
    data = tomllib.loads(text.replace(old, new))
    data["name"] = name
    return parse_scenario(data, name)


def answers(log: Path) -> list[dict[str, float]]:
    """Every TC_ACK in the log, decoded here from its bytes."""
    ack = message(TC_ACK)
    return [signals(ack, bytes(f.data)) for f in frames(str(log)) if f.arbitration_id == ack.frame_id]


@pytest.fixture(scope="module")
def imaging(tmp_path_factory, fmu_path) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("imaging")
    return out, run_scenario(load_scenario(IMAGING), out, source=IMAGING).summary


def test_the_imaging_sequence_meets_every_requirement(imaging):
    _, summary = imaging
    flight = [f for f in summary["failures"] if not f.startswith("firmware_step_ms")]  # a stalled machine's aside
    assert flight == [], summary["failures"]
    assert summary["requirement_verdicts"] == {r.id: "pass" for r in load_scenario(IMAGING).requirement}


def test_an_impossible_retarget_fails_exactly_what_depends_on_it_and_its_answer_says_why(tmp_path, fmu_path):
    s = variant(IMAGING, "imaging_impossible", "arrival = 230.0", "arrival = 172.0")  # 20 deg in 2 s
    summary = run_scenario(s, tmp_path).summary
    failed = {v["id"]: v for v in summary["requirements"] if not v["passed"]}
    assert set(failed) == {"PNT-012", "CMD-020"}, failed
    assert failed["PNT-012"]["verdict"] == "never anchored"
    assert failed["CMD-020"]["why"] == "command 2: ARRIVAL_UNREACHABLE, wanted ACCEPTED"
    final = [a for a in answers(tmp_path / "run.mcap") if a["ack_seq"] == 2 and a["result"] != 8]
    assert [int(a["result"]) for a in final] == [4]  # ARRIVAL_UNREACHABLE, on the bus
    assert final[0]["ack_time"] > 172.0 + 1.0  # the earliest arrival the planner found
    assert any(f.startswith("requirement CMD-020: fail") for f in summary["failures"]) and not summary["passed"]


class Mute(AutopilotNode):
    """A flight computer that flies but never answers a telecommand: a test double on the bus."""

    def _send(self, name: str, values: dict[str, float], clamp: bool = False) -> None:
        if name != TC_ACK:
            super()._send(name, values, clamp)


def test_a_flight_computer_that_never_answers_fails_the_answers_and_what_they_anchor(tmp_path, fmu_path):
    s = load_scenario(LIBRARY["retarget_while_slewing"])
    bus = can.Bus(interface="virtual", channel="mute-flight-computer")
    node = Mute(bus, autopilot_config(s), sync_time=True, frame_seconds=0.0)
    serving = threading.Thread(target=node.run, daemon=True)
    serving.start()
    try:
        summary = run_scenario(s, tmp_path, bus=BusChoice("virtual", {"channel": "mute-flight-computer"}),
                               external=True).summary
    finally:
        node.stop()
        serving.join(10)
        bus.shutdown()
    verdicts = {v["id"]: v for v in summary["requirements"]}
    assert verdicts["CMD-010"]["verdict"] == "fail" and verdicts["CMD-010"]["why"] == \
        "command 1: no answer within one cycle"
    assert verdicts["CMD-020"]["verdict"] == "fail"
    assert verdicts["MOD-010"]["verdict"] == verdicts["PNT-010"]["verdict"] == "never anchored"
    assert verdicts["ACT-010"]["verdict"] == "pass"  # what does not hang on an answer is judged as ever


def test_the_worst_values_agree_with_the_logs_truth(imaging):
    """PNT-011 (the dwell at the first commanded target) and PNT-020 (the body rate over each dwell),
    recomputed from /plant/state and the TC_SLEW frames with scipy's rotations."""
    out, summary = imaging
    verdicts = {v["id"]: v for v in summary["requirements"]}
    with open(out / "run.mcap", "rb") as stream:
        states = [json.loads(m.data) for _, _, m in make_reader(stream).iter_messages(topics=["/plant/state"])]
    t = np.array([x["time"] for x in states])
    beta = np.array([x["beta"] for x in states])
    omega = np.array([x["omega"] for x in states])
    sent = {}
    for f in frames(str(out / "run.mcap")):
        if f.arbitration_id in (8, 9):
            sent.update(signals(message("TC_SLEW_1" if f.arbitration_id == 8 else "TC_SLEW_2"), bytes(f.data)))
            if f.arbitration_id == 9:
                break  # command 1's two frames
    v = np.array([sent["target_q1"], sent["target_q2"], sent["target_q3"]])
    target = Rotation.from_quat([*v, np.sqrt(1 - v @ v)])  # scipy: scalar last
    (start, end), = verdicts["PNT-011"]["windows"]
    inside = (t >= start - 1e-9) & (t < end - 1e-9)
    errors = (target.inv() * Rotation.from_quat(beta[inside][:, [1, 2, 3, 0]])).magnitude()
    assert verdicts["PNT-011"]["worst"] == pytest.approx(errors.max(), rel=1e-9, abs=1e-12)
    assert verdicts["PNT-011"]["at"] == pytest.approx(t[inside][np.argmax(errors)])
    rates = [np.linalg.norm(omega[(t >= a - 1e-9) & (t < b - 1e-9)], axis=1).max()
             for a, b in verdicts["PNT-020"]["windows"]]
    assert verdicts["PNT-020"]["worst"] == pytest.approx(max(rates), rel=1e-12)


def test_junit_has_a_testcase_per_requirement_named_by_its_id(tmp_path, fmu_path):
    junit = tmp_path / "junit.xml"
    scenarios = tmp_path / "scenarios"
    scenarios.mkdir()
    (scenarios / "refused.toml").write_text(LIBRARY["refused_command_realtime"].read_text().replace(
        'pacing = "realtime"', 'pacing = "lockstep"').replace('value = "ARRIVAL_PASSED"', 'value = "ACCEPTED"')
        + "\n[criteria]\nmax_firmware_step_ms = 1000.0  # JUnit's structure is tested here, not a machine's stalls\n")
    run = hil("suite", scenarios, "--out", tmp_path / "runs", "--junit", junit)
    assert run.returncode == 1, run.stderr
    suite = ElementTree.parse(junit).getroot().find("testsuite")
    cases = {(c.get("classname"), c.get("name")): c for c in suite.iter("testcase")}
    ids = [r.id for r in load_scenario(scenarios / "refused.toml").requirement]
    assert set(cases) == {("spacecraft-hil", "refused")} | {("spacecraft-hil.refused", i) for i in ids}
    assert cases[("spacecraft-hil", "refused")].find("failure") is None  # its terminal criteria: none failed
    failure = cases[("spacecraft-hil.refused", "CMD-020")].find("failure")
    assert failure is not None and failure.get("message") == "fail: command 1: ARRIVAL_PASSED, wanted ACCEPTED"
    assert all(cases[("spacecraft-hil.refused", i)].find("failure") is None for i in ids if i != "CMD-020")
    assert (suite.get("tests"), suite.get("failures")) == (str(len(ids) + 1), "1")


def test_the_firmware_check_covers_the_telecommands(imaging):
    """The ground's TC_* frames are inputs of the log like the rig's: the replayed firmware answers them
    with the recorded TC_ACKs, bit for bit."""
    out, _ = imaging
    run = hil("replay", out / "run.mcap", "--check-firmware")
    assert run.returncode == 0 and run.stdout.startswith("PASS: all "), run.stdout + run.stderr
    assert len([a for a in answers(out / "run.mcap")]) == 3  # one answer a command, checked with the rest


def test_a_campaign_gives_each_requirements_pass_rate_and_judges_its_criteria(tmp_path):
    from hil.campaign.loading import load_campaign
    from hil.campaign.statistics import wilson
    from hil.campaign.verdict import campaign_summary

    campaign, _, _ = load_campaign("imaging_dispersed")
    rows = [{"case": k, "status": "pass" if k < 36 else "fail",
             "requirement_verdicts.PNT-010": "pass" if k < 36 else "never anchored",
             "requirement_verdicts.CMD-010": "pass"} for k in range(40)]
    summary = campaign_summary(campaign, rows, 1.0)
    assert summary["requirement_rates"]["PNT-010"] == {"cases": 40, "met": 36, "rate": 0.9,
                                                       "rate_95": list(wilson(36, 40)), "never_anchored": 4,
                                                       "not_measured": 0}
    assert summary["failures"] == [f"requirement PNT-010: 36 of 40 cases met it, the 95 % lower bound "
                                   f"{wilson(36, 40)[0]:.4f} below 0.9"]  # CMD-010's 40 of 40 show 0.91
    bad = tmp_path / "bad.toml"
    bad.write_text('base = "imaging_sequence"\nruns = 10\nseed = 1\n[criteria.requirements]\n"PNT-099" = 0.5\n')
    with pytest.raises(Exception, match=r"criteria.requirements: the base scenario has no requirement 'PNT-099'"):
        load_campaign(bad)


def test_the_live_view_gets_each_window_as_it_opens_and_closes(imaging):
    """/bench/requirement_windows: each window said open when the run enters it and closed when it leaves,
    at those moments (the windows summary.json evaluates, each once)."""
    out, summary = imaging
    with open(out / "run.mcap", "rb") as stream:
        said = [(m.log_time, json.loads(m.data)) for _, _, m in make_reader(stream).iter_messages(
            topics=["/bench/requirement_windows"])]
    start = min(t for t, _ in said) / 1e9  # the first window opens at t = 0 (ACT-010's)
    opened = {(w["id"], w["start"], w["end"]) for _, w in said if w["state"] == "open"}
    expected = {(v["id"], a, b) for v in summary["requirements"] if v["quantity"] not in ("answer", "answer_latency")
                for a, b in v["windows"]}
    assert opened == expected
    for t, w in said:
        assert t / 1e9 - start == pytest.approx(w["start"] if w["state"] == "open" else w["end"], abs=1e-6)
    assert {w["id"] for _, w in said if w["state"] == "closed"} == {"PNT-010", "PNT-011", "PNT-012", "PNT-020",
                                                                   "MOD-010", "EST-010"}  # the rest open to the end


def test_the_terminal_error_is_to_the_target_in_force_at_the_end(imaging):
    """The imaging sequence ends at its fourth target, commanded in flight (35 deg about (1, 1, 0)): the
    summary's terminal attitude error is the angle to it as its TC_SLEW frames carried it (the ICD's 1e-6),
    recomputed from the log's last truth with scipy, not to the [manoeuvre]'s first target (0.8 rad away)."""
    out, summary = imaging
    with open(out / "run.mcap", "rb") as stream:
        read = {c.topic: json.loads(m.data) for _, c, m in make_reader(stream).iter_messages(
            topics=["/plant/state", "/can/TC_SLEW_1", "/can/TC_SLEW_2"])}  # the last of each
    q = read["/plant/state"]["beta"]
    truth = Rotation.from_quat([q[1], q[2], q[3], q[0]])
    first, second = read["/can/TC_SLEW_1"], read["/can/TC_SLEW_2"]
    x, y, z = first["target_q1"], first["target_q2"], second["target_q3"]
    target = Rotation.from_quat([x, y, z, np.sqrt(1.0 - x * x - y * y - z * z)])
    assert target.magnitude() == pytest.approx(np.radians(35.0), abs=1e-5)
    assert summary["terminal_attitude_error_rad"] == pytest.approx((target.inv() * truth).magnitude(), abs=1e-9)
    assert summary["terminal_attitude_error_rad"] < 1e-5


@pytest.mark.parametrize("name, arrival", [("retarget_while_slewing", 150.0), ("commanded_safe", 270.0)])
def test_the_arrival_is_judged_against_the_arrival_asked_for_the_target_in_force(tmp_path, fmu_path, name, arrival):
    """A slew commanded in flight, a RESUME after SAFE: the arrival measured at the target in force at the end
    and its ratio to the arrival that command asked (its TC_ACK's), not to the [manoeuvre]'s t_final."""
    summary = run_scenario(load_scenario(LIBRARY[name]), tmp_path).summary
    assert summary["terminal_attitude_error_rad"] < 1e-6
    assert summary["arrival_time_s"] == pytest.approx(arrival, abs=0.1)
    assert summary["arrival_ratio"] == pytest.approx(1.0, abs=1e-3)
