"""The `hil` command as a user meets it: exit codes that mean one thing each, one line for bad input,
output directories that hold one run, and logs that other tools read."""

import json
import os
import signal
import subprocess
import sys
from xml.etree import ElementTree

import can
import pytest
from mcap.reader import make_reader

from hil import __version__
from hil.cli import main
from hil.icd.database import bus_load_percent
from hil.log.reader import read_run
from tests.support.bench import PAPER_FILE, autopilot_frames, hil, rig_frames
from tests.support.processes import frames_so_far, interruptible, wait_until

SHORT_SLEW = ("duration = {duration}\n[initial]\naxis = [0.0, 0.0, 1.0]\nangle_deg = 10.0\n[manoeuvre]\n"
              "t_final = 30.0\n")


@pytest.fixture(scope="module")
def short_log(paper_3s):
    return paper_3s / "run.mcap"


def test_version_and_python_dash_m():
    run = subprocess.run([sys.executable, "-m", "hil", "--version"], capture_output=True, text=True)
    assert run.returncode == 0 and run.stdout.strip() == f"hil {__version__}"


def test_a_library_scenario_runs_by_name_and_the_library_lists(short_log):
    summary = json.loads((short_log.parent / "summary.json").read_text())
    assert summary["scenario"] == "vadali_junkins_100deg" and summary["sim_time_s"] == pytest.approx(3.0)
    assert summary["status"] == "fail" and summary["failures"][0].startswith("terminal_attitude_error_rad")
    listing = hil("run", "--list")
    assert listing.returncode == 0 and "vadali_junkins_100deg" in listing.stdout and "rest_to_rest" in listing.stdout


@pytest.mark.slow
def test_paper_scenario_through_the_cli(tmp_path, fmu_path):
    out = tmp_path / "paper"
    run = hil("run", PAPER_FILE, "--out", out)
    assert run.returncode == 0, run.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["gamma_dot_0"] == pytest.approx([0.0023294, 0.0035972, -0.0007843], abs=5e-8)  # the paper's
    assert summary["h_inertial"] == pytest.approx([0.22030, 0.90914, 0.28042], abs=5e-6)  # 1.90914 is a typo
    assert summary["terminal_attitude_error_rad"] <= 1e-6 and summary["terminal_rate_error_rad_s"] <= 1e-6
    assert summary["arrival_time_s"] == pytest.approx(100.0) and summary["status"] == "pass"
    for plot in ("fig_d1_gamma.png", "fig_d2_omega.png", "fig_d3_torque.png", "wheel_speeds.png", "wheel_voltages.png",
                 "estimation.png"):
        assert (out / plot).stat().st_size > 10_000
    with open(out / "run.mcap", "rb") as stream:
        topics = {c.topic for c in make_reader(stream).get_summary().channels.values()}
    assert {"/can/frames", "/plant/state", "/plant/attitude", "/events", "/can/WHEEL_CMD"} <= topics
    assert "ACQUIRE -> SLEW" in run.stdout


@pytest.mark.slow
def test_failed_criteria_exit_1(tmp_path, fmu_path):
    strict = tmp_path / "strict.toml"
    strict.write_text(SHORT_SLEW.format(duration=5.0) + "[criteria]\nterminal_attitude_error_rad = 1e-9\n")
    run = hil("run", strict, "--out", tmp_path / "out")
    assert run.returncode == 1
    assert "FAIL: terminal_attitude_error_rad" in run.stdout
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["passed"] is False


@pytest.mark.slow
def test_real_time_run_from_the_cli_plots_its_timing(tmp_path, fmu_path):
    out = tmp_path / "rt"
    run = hil("run", "rest_to_rest", "--pacing", "realtime", "--duration", "1.5", "--out", out)
    assert run.returncode == 1, run.stderr  # 1.5 s of an 80 s slew: far from the target, as it should be
    summary = json.loads((out / "summary.json").read_text())
    assert summary["sim_time_s"] == pytest.approx(1.5) and len(summary["cycle_jitter_ms_p50_p99_max"]) == 3
    assert (out / "timing.png").stat().st_size > 10_000


@pytest.mark.slow
def test_suite_runs_each_scenario_writes_junit_and_goes_on_past_errors(tmp_path, fmu_path):
    scenarios = tmp_path / "scenarios"
    scenarios.mkdir()
    (scenarios / "good.toml").write_text(SHORT_SLEW.format(duration=30.0)
                                         + "[criteria]\nterminal_attitude_error_rad = 1e-6\n")
    (scenarios / "strict.toml").write_text(SHORT_SLEW.format(duration=5.0)
                                           + "[criteria]\nterminal_attitude_error_rad = 1e-9\n")
    (scenarios / "broken.toml").write_text("duration = \"x\"\n")
    (scenarios / "binary.toml").write_bytes(bytes(range(256)))
    (scenarios / "zz_last.toml").write_text(SHORT_SLEW.format(duration=2.0))
    junit = tmp_path / "junit.xml"
    run = hil("suite", scenarios, "--out", tmp_path / "runs", "--junit", junit)
    assert run.returncode == 1, run.stderr  # the suite ran: its bad files are error verdicts, not "nothing ran"
    assert "FAIL strict: terminal_attitude_error_rad" in run.stdout
    assert "ERROR broken:" in run.stdout and "duration must be a finite number" in run.stdout
    assert "ERROR binary:" in run.stdout and "not UTF-8 text" in run.stdout
    suite = ElementTree.parse(junit).getroot().find("testsuite")
    assert (suite.get("tests"), suite.get("failures"), suite.get("errors")) == ("5", "1", "2")
    cases = {case.get("name"): case for case in suite.iter("testcase")}
    assert cases["good"].find("failure") is None and cases["strict"].find("failure") is not None
    assert json.loads((tmp_path / "runs" / "good" / "summary.json").read_text())["passed"] is True
    assert (tmp_path / "runs" / "zz_last" / "run.mcap").exists()  # the suite went on to the end


@pytest.mark.parametrize(("args", "said"), [
    (["replay", "missing.mcap", "--check-firmware"], "missing.mcap: no such file"),
    (["inspect", "{garbage}"], "not an MCAP file"),
    (["inspect", "{tmp}"], "is a directory"),
    (["run", "nosuch_scenario"], "no scenario of that name in the library"),
    (["run", "vadali_junkins_100deg", "--bus", "nosuch:chan"], "expected virtual, processes or INTERFACE:CHANNEL"),
    (["run", "vadali_junkins_100deg", "--bus", "kvaser:0", "--duration", "1"], "cannot open bus"),
    (["run", "vadali_junkins_100deg", "--bus", "remote:ws://127.0.0.1:9/", "--duration", "1"], "cannot open bus"),
    (["replay", "{log}"], "no bus given"),
    (["run", "vadali_junkins_100deg", "--out", "{log}"], "is not a directory"),
    (["replay", "{log}", "--bus", "virtual", "--speed", "-1"], "--speed: must be a number from 0.001 to 1e+06"),
    (["replay", "{log}", "--bus", "virtual", "--speed", "1e-300"], "--speed: must be a number from 0.001"),
    (["run", "vadali_junkins_100deg", "--duration", "0"], "--duration: must be a number from 1e-06 to 1e+07"),
    (["run", "vadali_junkins_100deg", "--duration", "1e7"], "more than the run-length limit of 200000"),
    (["export", "{log}", "--format", "csv", "--out", "/nonexistent/dir/x.csv"], "/nonexistent/dir/x.csv"),
    (["export", "{log}", "--out", "{log}"], "is the log being exported"),
    (["export", "{log}", "--format", "asc", "--out", "{tmp}/x.blf"], "--format asc but --out"),
    (["export", "{log}", "--format", "pdf"], "--format: one of asc, blf, csv"),
])
def test_bad_input_exits_2_with_one_line(tmp_path, short_log, monkeypatch, capsys, args, said):
    """In this process, through the CLI's own main(): the exit code and the one line it prints, and no
    log of a run that never flew (a bus that cannot open is tried before anything starts)."""
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"not an mcap file at all")
    args = [a.format(garbage=garbage, log=short_log, tmp=tmp_path) for a in args]
    for key in ("CAN_INTERFACE", "CAN_CHANNEL", "CAN_CONFIG"):
        monkeypatch.delenv(key, raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))  # no ~/.canrc
    monkeypatch.chdir(tmp_path)
    code = main(args)
    err = capsys.readouterr().err
    assert code == 2, (code, err)
    assert said in err and "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert not list(tmp_path.rglob("run.mcap"))


def test_bad_input_from_a_real_process_exits_2(tmp_path):
    run = hil("inspect", tmp_path / "missing.mcap")
    assert run.returncode == 2 and run.stderr.strip() == f"hil: {tmp_path / 'missing.mcap'}: no such file"


def test_replay_and_rig_find_the_bus_in_python_cans_configuration(short_log, tmp_path):
    (tmp_path / ".canrc").write_text("[default]\ninterface = virtual\nchannel = from-canrc\n")
    run = subprocess.run([sys.executable, "-m", "hil", "replay", str(short_log), "--as-fast-as-possible"],
                         capture_output=True, text=True, env={**os.environ, "HOME": str(tmp_path)})
    assert run.returncode == 0, run.stderr
    assert f"replayed {read_run(short_log).frame_count} frames onto virtual:from-canrc" in run.stdout


def test_inspect_reports_both_durations_and_json_whole(short_log):
    run = hil("inspect", short_log, "--json")
    assert run.returncode == 0, run.stderr
    facts = json.loads(run.stdout)
    assert facts["time_base"] == "simulated" and facts["simulated_duration_s"] == pytest.approx(2.9, abs=0.01)
    wall = json.loads((short_log.parent / "summary.json").read_text())["wall_time_s"]
    assert 0 < facts["wall_duration_s"] <= wall  # when the frames were written, while the run ran
    frames = rig_frames(30) + autopilot_frames(30)
    assert len(facts["metadata"]["fmu_sha256"]) == 64 and facts["frames"] == frames
    assert facts["bus_load_percent"] == pytest.approx(bus_load_percent(frames, 3.0, 1_000_000), rel=0.01)
    table = hil("inspect", short_log)
    assert "simulated in" in table.stdout and "/can/frames" in table.stdout


@pytest.mark.parametrize("fmt", ["asc", "blf", "csv", "log", "trc", "db"])
def test_export_through_python_can_writers(short_log, tmp_path, fmt):
    out = tmp_path / f"run.{fmt}"
    run = hil("export", short_log, "--out", out)
    assert run.returncode == 0, run.stderr
    frames = list(can.LogReader(str(out)))
    assert len(frames) == read_run(short_log).frame_count
    if fmt in ("asc", "blf"):
        assert {f.channel for f in frames} == {0}  # channel 1 in the file, python-can counts from 0


@pytest.mark.slow
def test_ctrl_c_exits_130_and_leaves_a_finished_log(tmp_path, fmu_path):
    run = subprocess.Popen([sys.executable, "-m", "hil", "run", "vadali_junkins_100deg", "--pacing", "realtime",
                            "--duration", "30", "--out", str(tmp_path)], stdout=subprocess.DEVNULL,
                           stderr=subprocess.PIPE, text=True, start_new_session=True, preexec_fn=interruptible)
    log_file = tmp_path / "run.partial.mcap"
    assert wait_until(lambda: frames_so_far(log_file) > 200, 60)  # interrupt a run that is going
    os.killpg(run.pid, signal.SIGINT)  # as a terminal does: the whole process group
    _, err = run.communicate(timeout=30)
    assert run.returncode == 130 and "interrupted" in err and "Traceback" not in err, err
    log = read_run(log_file)  # an unfinished run's log, beside whatever an earlier run left
    assert log.complete and log.frame_count > 100
    cycle = rig_frames(1) + autopilot_frames(1)  # the frames of one cycle, from the ICD
    assert log.topic_counts["/plant/state"] >= log.frame_count // cycle  # truth each cycle, to its last


@pytest.mark.parametrize(("signum", "code", "said"), [(signal.SIGINT, 130, "hil: interrupted"),
                                                      (signal.SIGTERM, 143, "hil: terminated")])
def test_the_autopilot_stopped_by_a_signal_exits_as_documented(signum, code, said):
    node = subprocess.Popen([sys.executable, "-m", "hil", "autopilot", "rest_to_rest", "--bus", "virtual"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=interruptible)
    assert node.stdout.readline().strip() == "autopilot node ready"
    node.send_signal(signum)
    _, err = node.communicate(timeout=30)
    assert node.returncode == code and err.strip() == said, err


def test_a_suite_of_only_bad_files_ran_nothing_and_exits_2(tmp_path, capsys):
    (tmp_path / "a.toml").write_text('duration = "x"\n')
    (tmp_path / "b.toml").write_bytes(bytes(range(256)))
    assert main(["suite", str(tmp_path), "--out", str(tmp_path / "runs")]) == 2
    assert "ERROR a:" in capsys.readouterr().out


def test_the_campaign_table_keeps_every_number_whole_at_80_columns(capsys, monkeypatch):
    from hil.cli.campaign import print_campaign_summary

    monkeypatch.setenv("COLUMNS", "80")
    spread = {"p50": 4.99761234e-07, "p90": 5.12345678e-07, "p99": 6.35e-07, "max": 1.23456789e-05, "missing": 0}
    summary = {"campaign": "c", "status": "pass", "passed_cases": 20, "failed_cases": 0, "error_cases": 0,
               "finished": 20, "success_rate": 1.0, "success_rate_95": [0.8389, 1.0], "failures": [],
               "percentiles": {"terminal_attitude_error_rad": spread, "terminal_rate_error_rad_s": spread,
                               "max_wheel_speed_rad_s": spread}}
    print_campaign_summary(summary)
    out = capsys.readouterr().out
    assert max(len(line) for line in out.splitlines()) <= 80
    for shown in ("4.998e-07", "5.123e-07", "6.35e-07", "1.235e-05"):
        assert shown in out, out
    assert "…" not in out


def test_progress_off_a_terminal_is_plain_lines_for_long_work_and_quiet_for_short(monkeypatch, capsys):
    from hil.cli import progress

    clock = [0.0]
    monkeypatch.setattr(progress.time, "monotonic", lambda: clock[0])
    with progress.PlainProgress(sys.stderr, every_s=10.0) as bar:
        quick = bar.add_task("quick", total=5)
        bar.update(quick, completed=5)  # done within the interval: nothing to say
        long = bar.add_task("campaign", total=100)
        for done in range(1, 101):
            clock[0] += 0.5
            bar.update(long, completed=done)
    lines = capsys.readouterr().err.splitlines()
    assert lines[0] == "campaign: 20 of 100 (20 %), 10 s" and lines[-1] == "campaign: 100 of 100 (100 %), 50 s"
    assert len(lines) == 5 and not any(line.startswith("quick") for line in lines)


def test_usage_errors_name_the_command_once():
    from tests.support.cli import cli

    assert cli()[2].strip() == "hil: the following arguments are required: command (see hil --help)"
    err = cli("run", "rest_to_rest", "--duration", "x")[2].strip()
    assert err == "hil run: argument --duration: must be a number from 1e-06 to 1e+07, got 'x' (see hil run --help)"


@pytest.mark.parametrize("limit", ["-1", "0", "many"])
def test_a_run_length_limit_that_is_not_a_positive_count_is_refused_by_name(monkeypatch, limit):
    from tests.support.cli import cli

    monkeypatch.setenv("HIL_MAX_CYCLES", limit)
    code, _, err = cli("run", "rest_to_rest", "--duration", "1", "--out", "unused")
    assert code == 2 and err.strip() == (f"hil: HIL_MAX_CYCLES={limit!r}: must be a whole number of cycles, at "
                                         "least 1 (unset: 200000)")


def test_fmu_build_says_when_it_found_the_fmu_in_the_cache(fmu_path):
    from tests.support.cli import cli

    code, out, err = cli("fmu", "build")
    assert code == 0 and out.strip() == str(fmu_path)
    assert "found in the cache" in err and "building" not in err


def test_ctrl_c_of_a_run_into_a_fresh_directory_does_not_speak_of_earlier_results(tmp_path, monkeypatch, fmu_path):
    import hil.running.runner
    from tests.support.cli import cli

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(hil.running.runner, "run_scenario", interrupted)
    code, _, err = cli("run", "rest_to_rest", "--out", tmp_path / "fresh")
    assert code == 130 and err.strip() == f"hil: interrupted; nothing was recorded; {tmp_path / 'fresh'} held no " \
                                          "earlier results"


def test_ctrl_c_of_a_suite_says_what_it_kept(tmp_path, monkeypatch, fmu_path):
    import hil.running.suite
    from tests.support.cli import cli

    flown = []
    real = hil.running.suite.run_scenario

    def second_interrupted(*args, **kwargs):
        flown.append(1)
        if len(flown) == 2:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(hil.running.suite, "run_scenario", second_interrupted)
    files = []
    for name in ("first", "second"):
        files.append(tmp_path / f"{name}.toml")
        files[-1].write_text(SHORT_SLEW.format(duration=1.0))
    code, _, err = cli("suite", *files, "--out", tmp_path / "runs")
    assert code == 130 and err.strip() == (f"hil: interrupted; 1 finished run kept in {tmp_path / 'runs'} (first); "
                                           "second recorded nothing; no JUnit report was written")
    assert (tmp_path / "runs" / "first" / "summary.json").exists()


def test_overlay_plots_name_both_runs_and_a_campaign_plot_its_campaign(tmp_path, monkeypatch):
    import hil.campaign.exploration as exploration
    import hil.reporting.plots

    titles = []
    monkeypatch.setattr(hil.reporting.plots, "save", lambda fig, path: titles.append(fig.axes[0].get_title()) or path)
    record = {"time": 0.0, "gamma": [0.1, 0.2, 0.3], "omega": [0.0] * 3, "tau": [0.0] * 3, "Omega": [0.0] * 3}
    hil.reporting.plots.write_overlay_plots([("A", "runs/paper", [record]), ("B", "runs/again", [record])], tmp_path)
    assert titles and all("A (solid): runs/paper" in t and "B (dashed): runs/again" in t for t in titles), titles
    (tmp_path / "campaign.json").write_text(json.dumps({"campaign": "smoke"}))
    assert exploration.campaign_name(tmp_path) == "smoke"  # the plot's title, not the folder's name
    assert exploration.campaign_name(tmp_path / "elsewhere") == "elsewhere"
