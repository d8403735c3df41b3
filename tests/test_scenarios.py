"""Every scenario in scenarios/ is a HIL test: it runs through the whole bench on a virtual CAN bus."""

import json
import subprocess
import sys
from pathlib import Path
from xml.etree import ElementTree

import pytest
from mcap.reader import make_reader

from hil.runner import run_scenario
from hil.scenario import load_scenario

SCENARIOS = sorted((Path(__file__).parents[1] / "scenarios").glob("*.toml"))


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_scenario_passes_on_virtual_bus(path, tmp_path, fmu_path):
    result = run_scenario(load_scenario(path), tmp_path)
    assert result.summary["passed"], result.summary["failures"]
    assert result.summary["frames_logged"] == result.summary["frames_sent"]


def test_paper_scenario_through_the_cli(tmp_path, fmu_path):
    out = tmp_path / "paper"
    run = subprocess.run([sys.executable, "-m", "hil.cli", "run", "scenarios/vadali_junkins_100deg.toml", "--out",
                          str(out)], capture_output=True, text=True, cwd=Path(__file__).parents[1])
    assert run.returncode == 0, run.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["gamma_dot_0"] == pytest.approx([0.0023294, 0.0035972, -0.0007843], abs=5e-8)
    assert summary["terminal_attitude_error_rad"] <= 1e-6 and summary["terminal_rate_error_rad_s"] <= 1e-6
    assert summary["frames_logged"] == summary["frames_sent"] > 0
    for plot in ("fig_d1_gamma.png", "fig_d2_omega.png", "fig_d3_torque.png", "wheel_speeds.png"):
        assert (out / plot).stat().st_size > 10_000
    with open(out / "run.mcap", "rb") as stream:
        reader = make_reader(stream)
        frames = sum(1 for _ in reader.iter_messages(topics=["/can/frames"]))
        summary_topics = {c.topic for c in reader.get_summary().channels.values()}
    assert frames == summary["frames_sent"]
    assert {"/can/frames", "/plant/state", "/can/WHEEL_CMD", "/can/GYRO_1"} <= summary_topics


@pytest.mark.parametrize(("edit", "named"), [
    ("duration = \"long\"", "duration must be a finite number"),
    ("colour = 3", "unknown key colour"),
    ("[spacecraft]\nI0 = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]]",
     "spacecraft.I0 must be positive definite"),
    ("[autopilot]\nguidance = \"magic\"", "autopilot.guidance must be"),
    ("[faults]\ncommand_delay_cycles = -1", "faults.command_delay_cycles must not be negative"),
    ("[faults]\ncommand_delay_cycles = 1.5", "command_delay_cycles must be int"),
])
def test_malformed_scenarios_exit_2_naming_the_field(tmp_path, edit, named):
    bad = tmp_path / "bad.toml"
    base = "duration = 10.0\n[manoeuvre]\nt_final = 10.0\n"
    if edit.startswith("duration"):
        text = base.replace("duration = 10.0", edit)
    else:
        text = f"{base}{edit}\n" if edit.startswith("[") else f"{edit}\n{base}"
    bad.write_text(text)
    run = subprocess.run([sys.executable, "-m", "hil.cli", "run", str(bad)], capture_output=True, text=True)
    assert run.returncode == 2
    assert named in run.stderr and "Traceback" not in run.stderr


def test_missing_field_is_named(tmp_path):
    bad = tmp_path / "missing.toml"
    bad.write_text("duration = 10.0\n")
    run = subprocess.run([sys.executable, "-m", "hil.cli", "run", str(bad)], capture_output=True, text=True)
    assert run.returncode == 2 and "missing field manoeuvre" in run.stderr


def test_target_that_appendix_c_rejects_without_fallback_exits_2(tmp_path):
    bad = tmp_path / "tumble.toml"
    bad.write_text("duration = 200.0\n[manoeuvre]\nt_final = 200.0\n[initial]\n"
                   "quaternion = [0.64278761, 0.44227597, 0.44227597, 0.44227597]\nomega = [0.03, 0.03, 0.03]\n"
                   "[autopilot]\nfallback = false\n")
    run = subprocess.run([sys.executable, "-m", "hil.cli", "run", str(bad)], capture_output=True, text=True)
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert "initial.omega: Appendix C rejects the direct slew (gamma0 falls to 0" in run.stderr


def test_failed_criteria_exit_1(tmp_path):
    strict = tmp_path / "strict.toml"
    strict.write_text("duration = 5.0\n[initial]\naxis = [0.0, 0.0, 1.0]\nangle_deg = 10.0\n[manoeuvre]\n"
                      "t_final = 20.0\n[criteria]\nterminal_attitude_error_rad = 1e-9\n")
    run = subprocess.run([sys.executable, "-m", "hil.cli", "run", str(strict), "--out", str(tmp_path / "out")],
                         capture_output=True, text=True)
    assert run.returncode == 1
    assert "FAIL: terminal_attitude_error_rad" in run.stdout
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["passed"] is False


def test_real_time_run_from_the_cli_plots_its_timing(tmp_path):
    out = tmp_path / "rt"
    run = subprocess.run([sys.executable, "-m", "hil.cli", "run", "scenarios/rest_to_rest.toml", "--pacing", "realtime",
                          "--duration", "1.5", "--out", str(out)], capture_output=True, text=True,
                         cwd=Path(__file__).parents[1])
    assert run.returncode == 1, run.stderr  # 1.5 s of an 80 s slew: far from the target, as it should be
    summary = json.loads((out / "summary.json").read_text())
    assert summary["sim_time_s"] == pytest.approx(1.5)
    assert len(summary["cycle_jitter_ms_p50_p99_max"]) == 3
    assert (out / "timing.png").stat().st_size > 10_000


def test_bad_duration_on_the_command_line_exits_2(tmp_path):
    run = subprocess.run([sys.executable, "-m", "hil.cli", "run", "scenarios/rest_to_rest.toml", "--duration", "0"],
                         capture_output=True, text=True, cwd=Path(__file__).parents[1])
    assert run.returncode == 2 and "--duration: must be a positive number, got '0'" in run.stderr


def test_suite_runs_each_scenario_and_writes_junit(tmp_path, fmu_path):
    """`hil suite DIR`: a verdict per file, the runs under --out, JUnit XML; one broken file is an error
    verdict and the suite goes on."""
    scenarios = tmp_path / "scenarios"
    scenarios.mkdir()
    slew = "duration = 30.0\n[initial]\naxis = [0.0, 0.0, 1.0]\nangle_deg = 10.0\n[manoeuvre]\nt_final = 30.0\n"
    (scenarios / "good.toml").write_text(slew + "[criteria]\nterminal_attitude_error_rad = 1e-6\n")
    (scenarios / "strict.toml").write_text(slew.replace("duration = 30.0", "duration = 5.0")
                                           + "[criteria]\nterminal_attitude_error_rad = 1e-9\n")
    (scenarios / "broken.toml").write_text("duration = \"x\"\n")
    junit = tmp_path / "junit.xml"
    run = subprocess.run([sys.executable, "-m", "hil.cli", "suite", str(scenarios), "--out", str(tmp_path / "runs"),
                          "--junit", str(junit)], capture_output=True, text=True)
    assert run.returncode == 2, run.stderr  # an error verdict outranks a failure
    assert "FAIL strict: terminal_attitude_error_rad" in run.stdout
    assert "ERROR broken:" in run.stdout and "duration must be a finite number" in run.stdout
    suite = ElementTree.parse(junit).getroot().find("testsuite")
    assert (suite.get("tests"), suite.get("failures"), suite.get("errors")) == ("3", "1", "1")
    cases = {case.get("name"): case for case in suite.iter("testcase")}
    assert cases["good"].find("failure") is None and cases["strict"].find("failure") is not None
    assert json.loads((tmp_path / "runs" / "good" / "summary.json").read_text())["passed"] is True
    assert (tmp_path / "runs" / "strict" / "run.mcap").exists()
