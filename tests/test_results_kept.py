"""A refused, crashed or interrupted command changes nothing it did not create: a finished run's or
campaign's files stay byte for byte whatever is refused over them (run, rig, suite, campaign, replay,
export); a run's results replace the earlier ones only once it has its verdict; no lock file, staging
directory or empty directory outlives a command."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from hil.cli import main
from hil.log.reader import read_run
from hil.running.outdir import PARTIAL_LOG, STAGING
from tests.support.bench import LIBRARY, hil
from tests.support.processes import frames_so_far, interruptible, wait_until

TINY_CAMPAIGN = ('base = "{base}"\nruns = 2\nseed = 7\nduration_margin_s = 0.0\n[set]\n"manoeuvre.t_final" = 1.0\n'
                 '[[dispersion]]\nfield = "sensors.gyro_noise_density"\nuniform = [0.0, 1e-6]\n')


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under `folder` (hidden ones too) and its bytes; folders as entries of their own."""
    return {str(p.relative_to(folder)): p.read_bytes() if p.is_file() else b"<dir>"
            for p in sorted(folder.rglob("*"))}


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory, fmu_path) -> Path:
    out = tmp_path_factory.mktemp("finished") / "run"
    assert main(["run", "rest_to_rest", "--duration", "1", "--out", str(out)]) == 1  # 1 s of 80: it fails
    return out


@pytest.fixture
def earlier(finished_run, tmp_path) -> tuple[Path, dict[str, bytes]]:
    out = tmp_path / "earlier"
    shutil.copytree(finished_run, out)
    return out, snapshot(out)


def test_a_finished_run_leaves_its_results_and_no_lock_or_staging(finished_run):
    names = {p.name for p in finished_run.iterdir()}
    assert {"run.mcap", "summary.json", "fig_d1_gamma.png"} <= names
    assert not names & {".hil.lock", STAGING, PARTIAL_LOG}, names


@pytest.mark.parametrize("args", [
    ["run", "rest_to_rest", "--bus", "virtaul"],
    ["run", "rest_to_rest", "--bus", "socketcan:vcan-none"],
    ["run", "rest_to_rest", "--bus", "processes", "--pacing", "sometimes"],
    ["run", "{bad}"],
    ["rig", "rest_to_rest", "--bus", "virtaul"],
    ["campaign", "smoke"],  # a run's directory is not a campaign's
    ["suite", "{bad}"],
    ["replay", "{log}", "--bus", "virtaul"],
    ["replay", "{log}", "--bus", "socketcan:vcan-none", "--as-fast-as-possible"],
    ["export", "{log}", "--format", "nosuch"],
    ["export", "{log}", "--out", "{log}"],
    ["export", "{log}", "--format", "asc", "--out", "{dir}/run.blf"],
], ids=lambda a: " ".join(a))
def test_a_refused_command_changes_nothing_in_a_finished_runs_directory(earlier, tmp_path, capsys, args):
    out, before = earlier
    bad = tmp_path / "rest_to_rest.toml"  # named as the run it must not touch
    bad.write_text('duration = "long"\n')
    filled = [a.format(bad=bad, log=out / "run.mcap", dir=out) for a in args]
    where = [] if args[0] in ("replay", "export") else ["--out", str(out.parent if args[0] == "suite" else out)]
    code = main([*filled, *where])
    said = capsys.readouterr()
    assert code == 2, said
    assert len(said.err.strip().splitlines()) == 1 or "ERROR rest_to_rest: " in said.out, said  # a suite's table
    assert snapshot(out) == before


def test_a_refused_run_into_a_new_directory_leaves_no_directory(tmp_path, capsys):
    for args in (["run", "rest_to_rest", "--bus", "virtaul"], ["run", "rest_to_rest", "--bus", "socketcan:vcan-none"],
                 ["campaign", "smoke", "--scheduler", "tcp://127.0.0.1:1"]):
        out = tmp_path / "new" / "deeper"
        assert main([*args, "--out", str(out)]) == 2, capsys.readouterr().err
        assert not (tmp_path / "new").exists(), list((tmp_path / "new").rglob("*"))


def test_a_busy_directory_is_refused_and_left_as_it_was(earlier, capsys):
    import fcntl

    out, before = earlier
    handle = os.open(out, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(handle, fcntl.LOCK_EX)  # another command holds the directory
        assert main(["run", "rest_to_rest", "--duration", "1", "--out", str(out)]) == 2
    finally:
        os.close(handle)
    assert "another command is writing there now" in capsys.readouterr().err
    assert snapshot(out) == before


def test_a_new_run_replaces_every_artefact_of_the_earlier_one(earlier, capsys):
    out, before = earlier
    (out / "timing.png").write_bytes(b"from an earlier real-time run")
    (out / "notes.txt").write_text("the user's own")
    victim = out.parent / "precious.txt"
    victim.write_text("keep me")
    (out / "summary.json").unlink()
    (out / "summary.json").symlink_to(victim)
    assert main(["run", "rest_to_rest", "--duration", "0.5", "--out", str(out)]) == 1
    assert victim.read_text() == "keep me" and not (out / "summary.json").is_symlink()  # replaced, never followed
    assert json.loads((out / "summary.json").read_text())["sim_time_s"] == pytest.approx(0.5)
    assert not (out / "timing.png").exists()  # nothing of the earlier run left to mix with this one
    assert (out / "notes.txt").read_text() == "the user's own"
    assert read_run(out / "run.mcap").complete and (out / "run.mcap").read_bytes() != before["run.mcap"]
    assert not (out / STAGING).exists() and not (out / PARTIAL_LOG).exists()


@pytest.mark.slow
def test_an_interrupted_run_keeps_the_earlier_results_and_its_own_log_beside_them(earlier):
    out, before = earlier
    run = subprocess.Popen([sys.executable, "-m", "hil", "run", "vadali_junkins_100deg", "--pacing", "realtime",
                            "--duration", "30", "--out", str(out)], stdout=subprocess.DEVNULL,
                           stderr=subprocess.PIPE, text=True, start_new_session=True, preexec_fn=interruptible)
    partial = out / PARTIAL_LOG
    assert wait_until(lambda: frames_so_far(partial) > 200, 60)  # a run that is going
    os.killpg(run.pid, signal.SIGINT)
    _, err = run.communicate(timeout=30)
    assert run.returncode == 130 and f"what was recorded is in {partial}" in err, err
    said = [line for line in err.strip().splitlines() if not line.startswith("vadali_junkins_100deg: ")]  # progress
    assert len(said) == 1, err
    assert {k: v for k, v in snapshot(out).items() if k != PARTIAL_LOG} == before
    assert read_run(partial).complete and read_run(partial).frame_count > 100


@pytest.fixture(scope="module")
def finished_campaign(tmp_path_factory, fmu_path) -> tuple[Path, Path]:
    folder = tmp_path_factory.mktemp("campaign")
    spec = folder / "tiny.toml"
    spec.write_text(TINY_CAMPAIGN.format(base=LIBRARY["rest_to_rest"]))
    out = folder / "out"
    run = hil("campaign", spec, "--out", out, "--workers", "1", timeout=600)
    assert run.returncode in (0, 1), run.stderr
    assert (out / "campaign.json").is_file() and (out / "results.parquet").is_file()
    return spec, out


@pytest.mark.slow
@pytest.mark.parametrize("case", ["again without --resume", "--resume with another file", "unreachable scheduler",
                                  "a run into it"])
def test_a_refused_campaign_leaves_a_finished_campaign_as_it_was(finished_campaign, tmp_path, capsys, case):
    spec, finished = finished_campaign
    out = tmp_path / "out"
    shutil.copytree(finished, out)
    before = snapshot(out)
    other = tmp_path / "other.toml"
    other.write_text(spec.read_text().replace("seed = 7", "seed = 8"))
    args = {"again without --resume": ["campaign", str(spec)],
            "--resume with another file": ["campaign", str(other), "--resume"],
            "unreachable scheduler": ["campaign", str(spec), "--resume", "--scheduler", "tcp://127.0.0.1:1"],
            "a run into it": ["run", "rest_to_rest"]}[case]
    code = main([*args, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert snapshot(out) == before
