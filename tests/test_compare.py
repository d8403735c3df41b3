"""`hil compare A B`: two runs side by side, the first frame where they part, overlay plots, exit codes."""

import pytest

from hil.reviewing.comparison import summary_differences
from tests.support.bench import hil


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The paper's first 3 s twice, and the command-delay scenario's, each a run directory."""
    root = tmp_path_factory.mktemp("compare")
    for name, scenario in (("a", "vadali_junkins_100deg"), ("again", "vadali_junkins_100deg"),
                           ("delayed", "command_delay")):
        done = hil("run", scenario, "--duration", "3", "--out", root / name)
        assert done.returncode in (0, 1), done.stderr
    return root


def test_a_run_and_its_repeat_agree_frame_for_frame(runs, tmp_path):
    result = hil("compare", runs / "a", runs / "again", "--out", tmp_path / "plots", timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "frames: the same" in result.stdout and "AGREE" in result.stdout
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == [
        "compare_d1_gamma.png", "compare_d2_omega.png", "compare_d3_torque.png", "compare_wheel_speeds.png"]


def test_the_first_frame_that_differs_is_named_and_the_exit_is_1(runs):
    result = hil("compare", runs / "a", runs / "delayed", timeout=120)
    assert result.returncode == 1 and "DIFFER" in result.stdout
    assert "the first that differs is number 23" in result.stdout  # the second cycle's gyro: the delay acted
    assert "GYRO_1" in result.stdout and "rate_x=" in result.stdout
    assert " t=0.1" in result.stdout  # the second cycle, as time into the run (not epoch seconds)
    assert "machine" in result.stdout  # the wall time differs, shown and not held against them


def test_a_log_file_is_compared_too(runs):
    result = hil("compare", runs / "a" / "run.mcap", runs / "again" / "run.mcap", timeout=120)
    assert result.returncode == 0 and "AGREE" in result.stdout


def test_a_run_and_its_firmware_check_agree(runs, tmp_path):
    """The firmware check's log (the recorded rig side, the fresh autopilot's answers) beside the run."""
    checked = hil("replay", runs / "a" / "run.mcap", "--check-firmware", "--out", tmp_path / "check", timeout=120)
    assert checked.returncode == 0 and "PASS" in checked.stdout, checked.stdout + checked.stderr
    result = hil("compare", runs / "a", tmp_path / "check" / "run.mcap", timeout=120)
    assert result.returncode == 0 and "frames: the same" in result.stdout and "AGREE" in result.stdout, result.stdout
    against_delay = hil("compare", runs / "delayed", tmp_path / "check" / "run.mcap", timeout=120)
    assert against_delay.returncode == 1 and "the first that differs is number 23" in against_delay.stdout


def test_out_without_the_firmware_check_is_refused(runs, tmp_path):
    result = hil("replay", runs / "a" / "run.mcap", "--out", tmp_path / "check")
    assert result.returncode == 2 and "--out keeps the log of a --check-firmware replay" in result.stderr
    assert not (tmp_path / "check").exists()


@pytest.mark.parametrize("args, said", [
    (["--atol", "terminal_attitude=1e-6"], "is not a summary key compared between runs (valid: "),
    (["--atol", "terminal_attitude_error_rad=big"], "wanted KEY=NUMBER, in the key's unit (rad)"),
    (["--atol", "wall_time_s=1"], "is not a summary key compared between runs"),
    (["--rtol", "-1"], "a tolerance is a number >= 0")])
def test_bad_tolerances_are_refused_in_one_line(runs, args, said):
    result = hil("compare", runs / "a", runs / "again", *args)
    assert result.returncode == 2 and said in result.stderr and len(result.stderr.strip().splitlines()) == 1


def test_a_missing_run_is_refused(runs, tmp_path):
    result = hil("compare", runs / "a", tmp_path / "nothing")
    assert result.returncode == 2 and "no such run directory or log" in result.stderr


def test_tolerances_apply_per_key_and_the_machines_numbers_are_never_compared():
    a = {"terminal_attitude_error_rad": 1.0e-7, "wall_time_s": 3.0, "h_inertial": [1.0, 2.0, 3.0]}
    b = {"terminal_attitude_error_rad": 1.5e-7, "wall_time_s": 9.0, "h_inertial": [1.0, 2.0, 3.5]}
    strict = summary_differences(a, b, {}, 0.0)
    assert [(d.key, d.compared) for d in strict] == [("terminal_attitude_error_rad", True), ("wall_time_s", False),
                                                     ("h_inertial[3]", True)]
    loose = summary_differences(a, b, {"terminal_attitude_error_rad": 1e-7, "h_inertial": 0.5}, 0.0)
    assert [d.key for d in loose if d.compared] == []
    assert [d.key for d in summary_differences(a, b, {}, 0.5) if d.compared] == []  # rtol on |B|
