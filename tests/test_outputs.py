"""No command writes over what it reads, and every output is checked before any work: replay's firmware
check, compare, export, suite and campaign rerun leave the input's directory and every other run's
directory as they were, except what they announce they write; a damaged log is named by every reader and
never reported as a pass; a refusal names the path the user gave, never an internal name."""

import shutil
import subprocess
import sys

import pytest

from tests.support.bench import PAPER_FILE
from tests.support.cli import cli, tree_digest


@pytest.fixture(scope="module")
def finished(tmp_path_factory, fmu_path):
    """Two finished runs: the first 3 s of the paper's slew and of rest_to_rest (each fails its terminal
    criteria, as 3 s of a slew should)."""
    root = tmp_path_factory.mktemp("finished")
    for name, scenario in (("paper", PAPER_FILE), ("rest", "rest_to_rest")):
        code, _, err = cli("run", scenario, "--duration", "3", "--out", root / name)
        assert code == 1, err
    return root


@pytest.fixture
def runs(finished, tmp_path):
    """Copies of the finished runs, for a test that may damage them."""
    for name in ("paper", "rest"):
        shutil.copytree(finished / name, tmp_path / name)
    return tmp_path


def cut(log, tmp_path):
    damaged = tmp_path / "cut" / "run.mcap"
    damaged.parent.mkdir()
    data = log.read_bytes()
    damaged.write_bytes(data[: len(data) // 2])
    return damaged


def test_a_firmware_check_into_the_recordings_own_directory_is_refused_and_changes_nothing(runs):
    before = tree_digest(runs)
    code, out, err = cli("replay", runs / "paper" / "run.mcap", "--check-firmware", "--out", runs / "paper")
    assert code == 2 and "holds the results of another run" in err and str(runs / "paper") in err
    assert "PASS" not in out and tree_digest(runs) == before


def test_a_firmware_check_into_another_runs_directory_is_refused_and_changes_nothing(runs):
    before = tree_digest(runs)
    code, _, err = cli("replay", runs / "paper" / "run.mcap", "--check-firmware", "--out", runs / "rest")
    assert code == 2 and "choose another --out" in err and tree_digest(runs) == before


def test_a_firmware_check_into_a_fresh_directory_writes_only_its_log_there(runs):
    before = tree_digest(runs)
    code, out, _ = cli("replay", runs / "paper" / "run.mcap", "--check-firmware", "--out", runs / "check")
    assert code == 0 and "PASS" in out and f"wrote the check's frames to {runs / 'check' / 'run.mcap'}" in out
    after = tree_digest(runs)
    assert {k: v for k, v in after.items() if "/check/" not in k} == before
    assert [k for k in after if "/check/" in k] == [str(runs / "check" / "run.mcap")]
    code, out, _ = cli("replay", runs / "paper" / "run.mcap", "--check-firmware")
    assert code == 0 and "not kept: --out DIR keeps them" in out  # where the check goes, said


def test_a_damaged_log_is_never_a_pass_of_the_firmware_check(runs, tmp_path):
    damaged = cut(runs / "paper" / "run.mcap", tmp_path)
    code, out, err = cli("replay", damaged, "--check-firmware")
    assert code == 2 and "PASS" not in out and "damaged or cut short" in err
    assert "before the damage equal the recording; the rest is not checked" in out
    before = tree_digest(tmp_path)
    code, _, err = cli("replay", damaged, "--check-firmware", "--out", tmp_path / "check")
    assert code == 2 and "nothing was checked or written" in err
    assert tree_digest(tmp_path) == before and not (tmp_path / "check").exists()


@pytest.mark.parametrize("fmt", ["asc", "csv", "db", "blf"])
def test_an_export_of_a_damaged_log_writes_nothing(runs, tmp_path, fmt):
    damaged = cut(runs / "paper" / "run.mcap", tmp_path)
    code, _, err = cli("export", damaged, "--format", fmt)
    assert code == 2 and "nothing was exported" in err and len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in damaged.parent.iterdir()) == ["run.mcap"]


@pytest.mark.parametrize("fmt", ["db", "asc", "csv"])
def test_an_export_into_a_missing_folder_is_one_line_and_no_hang(runs, fmt):
    target = runs / "missing" / f"run.{fmt}"
    done = subprocess.run([sys.executable, "-m", "hil", "export", str(runs / "paper" / "run.mcap"), "--out",
                           str(target)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and done.stderr.strip().splitlines() == [
        f"hil: cannot write the export to {target}: the folder {target.parent} does not exist"], done.stderr
    assert not (runs / "missing").exists()


def test_an_export_writes_only_the_file_it_announces(runs):
    before = tree_digest(runs)
    code, out, _ = cli("export", runs / "paper" / "run.mcap", "--format", "asc")
    target = runs / "paper" / "run.asc"
    assert code == 0 and out.strip().endswith(f"to {target}")
    assert {k: v for k, v in tree_digest(runs).items() if k != str(target)} == before


@pytest.mark.parametrize("where", ["under a file", "a directory"])
def test_a_suite_whose_junit_cannot_be_written_is_refused_before_it_flies(runs, tmp_path, where):
    junit = runs / "paper" / "run.mcap" / "j.xml" if where == "under a file" else runs
    code, out, err = cli("suite", PAPER_FILE, "--out", tmp_path / "suite", "--junit", junit)
    assert code == 2 and f"cannot write the JUnit report (--junit) to {junit}" in err
    assert not (tmp_path / "suite").exists() and out == ""


def test_a_suite_whose_out_cannot_be_made_is_refused_before_it_flies(runs):
    out_dir = runs / "paper" / "summary.json" / "suite"
    code, _, err = cli("suite", PAPER_FILE, "--out", out_dir)
    assert code == 2 and f"cannot write the suite's runs to {out_dir}" in err and ".hil" not in err


def test_a_compare_whose_out_cannot_be_written_is_refused_before_it_compares(runs):
    before = tree_digest(runs)
    code, out, err = cli("compare", runs / "paper", runs / "rest", "--out", runs / "paper" / "summary.json")
    assert code == 2 and "cannot write the overlay plots to" in err and "not a directory" in err
    assert out == "" and tree_digest(runs) == before


def test_a_compare_into_a_runs_directory_is_refused_and_changes_nothing(runs):
    before = tree_digest(runs)
    code, out, err = cli("compare", runs / "paper", runs / "rest", "--out", runs / "paper")
    assert code == 2 and "holds the results of another run" in err and out == ""
    assert tree_digest(runs) == before


def test_compare_names_a_damaged_log_on_either_side(runs, tmp_path):
    damaged = cut(runs / "paper" / "run.mcap", tmp_path)
    flipped = tmp_path / "flipped.mcap"
    data = bytearray((runs / "paper" / "run.mcap").read_bytes())
    data[len(data) // 2] ^= 0x10
    flipped.write_bytes(bytes(data))
    for a, b, side in ((runs / "paper", damaged, "B"), (damaged, runs / "paper", "A"), (runs / "paper", flipped, "B")):
        code, out, err = cli("compare", a, b)
        assert code == 2 and f"hil: {side}: " in err and "damaged or cut short" in err, (a, b, err)
        assert "DIFFER" not in out and "AGREE" not in out


def test_a_rerun_into_another_runs_directory_is_refused(runs, tmp_path):
    """`hil campaign rerun` checks its --out before it reads the campaign's plan: another run's directory
    is refused whatever the campaign."""
    from hil.running.outdir import OutputError, refuse_another_run

    before = tree_digest(runs)
    with pytest.raises(OutputError, match="holds the results of another run"):
        refuse_another_run(runs / "paper", "case 3's rerun", own="smoke-00003")
    refuse_another_run(runs / "paper", "case 3's rerun", own="vadali_junkins_100deg")  # its own earlier run
    refuse_another_run(tmp_path / "fresh", "case 3's rerun", own="smoke-00003")
    assert tree_digest(runs) == before
