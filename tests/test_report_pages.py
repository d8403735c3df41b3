"""The HTML test report, opened in a real headless browser (Chromium, driven by Playwright): each kind of
page (a run, a suite, a campaign) loads from its file with no request outside it, no console error and
every picture decoded, and its text says the verdict and every requirement's id and numbers as
summary.json holds them (read back from the page's cells and parsed, not found as strings). A run that
did not finish, or whose log is damaged, says so at the top."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest

from hil.pages import NOT_MEASURED, REPORT
from hil.summary import KEYS, Shape
from tests.support.browser import open_report
from tests.support.cli import cli

SCENARIO = """description = "A 5 deg rest-to-rest slew in 20 s, judged by numbered requirements"
duration = 25.0

[initial]
axis = [0.0, 1.0, 0.0]
angle_deg = 5.0

[manoeuvre]
t_final = 20.0

[[requirement]]
id = "PNT-010"
text = "at the target within 1e-4 rad from 21 s to the end"
quantity = "pointing_error"
bound = 1e-4
window = { start = 21.0 }

[[requirement]]
id = "PNT-011"
text = "within 1e-12 rad of the target from 21 s: a bound no run meets"
quantity = "pointing_error"
bound = 1e-12
window = { start = 21.0 }

[[requirement]]
id = "ACT-010"
text = "no wheel torque beyond the drivers' 0.2 N m, ever"
quantity = "wheel_torque"
bound = 0.2

[[requirement]]
id = "PNT-030"
text = "pointing within 1e-4 rad from 50 s: a window this run never reaches"
quantity = "pointing_error"
bound = 1e-4
window = { start = 50.0 }
"""


def close(shown: str, value: float) -> bool:
    """A number as the page shows it (6 significant digits) against the summary's."""
    return math.isclose(float(shown), value, rel_tol=1e-5, abs_tol=1e-300)


@pytest.fixture(scope="module")
def flown(tmp_path_factory) -> Path:
    """One short run through `hil run`, its report written by the command."""
    root = tmp_path_factory.mktemp("report")
    (root / "slew.toml").write_text(SCENARIO)
    code, out, err = cli("run", root / "slew.toml", "--out", root / "run")
    assert code == 1, err  # PNT-011 fails, as it must
    assert (root / "run" / REPORT).exists() and "report.html" in out
    return root / "run"


def test_a_runs_page_loads_whole_and_says_what_summary_json_says(flown, tmp_path):
    summary = json.loads((flown / "summary.json").read_text())
    page = open_report(flown / REPORT, tmp_path / "run.png",
                       rows=("tr[data-requirement]", "#summary ~ table tr[data-key]", "#criteria ~ table tr"))
    assert page.outside == [] and page.console == [] and page.undecoded == []
    assert page.images == len(list(flown.glob("*.png"))) >= 5  # Figs. D1-D3, wheel speeds and voltages at least
    assert page.text.startswith(f"{summary['scenario']} {summary['status'].upper()}")
    for failure in summary["failures"]:
        assert failure in page.text
    shown = {cells[0]: cells for cells in page.cells["tr[data-requirement]"]}
    assert sorted(shown) == sorted(r["id"] for r in summary["requirements"])
    for r in summary["requirements"]:
        _, text, verdict, worst, at, bound, _, _ = shown[r["id"]]
        assert text == r["text"] and verdict == r["verdict"] and close(bound, r["bound"])
        assert close(worst, r["worst"]) if r["worst"] is not None else worst == "—"
        assert close(at, r["at"]) if r["at"] is not None else at == "—"
    assert shown["PNT-011"][2] == "fail" and shown["PNT-030"][2] != "pass"  # no vacuous pass on the page either
    values = {cells[0]: cells[2] for cells in page.cells["#summary ~ table tr[data-key]"]}
    for key, value in summary.items():
        if key not in values:
            continue
        if value is None:
            assert values[key] == NOT_MEASURED
        elif isinstance(value, float):
            assert close(values[key], value), key
        elif isinstance(value, list) and KEYS[key].shape in (Shape.VECTOR, Shape.SPREAD):
            assert all(close(a, b) for a, b in zip(values[key].split(", "), value, strict=True)), key
    assert {"terminal_attitude_error_rad", "max_wheel_torque_nm", "arrival_time_s"} <= set(values)
    for heading in ("Requirements", "Plots", "Events", "The scenario as flown", "Provenance"):
        assert heading in page.text
    assert "ACQUIRE -> SLEW" in page.text  # the firmware's events, as the log has them
    from hil.running.provenance import source_commit

    assert source_commit() in page.text and "not recorded" not in page.text  # where it came from, all of it


def test_a_runs_page_says_when_the_run_is_partial_or_its_log_damaged(flown, tmp_path):
    partial = tmp_path / "partial"
    partial.mkdir()
    shutil.copy(flown / "run.mcap", partial / "run.partial.mcap")  # as a killed run leaves it: no summary, no verdict
    code, _, err = cli("report", partial)
    assert code == 0, err
    page = open_report(partial / REPORT)
    assert page.console == [] and page.outside == []
    assert page.text.splitlines()[0].endswith("NO VERDICT")
    assert "Incomplete: partial: the run did not finish" in page.text
    assert "Incomplete: summary.json is missing" in page.text
    damaged = tmp_path / "damaged"
    shutil.copytree(flown, damaged)
    data = (damaged / "run.mcap").read_bytes()
    (damaged / "run.mcap").write_bytes(data[: len(data) // 2])  # cut short
    cli("report", damaged)
    assert "Incomplete: damaged: run.mcap is cut short or damaged" in open_report(damaged / REPORT).text


def test_a_directory_with_nothing_to_report_is_refused():
    code, _, err = cli("report", Path(__file__).parent / "support")
    assert code == 2 and "holds no run" in err


def test_a_suites_page_links_each_runs_page(flown, tmp_path):
    (tmp_path / "slew.toml").write_text(SCENARIO)
    (tmp_path / "bad.toml").write_text("duration = 'long'\n")
    code, out, err = cli("suite", tmp_path / "slew.toml", tmp_path / "bad.toml", "--out", tmp_path / "runs")
    assert code == 1, err
    record = json.loads((tmp_path / "runs" / "suite.json").read_text())
    page = open_report(tmp_path / "runs" / REPORT, tmp_path / "suite.png", rows=("tr[data-scenario]",))
    assert page.outside == [] and page.console == [] and page.text.startswith("Suite runs FAIL")
    rows = {cells[0]: cells for cells in page.cells["tr[data-scenario]"]}
    assert {v["name"]: v["verdict"].upper() for v in record["verdicts"]} == {k: c[1] for k, c in rows.items()}
    junit = record["junit"]
    assert f"JUnit: {junit['tests']} test cases, {junit['failures']} failures, {junit['errors']} errors" in page.text
    assert junit["tests"] == 1 + 4 + 1  # the slew, its four requirements, the file that did not load
    run_page = open_report(tmp_path / "runs" / "slew" / REPORT)  # the row's link, written by the suite
    assert run_page.outside == [] and "back to the suite" in run_page.text


CAMPAIGN = """description = "Three short slews, their t_final dispersed"
base = "BASE"
runs = 3
seed = 7
retain = "all"

[[dispersion]]
field = "manoeuvre.t_final"
uniform = [18.0, 22.0]
"""


def test_a_campaigns_page_says_its_rate_percentiles_and_links_its_kept_cases(tmp_path):
    (tmp_path / "slew.toml").write_text(SCENARIO)
    (tmp_path / "three.toml").write_text(CAMPAIGN.replace("BASE", str(tmp_path / "slew.toml")))
    code, out, err = cli("campaign", tmp_path / "three.toml", "--out", tmp_path / "c", "--workers", "1")
    assert code in (0, 1), err
    summary = json.loads((tmp_path / "c" / "campaign.json").read_text())
    page = open_report(tmp_path / "c" / REPORT, tmp_path / "campaign.png",
                       rows=("#percentiles ~ table tr[data-key]", "#requirements ~ table tr[data-requirement]"))
    assert page.outside == [] and page.console == [] and page.undecoded == [] and page.images >= 1
    assert f"{summary['passed_cases']} of {summary['finished']} cases passed" in page.text
    for cells in page.cells["#percentiles ~ table tr[data-key]"]:
        q = summary["percentiles"][cells[0]]
        for shown, value in zip(cells[2:6], (q["p50"], q["p90"], q["p99"], q["max"]), strict=True):
            assert shown == NOT_MEASURED if value is None else close(shown, value)
    rates = {cells[0]: cells for cells in page.cells["#requirements ~ table tr[data-requirement]"]}
    assert sorted(rates) == sorted(summary["requirement_rates"])
    for id_, r in summary["requirement_rates"].items():
        assert int(rates[id_][1]) == r["met"] and int(rates[id_][2]) == r["cases"]
    assert "hil campaign rerun" in page.text
    for k in range(3):
        case_page = open_report(tmp_path / "c" / "cases" / f"{k:05d}" / REPORT)
        assert case_page.outside == [] and "back to the campaign" in case_page.text
        assert "PNT-011" in case_page.text
    from hil.pages import write_pages

    said: list[tuple[int, int]] = []
    pages = write_pages(tmp_path / "c", progress=lambda done, total: said.append((done, total)))
    assert said == [(1, 4), (2, 4), (3, 4), (4, 4)] and len(pages) == 4  # each kept case's page, then the campaign's
