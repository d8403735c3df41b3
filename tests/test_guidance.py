"""Guidance across the envelope, through the whole bench: an arrival the wheels cannot meet moved and
announced on the bus when planned, a tumble ten times the paper's braked and flown, a start near 180 deg,
a refusal only beyond the wheels' storage, and a sample of the envelope campaign's hardest cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_model.planner import TORQUE_MARGIN
from hil.campaign.cases import case, final_momentum
from hil.campaign.loading import load_campaign
from hil.icd.codec import Codec
from hil.icd.database import AP_STATUS, mode_number
from hil.log.reader import read_run
from hil.running.runner import run_scenario
from tests.support.reference_plant import I_MAX, K_M, PAPER_BETA, PAPER_I0, PAPER_OMEGA

ENVELOPE = "envelope"


def statuses(log: bytes, tmp_path) -> list[dict[str, float]]:
    """Every AP_STATUS the flight computer sent, decoded from the run's MCAP log."""
    path = tmp_path / "run.mcap"
    path.write_bytes(log)
    codec = Codec()
    return [d.signals for frame in read_run(path).frames if (d := codec.decode(frame)) and d.name == AP_STATUS]


def test_the_papers_slew_flies_as_asked_against_a_lower_bound_computed_here(paper):
    summary = run_scenario(paper, None, log="none").summary
    assert summary["planned_arrival_s"] == 100.0 and summary["detumble_time_s"] is None
    torque = math.sqrt(3) * K_M * I_MAX  # the triad's most, along a diagonal
    bound = (np.linalg.norm(PAPER_I0 @ PAPER_OMEGA) / torque
             + 2 * math.sqrt(2 * math.acos(PAPER_BETA[0]) * np.linalg.eigvalsh(PAPER_I0).max() / torque))
    assert summary["arrival_lower_bound_s"] == pytest.approx(bound, rel=1e-7)  # PAPER_BETA has 8 digits
    assert summary["arrival_ratio"] == pytest.approx(summary["arrival_time_s"] / 100.0)


@pytest.mark.slow
def test_an_arrival_the_wheels_cannot_meet_is_moved_and_announced_when_planned(paper, tmp_path):
    """The paper's slew asked in 40 s of 0.2 N m wheels: AP_STATUS says the later arrival from the first
    frame after the plan is made (within the first second), and the body is there then, without
    saturating and without a re-plan."""
    result = run_scenario(paper.with_values({"manoeuvre.t_final": 40.0, "duration": 90.0}), None, log="all")
    summary, frames = result.summary, statuses(result.log, tmp_path)
    planned = next(k for k, f in enumerate(frames) if not f["planning"])
    assert planned < 10 and all(f["planning"] for f in frames[:planned])  # said while it was being made
    assert frames[planned]["arrival_moved"] == 1
    assert frames[planned]["t_final"] == pytest.approx(summary["planned_arrival_s"])
    assert 60.0 < summary["planned_arrival_s"] < 90.0 and summary["replans"] == 0
    assert summary["arrival_time_s"] == pytest.approx(summary["planned_arrival_s"], abs=0.2)
    assert summary["saturation_events"] == 0 and summary["max_wheel_torque_nm"] <= 0.2
    assert summary["terminal_attitude_error_rad"] <= 1e-6 and summary["final_mode"] == "HOLD"
    assert any("arrival moved from 40.00 s" in text for t, _, text in result.events if t < 1.0)


@pytest.mark.slow
def test_a_tumble_ten_times_the_papers_is_braked_and_flown_to_the_arrival_announced_at_once(paper, tmp_path):
    """The user's case: |omega(0)| = 0.12 rad/s. Braking from the first cycle, DETUMBLE once the plan is
    made (never SAFE), the arrival announced then is when the body is at the target, and it is there at
    rest within 1e-6."""
    omega = (np.asarray(PAPER_OMEGA) / np.linalg.norm(PAPER_OMEGA) * 0.12).tolist()
    s = paper.with_values({"initial.omega": omega, "duration": 600.0, "stop_after_hold_s": 10.0})
    result = run_scenario(s, None, log="all")
    summary, frames = result.summary, statuses(result.log, tmp_path)
    planned = next(k for k, f in enumerate(frames) if not f["planning"])
    assert planned <= 50 and frames[planned]["mode"] == mode_number("DETUMBLE")  # braking from the first cycle
    assert mode_number("SAFE") not in {f["mode"] for f in frames}
    assert summary["detumble_time_s"] > 10.0 and summary["planned_arrival_s"] > 100.0 and summary["replans"] == 0
    assert summary["arrival_time_s"] == pytest.approx(summary["planned_arrival_s"], abs=0.5)
    assert summary["terminal_attitude_error_rad"] <= 1e-6 and summary["terminal_rate_error_rad_s"] <= 1e-6
    assert summary["final_mode"] == "HOLD" and summary["max_wheel_torque_nm"] <= 0.2
    assert summary["sim_time_s"] == pytest.approx(summary["arrival_time_s"] + 10.0, abs=0.3)  # held 10 s, then ended


def test_beyond_the_wheels_storage_the_refusal_is_immediate_and_says_why(paper):
    direction = np.array([0.0, 0.0, 1.0])
    omega = 1.1 * paper.spacecraft.IA * paper.motor.Omega_max / (np.asarray(paper.spacecraft.I0) @ direction)[2]
    s = paper.with_values({"initial.quaternion": [1.0, 0.0, 0.0, 0.0], "initial.omega": (omega * direction).tolist(),
                           "duration": 0.5})
    result = run_scenario(s, None, log="none")
    rates = np.linalg.norm(np.array(result.history.omega), axis=1)
    assert result.summary["final_mode"] == "SAFE" and np.all(np.diff(rates) < 0)  # damped from the first cycle
    refusal = next(text for t, _, text in result.events if t == 0.0 and "guidance refused" in text)
    assert "exceeds what the wheels can store" in refusal and "wheel 3 would turn at 691." in refusal


def hardest_envelope_cases(draws: int = 300) -> list[int]:
    """From the envelope campaign's first cases: the largest tumble for the wheels, the start nearest
    180 deg, the shortest t_final, and the largest tumble with a start beyond 150 deg."""
    campaign, base, _ = load_campaign(ENVELOPE)
    drawn = [case(campaign, base, k)[0] for k in range(draws)]
    storage = [np.abs(final_momentum(s, np.asarray(s.initial.omega))).max() / (s.spacecraft.IA * s.motor.Omega_max)
               for s in drawn]
    angle = [2 * math.acos(min(1.0, abs(s.initial.attitude[0]))) for s in drawn]
    far = [k for k in range(draws) if angle[k] > math.radians(150)]
    return sorted({int(np.argmax(storage)), int(np.argmax(angle)), int(np.argmin([s.manoeuvre.t_final for s in drawn])),
                   max(far, key=lambda k: storage[k])})


@pytest.mark.slow
@pytest.mark.parametrize("k", hardest_envelope_cases())
def test_the_hardest_envelope_cases_end_at_the_target_within_the_wheels(k):
    campaign, base, _ = load_campaign(ENVELOPE)
    summary = run_scenario(case(campaign, base, k)[0], None, log="none").summary
    assert summary["passed"], summary["failures"]
    assert summary["terminal_attitude_error_rad"] <= 1e-6 and summary["terminal_rate_error_rad_s"] <= 1e-6
    assert summary["final_mode"] == "HOLD" and summary["replans"] == 0


GUIDANCE_SHARE = 1e-4  # N m above the planner's margin the regulator may take (docs/campaigns.md: 2e-5 seen)


@pytest.mark.parametrize("k", [278, 316, 353, 569])
def test_a_slow_tumbles_direct_slew_keeps_the_torque_margin(k):
    """Envelope cases whose slow tumble (0.03 to 0.06 rad/s) is braked for 1.2 to 1.6 s while its plan is
    made, the plan a direct slew: made from the state it was asked in, the guidance took up the braking
    beyond the planner's margin (0.1997, 0.1723 and 0.1999 N m). Made again from the state of the step it
    is taken up in, and checked where its ramp ends, the slew keeps 0.85 of the 0.2 N m the drivers give,
    and the guidance's share above it (case 353, the envelope's largest: 0.170018 N m)."""
    campaign, base, _ = load_campaign(ENVELOPE)
    result = run_scenario(case(campaign, base, k)[0], None, log="none")
    summary = result.summary
    assert summary["passed"] and summary["final_mode"] == "HOLD", summary["failures"]
    assert any("planning the manoeuvre in the background; braking on" in text for _, _, text in result.events)
    assert summary["max_wheel_torque_nm"] <= TORQUE_MARGIN * K_M * I_MAX + GUIDANCE_SHARE


@pytest.mark.slow
def test_a_tumble_whose_stop_cannot_be_slewed_from_is_braked_from_further_along_its_precession():
    """The envelope's case 274 (0.35 rad/s, 69 % of the wheels' storage): braked at once, the body would
    stop with its momentum nearly opposite where the target has it, and no slew from there fits (SAFE on
    the release before). SAFE's retries coast, the momentum precessing through the body, and plan to brake
    later; one fits, and the body is at the target at rest at the arrival that retry announced."""
    campaign, base, _ = load_campaign(ENVELOPE)
    result = run_scenario(case(campaign, base, 274)[0], None, log="none")
    summary = result.summary
    assert summary["passed"], summary["failures"]
    assert summary["terminal_attitude_error_rad"] <= 1e-6 and summary["terminal_rate_error_rad_s"] <= 1e-6
    assert summary["final_mode"] == "HOLD" and summary["max_wheel_speed_rad_s"] <= 628.3
    texts = [text for _, _, text in result.events]
    refused = next(k for k, text in enumerate(texts) if "ACQUIRE -> SAFE: guidance refused" in text)
    coasting = next(k for k, text in enumerate(texts) if "SAFE -> DETUMBLE" in text and "coasting until" in text)
    assert refused < coasting
    assert summary["arrival_time_s"] == pytest.approx(summary["planned_arrival_s"], abs=0.5)  # AP_STATUS's, from SAFE
    assert summary["arrival_time_s"] < 1048.0


@pytest.mark.slow
def test_the_library_guidance_scenarios_keep_their_documented_figures():
    """docs/results.md: the saturation reset and the detumble scenarios, through the bench."""
    from hil.scenario.library import load_scenario
    from tests.support.bench import LIBRARY

    reset = run_scenario(load_scenario(LIBRARY["saturation_reset"]), None, log="none").summary
    assert reset["planned_arrival_s"] == pytest.approx(75.4, abs=0.1)  # moved from 40 s when planned
    assert reset["replans"] == 2 and reset["t_final_s"] == pytest.approx(82.2, abs=0.1)
    assert reset["terminal_attitude_error_rad"] <= 1e-6 and reset["final_mode"] == "HOLD"
    braked = run_scenario(load_scenario(LIBRARY["singularity_fallback"]), None, log="none").summary
    assert braked["detumble_time_s"] == pytest.approx(12.4, abs=0.2) and braked["planned_arrival_s"] == 200.0
    assert braked["terminal_attitude_error_rad"] <= 1e-7 and braked["max_wheel_torque_nm"] <= 0.2
