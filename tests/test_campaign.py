"""Campaigns through the whole bench on real Dask clusters: a LocalCluster, and a `dask scheduler` with two
`dask worker` processes on 127.0.0.1; the rows are the same on both. Every dispersion is read back from
what the FMU and the firmware used; a killed worker or a killed campaign loses no case and repeats none;
a rerun reproduces its row."""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from mcap.reader import make_reader

from hil.campaign.loading import load_campaign
from hil.campaign.results import JOURNAL, read_journal, read_table
from hil.campaign.runner import differences, run_campaign
from hil.campaign.statistics import wilson
from hil.summary import MACHINE, base
from tests.support.bench import hil
from tests.support.processes import wait_until

pytestmark = pytest.mark.slow
SMOKE_RUNS = load_campaign("smoke")[0].runs
DASK = str(Path(sys.executable).parent / "dask")


def flight(row: dict) -> dict:
    """A row without what measures the machine (wall time, latencies) or names where its log went, and
    without its nulls (the table has a null where the journal has no key)."""
    return {k: v for k, v in row.items()
            if v is not None and k != "log" and base(k) not in MACHINE}


def unlike(rows: list[dict], others: list[dict]) -> list[tuple[int, list[str]]]:
    """The cases two campaigns' tables fly differently, judged as `campaign rerun` judges a case: a
    criterion on the machine's timing (a step a loaded machine stalled) judges the machine, not the flight."""
    assert [r["case"] for r in rows] == [r["case"] for r in others]
    return [(a["case"], found) for a, b in zip(rows, others) if (found := differences(a, b))]


@pytest.fixture(scope="module")
def local(tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess]:
    out = tmp_path_factory.mktemp("campaign") / "local"
    return out, hil("campaign", "smoke", "--out", out, "--workers", "2", timeout=600)


@contextlib.contextmanager
def dask_cluster(folder: Path, workers: int) -> Iterator[tuple[str, list[subprocess.Popen]]]:
    """A real `dask scheduler` and `dask worker` processes on 127.0.0.1, each in its own process group."""
    file = folder / "scheduler.json"
    started = [subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                 "--scheduler-file", str(file)], start_new_session=True,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        assert wait_until(file.is_file, 60)
        address = json.loads(file.read_text())["address"]
        for n in range(workers):
            started.append(subprocess.Popen([DASK, "worker", "--scheduler-file", str(file), "--nworkers", "1",
                                             "--nthreads", "1", "--no-dashboard", "--name", f"w{n}"],
                                            start_new_session=True, stdout=subprocess.DEVNULL,
                                            stderr=subprocess.DEVNULL))
        from distributed import Client

        with Client(address, timeout=30) as client:
            client.wait_for_workers(workers, timeout=60)
        yield address, started[1:]
    finally:
        for process in started:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(process.pid, signal.SIGKILL)
            process.wait()


def wait_for_rows(out: Path, count: int, process: subprocess.Popen, timeout: float = 300) -> None:
    deadline = time.monotonic() + timeout
    while len(read_journal(out / JOURNAL)) < count:
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline
        time.sleep(0.05)


def test_the_local_cluster_runs_every_case_once_with_a_verdict_and_pictures(local):
    out, run = local
    assert run.returncode in (0, 1), run.stderr
    assert "Dask dashboard: http://" in run.stderr
    rows = read_table(out)
    assert [row["case"] for row in rows] == list(range(SMOKE_RUNS))
    assert [flight(r) for r in rows] == [flight(r) for _, r in sorted(read_journal(out / JOURNAL))]  # the journal
    assert {"seed", "status", "reason", "initial.omega[1]", "initial.quaternion[4]", "spacecraft.I0[2,3]",
            "sensors.gyro_noise_density", "faults.command_delay_cycles", "terminal_attitude_error_rad",
            "arrival_time_s", "replans"} <= set(rows[0])
    assert all(row["status"] in ("pass", "fail") for row in rows)
    summary = json.loads((out / "campaign.json").read_text())
    passed = sum(row["status"] == "pass" for row in rows)
    assert (summary["finished"], summary["passed_cases"]) == (SMOKE_RUNS, passed)
    assert summary["success_rate_95"] == pytest.approx(list(wilson(passed, SMOKE_RUNS)))
    assert summary["criteria"] == {"min_success_rate": 0.5, "percentiles": [], "requirements": {}}  # judged on these
    errors = [row["terminal_attitude_error_rad"] for row in rows]
    assert summary["percentiles"]["terminal_attitude_error_rad"]["p90"] == pytest.approx(np.percentile(errors, 90))
    assert summary["percentiles"]["terminal_attitude_error_rad"]["max"] == max(errors)
    assert run.returncode == (0 if summary["passed"] else 1)
    for row in rows:  # retain = "failures": a log for each case that did not pass, and only for those
        assert ("log" in row) == (row["status"] != "pass")
        if "log" in row:
            assert (out / row["log"]).read_bytes()[:8] == b"\x89MCAP0\r\n"
    for picture in ("histograms.png", "dispersions.png"):
        assert (out / picture).read_bytes()[:4] == b"\x89PNG"


def test_a_dask_scheduler_and_two_workers_give_the_local_clusters_rows(local, tmp_path):
    out, first = local
    with dask_cluster(tmp_path, 2) as (address, _):
        run = hil("campaign", "smoke", "--out", tmp_path / "remote", "--scheduler", address, timeout=600)
    assert run.returncode in (0, 1) and first.returncode in (0, 1), run.stderr
    assert unlike(read_table(tmp_path / "remote"), read_table(out)) == []


def test_rerun_reproduces_a_cases_row_exactly(local, tmp_path):
    out, _ = local
    rows = read_table(out)
    k = next((row["case"] for row in rows if row["status"] != "pass"), 3)
    run = hil("campaign", "rerun", out, k, "--out", tmp_path / "again")
    summary = json.loads((tmp_path / "again" / "summary.json").read_text())
    assert run.returncode == (0 if summary["passed"] else 1), run.stderr
    assert f"case {k} reproduces the campaign's row" in run.stdout
    for key in ("terminal_attitude_error_rad", "terminal_rate_error_rad_s", "max_wheel_torque_nm", "frames_sent",
                "frames_logged", "arrival_time_s"):
        assert summary[key] == rows[k][key]
    assert (tmp_path / "again" / "run.mcap").is_file() and (tmp_path / "again" / "fig_d1_gamma.png").is_file()
    assert differences(rows[k], {**rows[k], "terminal_attitude_error_rad": 1.0}) == ["terminal_attitude_error_rad"]


def test_a_case_the_campaign_failed_on_the_machines_timing_reproduces_and_the_rerun_says_so(local, tmp_path):
    """A loaded machine stalled one control step of a case past its budget (the envelope's cases 497 and
    866 once, 87 and 79 ms of thread CPU time): the campaign's verdict failed it on timing alone. Its rerun
    reproduces the flight, and says the campaign's failure was the machine's, not a difference."""
    out, _ = local
    copy = tmp_path / "stalled"
    shutil.copytree(out, copy)
    rows = [json.loads(line) for line in (copy / JOURNAL).read_text().splitlines()]
    k = next(row["case"] for row in rows if row["status"] == "pass")
    stall = "firmware_step_ms max = 86.87 (thread CPU time), wanted <= 20"
    for row in rows:
        if row["case"] == k:
            row.update({"passed": False, "status": "fail", "failures": [stall], "reason": stall,
                        "firmware_step_ms[3]": 86.866})
    (copy / JOURNAL).write_text("".join(json.dumps(row) + "\n" for row in rows))
    run = hil("campaign", "rerun", copy, k, "--out", tmp_path / "again")
    assert run.returncode == 0, run.stderr
    assert f"case {k} reproduces the campaign's row" in run.stdout
    assert f"the campaign failed case {k} on the machine's timing, which this run did not: {stall}" in run.stdout
    flown = next(row for row in rows if row["case"] == k)
    assert differences(flown, {**flown, "failures": [], "passed": True, "status": "pass", "reason": ""}) == []
    assert differences(flown, {**flown, "failures": [stall, "replans = 1, wanted <= 0"]}) == ["failures"]


def test_a_worker_killed_mid_campaign_has_its_case_run_again_elsewhere(tmp_path):
    out = tmp_path / "killed-worker"
    with dask_cluster(tmp_path, 2) as (address, workers):
        campaign = subprocess.Popen([sys.executable, "-m", "hil", "campaign", "smoke", "--out", str(out),
                                     "--scheduler", address], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                    text=True)
        wait_for_rows(out, 3, campaign)
        os.killpg(workers[0].pid, signal.SIGKILL)  # the worker and its nanny, in the middle of a case
        _, err = campaign.communicate(timeout=600)
    assert campaign.returncode in (0, 1), err
    cases = [k for k, _ in read_journal(out / JOURNAL)]
    assert sorted(cases) == list(range(SMOKE_RUNS))  # every case exactly once
    assert [row["case"] for row in read_table(out)] == list(range(SMOKE_RUNS))
    assert all(row["status"] != "error" for row in read_table(out))


def test_resume_after_a_killed_campaign_completes_the_table_without_duplicates(local, tmp_path):
    out = tmp_path / "resumed"
    command = [sys.executable, "-m", "hil", "campaign", "smoke", "--out", str(out), "--workers", "2"]
    campaign = subprocess.Popen(command, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    wait_for_rows(out, 4, campaign)
    os.killpg(campaign.pid, signal.SIGKILL)  # the campaign and its cluster, without a chance to tidy up
    campaign.wait()
    before = dict(read_journal(out / JOURNAL))
    again = hil("campaign", "smoke", "--out", out, "--workers", "2")
    assert again.returncode == 2 and "--resume completes it" in again.stderr  # finished cases are not thrown away
    resumed = hil("campaign", "smoke", "--out", out, "--workers", "2", "--resume", timeout=600)
    assert resumed.returncode in (0, 1), resumed.stderr
    rows = read_table(out)
    assert [row["case"] for row in rows] == list(range(SMOKE_RUNS))
    assert len(read_journal(out / JOURNAL)) == SMOKE_RUNS
    assert all(flight(rows[k]) == flight(row) for k, row in before.items())  # kept, not run again
    assert unlike(rows, read_table(local[0])) == []  # as if never interrupted


APPLIED = """
description = "every kind of dispersion, each read back from the plant and the firmware"
base = "vadali_junkins_100deg"
runs = 4
seed = 7
retain = "all"
[set]
duration = 2.0
"autopilot.I0" = [[87.212, -0.2237, -0.2237], [-0.2237, 86.067, -0.2237], [-0.2237, -0.2237, 114.562]]
[[dispersion]]
field = "motor.k_m"
normal = { sigma = 0.002, truncate = 3 }
[[dispersion]]
field = "sensors.st_noise"
uniform = [1.0, 10.0]
[[dispersion]]
field = "faults.command_delay_cycles"
choice = [0, 1, 2]
[[dispersion]]
field = "initial.omega"
direction = { magnitude = { uniform = [0.0, 0.3], of = "wheel_storage" } }
[[dispersion]]
field = "initial.quaternion"
rotation = {}
[[dispersion]]
field = "spacecraft.I0"
inertia = { moments_percent = 10, axes_deg = 5 }
[[dispersion]]
field = "autopilot.I0"
inertia = { moments_percent = 5 }
[[dispersion]]
field = "autopilot.inertia_scale"
uniform = [0.95, 1.05]
"""


def test_every_dispersion_is_what_the_plant_and_the_firmware_used(tmp_path):
    path = tmp_path / "applied.toml"
    path.write_text(APPLIED)
    result = run_campaign(path, tmp_path / "out", workers=2)
    for row in result.rows:
        with (tmp_path / "out" / row["log"]).open("rb") as file:
            reader = make_reader(file)
            meta = {m.name: m.metadata for m in reader.iter_metadata()}
            flown = json.loads(next(a.data for a in reader.iter_attachments() if a.name == "scenario.json"))
        plant, firmware = meta["plant"], meta["firmware"]
        assert float(meta["run"]["seed"]) == row["seed"]
        assert float(plant["k_m"]) == row["motor.k_m"] and float(plant["st_noise"]) == row["sensors.st_noise"]
        assert flown["faults"]["command_delay_cycles"] == row["faults.command_delay_cycles"]
        for i in (1, 2, 3):
            assert float(plant[f"omega_init[{i}]"]) == row[f"initial.omega[{i}]"]
            for j in (1, 2, 3):
                assert float(plant[f"I0[{i},{j}]"]) == row[f"spacecraft.I0[{i},{j}]"]
                believed = row[f"autopilot.I0[{i},{j}]"] * row["autopilot.inertia_scale"]
                assert float(firmware[f"I0[{i},{j}]"]) == pytest.approx(believed, rel=1e-15)
        drawn = [row[f"initial.quaternion[{i}]"] for i in (1, 2, 3, 4)]
        held = [float(plant[n]) for n in ("beta0_init", "beta_init[1]", "beta_init[2]", "beta_init[3]")]
        assert held == pytest.approx(drawn, rel=0, abs=1e-15)
    assert len({row["spacecraft.I0[1,1]"] for row in result.rows}) == len(result.rows)  # drawn, not the base
    case = result.rows[1]  # a case's kept log and its rerun, side by side: frame for frame the same
    rerun = hil("campaign", "rerun", tmp_path / "out", case["case"], "--out", tmp_path / "rerun")
    assert rerun.returncode in (0, 1), rerun.stderr
    compared = hil("compare", tmp_path / "out" / case["log"], tmp_path / "rerun", timeout=120)
    assert compared.returncode == 0 and "frames: the same" in compared.stdout, compared.stdout + compared.stderr


def test_a_case_that_errors_is_a_row_with_its_reason_and_the_campaign_goes_on(tmp_path):
    text = 'base = "vadali_junkins_100deg"\nruns = 6\nseed = {seed}\nretain = "none"\n[set]\nduration = 1.0\n' \
           '[[dispersion]]\nfield = "motor.k_m"\nchoice = [0.04, -1.0]\n'
    path = tmp_path / "erring.toml"
    for seed in range(100):  # a seed whose case 0 can run (the file is refused if case 0 cannot)
        path.write_text(text.format(seed=seed))
        with contextlib.suppress(Exception):
            load_campaign(path)
            break
    result = run_campaign(path, tmp_path / "out", workers=1)
    errors = [row for row in result.rows if row["status"] == "error"]
    assert len(result.rows) == 6 and errors and len(errors) < 6
    assert all("motor.k_m must be > 0" in row["reason"] and row["motor.k_m"] == -1.0 for row in errors)
    assert result.summary["error_cases"] == len(errors) and not result.summary["passed"]
    assert all(math.isfinite(row["terminal_attitude_error_rad"]) for row in result.rows if row["status"] != "error")


def test_ctrl_c_stops_a_campaign_in_one_line_with_its_workers(tmp_path):
    """SIGINT to the whole process group, as a terminal sends it: the workers ignore it, the campaign
    stops them and says in one line where its finished cases are and how to fly the rest."""
    from tests.support.processes import alive, command_line, descendants, interruptible

    out = tmp_path / "out"
    run = subprocess.Popen([sys.executable, "-m", "hil", "campaign", "smoke", "--out", str(out), "--workers", "2"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                           preexec_fn=interruptible)
    wait_for_rows(out, 1, run)
    processes = {p: command_line(p) for p in descendants(run.pid)}
    workers = [p for p, line in processes.items() if "resource_tracker" not in line]
    os.killpg(run.pid, signal.SIGINT)
    stdout, err = run.communicate(timeout=120)
    assert run.returncode == 130, err
    progress = r"smoke \(\d+ not passed so far\): \d+ of 16 "
    lines = [line for line in err.strip().splitlines()  # the dashboard's address, and progress off a terminal
             if not line.startswith("Dask dashboard: ") and not re.match(progress, line)]
    assert len(lines) == 1 and "Traceback" not in err and "KeyboardInterrupt" not in err, err
    finished = len(read_journal(out / JOURNAL))
    assert lines[0] == (f"hil: interrupted; the {finished} finished cases are in {out / JOURNAL}; "
                        f"`hil campaign smoke --out {out} --resume` flies the rest")
    assert not [p for p in workers if alive(p)]  # stopped by the campaign before it exits
    # multiprocessing's resource tracker ends on its own once the campaign's end of its pipe has closed
    assert wait_until(lambda: not any(alive(p) for p in processes), timeout=10)


_RELEASE = threading.Event()


def _held() -> bool:
    return _RELEASE.wait(60)


def test_a_ctrl_c_handled_inside_a_collector_callback_still_stops_the_wait():
    """Python handles a signal wherever the main thread is; a KeyboardInterrupt raised inside a garbage
    collector callback (Dask's scheduler installs one) is printed as "Exception ignored" and lost, and
    a campaign flew to its end after Ctrl-C. The wait raises it between cases, a case still running."""
    import gc

    from distributed import Client

    from hil.campaign.cluster import finished

    before = signal.getsignal(signal.SIGINT)  # Python's default, or ignored where the runner was started so
    sent = []

    def interrupt_in_the_collector(phase: str, info: dict) -> None:
        if not sent:
            sent.append(phase)
            signal.raise_signal(signal.SIGINT)

    with Client(processes=False, n_workers=1, threads_per_worker=2, dashboard_address=None) as dask:
        quick, slow = dask.submit(lambda: 1, pure=False), dask.submit(_held, pure=False)
        done = finished([quick, slow])
        try:
            assert next(done) is quick
            gc.callbacks.append(interrupt_in_the_collector)
            try:
                gc.collect()
            finally:
                gc.callbacks.remove(interrupt_in_the_collector)
            with pytest.raises(KeyboardInterrupt):
                next(done)
            assert sent and not slow.done()
        finally:
            done.close()
            _RELEASE.set()
    assert signal.getsignal(signal.SIGINT) is before  # the wait put back what it found


def test_worst_lists_the_largest_cases_with_their_rerun_commands(local):
    out = local[0]
    result = hil("campaign", "worst", out, "terminal_attitude_error_rad", "-n", "3")
    assert result.returncode == 0, result.stderr
    rows = sorted(read_table(out), key=lambda r: -r["terminal_attitude_error_rad"])[:3]
    commands = [line for line in result.stdout.splitlines() if line.startswith("hil campaign rerun")]
    assert commands == [f"hil campaign rerun {out} {row['case']}" for row in rows]
    assert "(rad)" in result.stdout


def test_plot_draws_any_two_columns_with_units_and_refuses_a_bad_key(local, tmp_path):
    out = local[0]
    png = tmp_path / "scatter.png"
    result = hil("campaign", "plot", out, "initial.omega[1]", "terminal_rate_error_rad_s", "--color", "seed",
                 "--out", png)
    assert result.returncode == 0, result.stderr
    assert png.stat().st_size > 10_000
    bad = hil("campaign", "plot", out, "initial.omega[9]", "terminal_rate_error_rad_s")
    assert bad.returncode == 2 and "not a numeric column of the campaign's table (did you mean " in bad.stderr
    assert "initial.omega[1]" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
    assert len(bad.stderr) < 300  # the closest names, not every column
    assert hil("campaign", "worst", tmp_path, "terminal_rate_error_rad_s").returncode == 2  # no campaign there


def test_the_notebook_example_in_the_docs_runs_on_the_smoke_campaign(local):
    """docs/campaigns.md's pandas example, as written, on a finished smoke campaign (the `analysis` extra)."""
    import io
    from contextlib import redirect_stdout

    text = (Path(__file__).parent.parent / "docs" / "campaigns.md").read_text()
    example = text.split("### In a notebook", 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    printed = io.StringIO()
    with redirect_stdout(printed):
        exec(example.replace("runs/smoke/results.parquet", str(local[0] / "results.parquet")), {})
    assert "terminal_attitude_error_rad" in printed.getvalue() and "(rad)" in printed.getvalue()


def test_the_campaign_and_worst_tables_read_back_at_80_columns(local, monkeypatch):
    """The campaign's verdict table and `worst`, piped at 80 columns: every number whole and the value it
    stands for (campaign.json, results.parquet); fewer cases than asked are said as such."""
    from hil.cli.campaign import print_campaign_summary
    from hil.summary import label
    from tests.support.cli import cli, row, shows, widest

    out = local[0]
    monkeypatch.setenv("COLUMNS", "80")
    summary = json.loads((out / "campaign.json").read_text())
    code, printed, _ = cli("campaign", "worst", out, "terminal_attitude_error_rad", "-n", "3")
    assert code == 0
    table = [line for line in printed.splitlines() if not line.startswith("hil campaign rerun")]
    assert widest("\n".join(table)) <= 80 and "…" not in printed
    rows = sorted(read_table(out), key=lambda r: -r["terminal_attitude_error_rad"])
    for r in rows[:3]:
        cells = row(printed, str(r["case"]), ["terminal_attitude_error_rad", "status"])
        assert shows(cells["terminal_attitude_error_rad"], r["terminal_attitude_error_rad"], 6), cells
    code, printed, _ = cli("campaign", "worst", out, "terminal_attitude_error_rad", "-n", "1000")
    words = " ".join(printed.split())  # the title wraps between words
    assert f"all {len(rows)} cases with a terminal_attitude_error_rad" in words and "1000" not in words
    with contextlib.redirect_stdout(io.StringIO()) as shown:
        print_campaign_summary(summary)
    printed = shown.getvalue()
    assert widest(printed) <= 80 and "…" not in printed and "None" not in printed
    for key, spread in summary["percentiles"].items():
        cells = row(printed, label(key), ["p50", "p90", "p99", "max", "missing"])
        assert all(shows(cells[c], spread[c], 4) for c in ("p50", "p90", "p99", "max", "missing")), (key, cells)


def test_the_safe_judging_script_in_the_docs_runs_on_the_smoke_campaign(local):
    """docs/campaigns.md's script that judges beyond_envelope case by case, as written, on a finished smoke
    campaign: every case storable, every case at the target."""
    text = (Path(__file__).parent.parent / "docs" / "campaigns.md").read_text()
    script = text.split("### `beyond_envelope`", 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        exec(script.replace('out = "runs/beyond"', f"out = {str(local[0])!r}"), {})
    assert printed.getvalue().splitlines() == ["storable: at the target: 16"]


def test_the_latency_table_script_in_the_docs_runs_on_the_smoke_campaign(local, tmp_path):
    """docs/campaigns.md's script that tabulates good_sensors beside good_sensors_latency and its untagged
    twin, as written, on a finished smoke campaign standing in for all three (its ideal sensors given the
    estimator's columns a campaign with a filter has): a row each, the band, the cases the gate refused
    fixes in."""
    table = pq.read_table(local[0] / "results.parquet").to_pandas()
    table["estimation_error_rad[2]"], table["nees_mean"] = 1e-5, 3.0
    for name in ("good_sensors", "good_sensors_latency", "good_sensors_latency_untagged"):
        (tmp_path / name).mkdir()
        table.to_parquet(tmp_path / name / "results.parquet")
    text = (Path(__file__).parent.parent / "docs" / "campaigns.md").read_text()
    script = text.split("### `good_sensors_latency`", 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        exec(script.replace('f"runs/{name}/', f'f"{tmp_path}/{{name}}/'), {})
    lines = printed.getvalue().splitlines()
    assert [line.split(" | ")[1] for line in lines[:3]] == [str(SMOKE_RUNS)] * 3  # every smoke case passes
    assert all(line.split(" | ")[4:6] == ["1e-05", "3"] for line in lines[:3])
    assert lines[3] == "the mean NEES's 95 % band for 100 cases of 3 degrees of freedom: 2.539 to 3.499"
    assert lines[4:] == ["cases refused by the gate, no latency: []", "cases refused by the gate, late: []"]
