"""Every table the CLI prints keeps every number whole at 80 columns, piped: each number is read back from
the table and is the value it stands for (in summary.json, the log or the verdicts), a value not
measured shows as "-", never as Python's None; nothing is cut ("…") or wrapped inside a word."""

import json

import pytest

from hil.cli.tables import Column, show
from tests.support.bench import PAPER_FILE
from tests.support.cli import cli, row, shows, widest

WIDTH = 80


@pytest.fixture(autouse=True)
def eighty_columns(monkeypatch):
    monkeypatch.setenv("COLUMNS", str(WIDTH))


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory, fmu_path):
    out = tmp_path_factory.mktemp("tables") / "paper"
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("COLUMNS", str(WIDTH))
        code, printed, err = cli("run", PAPER_FILE, "--duration", "3", "--out", out)
    assert code == 1, err
    return out, printed


PROSE = ("t=", "FAIL", "ERROR", "wrote ", "runs in ", "A: ", "B: ", "  A: 0x", "  B: 0x", "frames: ",
         "/")  # "/": a title beginning with a path, wrapped between words


def assert_whole(text: str) -> None:
    """The tables within the text (its lines but the events, verdict lines and paths) fit, cut nothing."""
    tables = "\n".join(line for line in text.splitlines() if not line.startswith(PROSE))
    assert widest(tables) <= WIDTH and "…" not in text and "None" not in text, text


def test_the_run_table_reads_back_as_the_summary(paper_run):
    out, printed = paper_run
    assert_whole(printed)
    summary = json.loads((out / "summary.json").read_text())
    checked = 0
    for key, value in summary.items():
        if key in ("failures", "rejected_by_reason", "passed", "status", "requirements", "requirement_verdicts") \
                or key.endswith("_p50_p99_max") or key.startswith("firmware_step_") and isinstance(value, list):
            continue  # tables of their own (the requirements' is read back in test_requirements)
        shown = row(printed, key, ["value"])["value"]
        if isinstance(value, list):
            cells = shown.strip("[]").split(", ")
            assert len(cells) == len(value) and all(shows(c, v, 6) for c, v in zip(cells, value)), (key, shown)
        elif isinstance(value, bool) or isinstance(value, str):
            assert shown == str(value), (key, shown)
        else:
            assert shows(shown, value, 6), (key, shown, value)
        checked += 1
    assert checked >= 30 and "-: not measured in this run" in printed


def test_the_timing_table_reads_back_as_the_summary(paper_run):
    out, printed = paper_run
    summary = json.loads((out / "summary.json").read_text())
    for key, label in (("firmware_step_ms", "control step, thread CPU (ms)"),
                       ("firmware_step_wall_ms", "control step, wall (ms)"),
                       ("command_latency_ms_p50_p99_max", "command latency (ms)")):
        cells = row(printed, label, ["p50", "p99", "max"])
        assert all(shows(cells[c], v, 4) for c, v in zip(("p50", "p99", "max"), summary[key])), (label, cells)


def test_the_suite_table_reads_back_as_each_runs_summary(tmp_path, fmu_path):
    short = tmp_path / "a_scenario_with_a_rather_long_name_for_a_table.toml"
    short.write_text(PAPER_FILE.read_text().replace("duration = 100.0", "duration = 2.0"))
    assert "duration = 2.0" in short.read_text()
    bad = tmp_path / "broken.toml"
    bad.write_text('duration = "x"\n')
    code, printed, _ = cli("suite", short, bad, "--out", tmp_path / "runs")
    assert code == 1
    assert_whole(printed)
    assert printed.startswith("angle, rate: the terminal errors") and "2 scenarios: 0 passed" in printed
    headers = ["verdict", "angle", "rate", "torque", "step", "reqs", "wall"]
    summary = json.loads((tmp_path / "runs" / short.stem / "summary.json").read_text())
    flown = row(printed, short.stem, headers)
    assert flown["verdict"] == "FAIL"
    for header, value in (("angle", summary["terminal_attitude_error_rad"]),
                          ("rate", summary["terminal_rate_error_rad_s"]),
                          ("torque", summary["max_wheel_torque_nm"]), ("step", summary["firmware_step_ms"][2])):
        assert shows(flown[header], value, 3), (header, flown, value)
    broken = row(printed, "broken", headers)
    assert broken["verdict"] == "ERROR" and broken["angle"] == broken["torque"] == "-"
    assert flown["reqs"] == "-"  # no numbered requirement in it: none measured (test_requirements has them)


def test_one_scenario_is_one_scenario(tmp_path, fmu_path):
    short = tmp_path / "short.toml"
    short.write_text(PAPER_FILE.read_text().replace("duration = 100.0", "duration = 1.0"))
    _, printed, _ = cli("suite", short, "--out", tmp_path / "runs")
    assert "1 scenario: 0 passed" in printed and "1 scenarios" not in printed


def test_the_compare_tables_read_back_as_the_two_summaries(paper_run, tmp_path, fmu_path):
    out, _ = paper_run
    code, _, err = cli("run", "rest_to_rest", "--duration", "3", "--out", tmp_path / "rest")
    assert code == 1, err
    code, printed, _ = cli("compare", out, tmp_path / "rest")
    assert code == 1 and printed.rstrip().endswith("DIFFER")
    assert_whole(printed)
    a = json.loads((out / "summary.json").read_text())
    b = json.loads((tmp_path / "rest" / "summary.json").read_text())
    for key, unit in (("terminal_attitude_error_rad", "rad"), ("max_wheel_speed_rad_s", "rad/s"),
                      ("arrival_lower_bound_s", "s")):
        cells = row(printed, f"{key} ({unit})", ["A", "B", "B - A"])
        assert shows(cells["A"], a[key], 9) and shows(cells["B"], b[key], 9), (key, cells)
        assert shows(cells["B - A"], b[key] - a[key], 9), (key, cells)
    wall = row(printed, "wall_time_s (s)", ["A", "B", "B - A"])  # the machine's: shown, not compared
    assert shows(wall["A"], a["wall_time_s"], 9)


def test_the_inspect_tables_read_back_as_the_log(paper_run):
    from hil.log.reader import read_run
    from hil.reviewing.inspection import describe

    out, _ = paper_run
    code, printed, _ = cli("inspect", out / "run.mcap")
    assert code == 0
    assert_whole(printed)
    facts = describe(read_run(out / "run.mcap", keep_frames=False))
    for topic, count in facts["topics"].items():
        assert int(row(printed, topic, ["messages"])["messages"]) == count
    assert int(row(printed, "frames", ["value"])["value"]) == facts["frames"]
    assert row(printed, "fmu_sha256", ["value"])["value"] == facts["metadata"]["fmu_sha256"]  # 64 characters, whole


@pytest.mark.parametrize("width", [40, 60, 80, 120])
def test_a_table_too_wide_for_the_terminal_becomes_records_with_every_number_whole(monkeypatch, capsys, width):
    monkeypatch.setenv("COLUMNS", str(width))
    values = [3.52901722e-06, -1.0450692512, 1234567.891, None]
    show("t", ["key", Column("A"), Column("B"), Column("B - A"), Column("other")],
         [("terminal_attitude_error_rad", *values)], digits=9)
    printed = capsys.readouterr().out
    assert widest(printed) <= width and "…" not in printed
    cells = row(printed, "terminal_attitude_error_rad", ["A", "B", "B - A", "other"])
    assert all(shows(cells[h], v, 9) for h, v in zip(("A", "B", "B - A", "other"), values)), cells


def test_a_title_wider_than_its_table_is_wrapped_between_words_a_path_whole():
    """A path in a title (hil inspect's) folded at 80 columns could not be copied; found when a test's
    temporary directory grew by four letters."""
    import io

    from rich.console import Console

    from hil.cli.tables import Column, show

    path = "/tmp/" + "a-long-directory-name/" * 2 + "run.mcap:"
    title = f"{path} 2.903 s simulated in 0.033 s of wall clock, complete"
    out = io.StringIO()
    show(title, [Column("topic", right=False), Column("messages")], [("/can", 66)],
         console=Console(file=out, width=WIDTH))
    lines = out.getvalue().splitlines()
    assert lines[0].startswith(path) and " ".join(lines[:2]) == title and widest(out.getvalue()) <= WIDTH
