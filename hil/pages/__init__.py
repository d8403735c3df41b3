"""The test report a reviewer opens in a browser: report.html beside a run, a suite or a campaign, one
self-contained page (its pictures embedded, no script, nothing fetched), written from what the directory
holds: a run's summary.json read through the summary schema, its log's events, metadata and
attachments, and its plots; a suite's suite.json, linking each run's page; a campaign's campaign.json,
its results, pictures and kept cases. Jinja2 templates (hil/pages/templates), every value escaped."""

from __future__ import annotations

import base64
import functools
import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from hil.campaign.plots import DISPERSIONS, HISTOGRAMS
from hil.campaign.results import SUMMARY as CAMPAIGN_SUMMARY
from hil.campaign.results import read_table
from hil.errors import BadInputError
from hil.reporting.files import (
    ESTIMATION_PLOT,
    PLOTS,
    REPORT_PAGE,
    REQUIREMENTS_PLOT,
    SUMMARY_JSON,
    TIMING_PLOT,
    write_atomically,
)
from hil.running.outdir import CAMPAIGN_MARKS, PARTIAL_LOG, RUN_LOG
from hil.running.suite import SUITE_RECORD, requirements_met
from hil.summary import CAMPAIGN, ESTIMATOR, KEYS, TIMING, Shape

REPORT = REPORT_PAGE
CAMPAIGN_PLOTS = (HISTOGRAMS, DISPERSIONS)
CAPTIONS = dict(zip((*PLOTS, TIMING_PLOT, ESTIMATION_PLOT, REQUIREMENTS_PLOT), (
    "Fig. D1: the attitude relative to the target, gamma_i (Eq. 11)",
    "Fig. D2: the body rate omega_i",
    "Fig. D3: the wheel torques tau_i",
    "The wheel speeds Omega_i relative to the body",
    "The wheel voltages, commanded and applied",
    "Real-time pacing: cycle jitter and command latency",
    "Estimation error against plant truth, within the estimator's 3 sigma",
    "The requirements: their windows (green met, red not) and bounds"), strict=True))
NOT_MEASURED = "not measured"


@dataclass
class Page:
    """What a page says at its top when the directory does not hold all a finished command leaves."""

    problems: list[str] = field(default_factory=list)


def number(value: Any) -> str:
    """A value as the page shows it: 6 significant digits, `not measured` for none, lists joined."""
    if value is None:
        return NOT_MEASURED
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.6g}"
    if isinstance(value, list | tuple):
        return ", ".join(number(v) for v in value)
    if isinstance(value, dict):
        return ", ".join(f"{k} {number(v)}" for k, v in value.items()) or "none"
    return str(value)


RUN, SUITE, CAMPAIGN_KIND = "run", "suite", "campaign"


def kind_of(directory: Path) -> str:
    """What `directory` holds: a campaign's, a suite's or a run's results; BadInputError for none."""
    if not directory.is_dir():
        raise BadInputError(f"{directory}: no such directory")
    if any((directory / name).exists() for name in (CAMPAIGN_SUMMARY, *CAMPAIGN_MARKS)):
        return CAMPAIGN_KIND
    if (directory / SUITE_RECORD).exists():
        return SUITE
    if any((directory / name).exists() for name in (SUMMARY_JSON, RUN_LOG, PARTIAL_LOG)):
        return RUN
    raise BadInputError(f"{directory}: holds no run ({SUMMARY_JSON}, {RUN_LOG}), suite ({SUITE_RECORD}) or "
                        f"campaign ({CAMPAIGN_SUMMARY}) to report")


def write_pages(directory: str | Path, cases: bool = True,
                progress: Callable[[int, int], None] | None = None) -> list[Path]:
    """report.html for what `directory` holds, first in the list; with `cases`, before it a page for each
    of a suite's runs and each of a campaign's kept cases, linking back to it. `progress(done, total)`
    after each page (a long campaign's logs take seconds each)."""
    directory = Path(directory)
    kind = kind_of(directory)
    below: list[Path] = []
    if cases and kind == SUITE:
        record = _json_file(directory / SUITE_RECORD, Page()) or {}
        below = [directory / v["name"] for v in record.get("verdicts", [])]
    elif cases and kind == CAMPAIGN_KIND:
        below = [directory / Path(row["log"]).parent for row in _rows_of(directory, Page()) if row.get("log")]
    up = (f"../{REPORT}", "suite") if kind == SUITE else (f"../../{REPORT}", "campaign")
    below = [run_dir for run_dir in below if run_dir.is_dir()]
    written = []
    for run_dir in below:
        written.append(write_run_page(run_dir, up))
        if progress:
            progress(len(written), len(below) + 1)
    page = {CAMPAIGN_KIND: campaign_page, SUITE: suite_page, RUN: run_page}[kind](directory)
    top = directory / REPORT
    write_atomically(top, page.encode())
    if progress:
        progress(len(below) + 1, len(below) + 1)
    return [top, *written]


def _rows_of(directory: Path, page: Page) -> list[dict[str, Any]]:
    try:
        return read_table(directory)
    except (OSError, ValueError) as error:
        page.problems.append(f"the results table cannot be read ({error})")
        return []


def prepare_run_page() -> None:
    """Jinja2 loaded and the run page's template compiled (0.05 s), while something else is waited for."""
    _environment().get_template("run.html")


@functools.cache
def _environment():
    from jinja2 import Environment, PackageLoader, StrictUndefined, select_autoescape

    env = Environment(loader=PackageLoader("hil.pages", "templates"), autoescape=select_autoescape(["html"]),
                      undefined=StrictUndefined, trim_blocks=True, lstrip_blocks=True)
    env.filters["number"] = number
    return env


def _render(template: str, **context: Any) -> str:
    import hil

    written = datetime.now(UTC).strftime("%Y-%m-%d %H:%M:%S UTC")
    return _environment().get_template(template).render(bench=hil.__version__, written=written, **context)


def _json_file(path: Path, page: Page) -> Any:
    if not path.exists():
        page.problems.append(f"{path.name} is missing: no verdict was written")
        return None
    try:
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        page.problems.append(f"{path.name} is damaged and cannot be read ({error})")
        return None


def picture(path: Path) -> dict[str, str] | None:
    """A PNG beside the report, embedded as a data URI with its caption; None when it is not there."""
    if not path.exists():
        return None
    data = base64.b64encode(path.read_bytes()).decode()
    return {"name": path.name, "caption": CAPTIONS.get(path.name, path.stem.replace("_", " ")),
            "src": f"data:image/png;base64,{data}"}


def run_page(directory: Path, up: tuple[str, str] | None = None) -> str:
    """A run's page: the verdict and why, the requirements, the criteria, every summary value, the
    pictures, the events, the timing and the estimator, the scenario as flown and where it came from.
    `up`: (link, what) back to the suite's or campaign's page it belongs to."""
    page = Page()
    log_path = directory / RUN_LOG
    if not log_path.exists() and (directory / PARTIAL_LOG).exists():
        log_path = directory / PARTIAL_LOG
        page.problems.append(f"partial: the run did not finish (interrupted, crashed or killed); its log is "
                             f"{PARTIAL_LOG}, as far as it was recorded")
    summary = _json_file(directory / SUMMARY_JSON, page)
    log = _log(log_path, page)
    scenario = _scenario(log, page)
    return _render("run.html", page=page, name=_name(directory, summary, log), summary=summary,
                   status=(summary or {}).get("status", "no verdict"), failures=(summary or {}).get("failures", []),
                   requirements=(summary or {}).get("requirements", []), criteria=_criteria(scenario, summary),
                   quantities=_quantities(summary), timing=_rows(summary, TIMING),
                   estimator=_rows(summary, ESTIMATOR), events=_events(log),
                   pictures=[p for name in CAPTIONS if (p := picture(directory / name))],
                   provenance=_provenance(log), sources=_sources(log), up=up)


def write_run_page(directory: Path, up: tuple[str, str] | None = None) -> Path:
    """A run's report.html (a suite's run, a campaign's kept case) with its link back."""
    path = directory / REPORT
    write_atomically(path, run_page(directory, up).encode())
    return path


def _log(path: Path, page: Page):
    from hil.log.reader import read_run
    from hil.log.record import LogError

    if not path.exists():
        page.problems.append(f"{RUN_LOG} is missing: no events, no scenario and no provenance to show")
        return None
    try:
        log = read_run(path, keep_frames=False, keep_events=True, frame_facts=False)
    except LogError as error:
        page.problems.append(f"damaged: {error}")
        return None
    if not log.complete:
        page.problems.append(f"damaged: {path.name} is cut short or damaged ({log.problem}); what was intact is shown")
    return log


def _name(directory: Path, summary: dict | None, log) -> str:
    if summary and summary.get("scenario"):
        return str(summary["scenario"])
    return log.metadata.get("scenario", directory.name) if log is not None else directory.name


def _scenario(log, page: Page):
    from hil.scenario.messages import ScenarioError
    from hil.scenario.schema import Scenario

    if log is None or "scenario.json" not in log.attachments:
        return None
    try:
        return Scenario.model_validate_json(log.attachments["scenario.json"])
    except (ValueError, ScenarioError) as error:
        page.problems.append(f"the scenario the log carries cannot be read by this bench ({error}); its criteria "
                             "are not shown")
        return None


def _criteria(scenario, summary: dict | None) -> list[dict[str, Any]]:
    from hil.judging.score import criteria

    if scenario is None or summary is None:
        return []
    try:
        return [vars(c) for c in criteria(scenario, summary)]
    except KeyError:  # a summary of an older bench, without a key a criterion reads
        return []


def _quantities(summary: dict | None) -> list[tuple[str, str, Any]]:
    """(key, unit, value) for every summary value that has no table of its own (counts by reason among
    them, as `name count, ...`)."""
    own = {Shape.BY_ID, Shape.RECORDS}
    rows = []
    for key, value in (summary or {}).items():
        spec = KEYS.get(key)
        if spec is not None and (spec.verdict or spec.shape in own or key in TIMING or key in ESTIMATOR):
            continue
        rows.append((key, "" if spec is None else spec.unit, value))
    return rows


def _rows(summary: dict | None, keys: tuple[str, ...]) -> list[tuple[str, str, Any]]:
    return [(key, KEYS[key].unit, summary[key]) for key in keys if summary is not None and key in summary]


def _events(log) -> list[tuple[float, str, str, str]]:
    """(time since the run's epoch in s, source, level, text) of every event the log holds."""
    if log is None:
        return []
    epoch = int(log.metadata.get("epoch_ns", 0))
    return [((e.log_time - epoch) * 1e-9, e.source, e.level, e.text) for e in log.events]


def _provenance(log) -> list[tuple[str, str]]:
    if log is None:
        return []
    meta = log.metadata
    rows = [("bench", meta.get("version.spacecraft-hil", "unknown")), ("commit", meta.get("commit", "not recorded")),
            ("plant FMU (sha256)", meta.get("fmu_sha256", "not recorded"))]
    if "spacecraft.dbc" in log.attachments:
        rows.append(("ICD, spacecraft.dbc (sha256)", hashlib.sha256(log.attachments["spacecraft.dbc"]).hexdigest()))
    rows += [("python-can interface", meta.get("bus", "not recorded")), ("pacing", meta.get("pacing", "")),
             ("machine", meta.get("machine", "not recorded")), ("Python", meta.get("python", "not recorded"))]
    if "epoch_ns" in meta:
        started = datetime.fromtimestamp(int(meta["epoch_ns"]) * 1e-9, UTC)
        rows.append(("flown", started.strftime("%Y-%m-%d %H:%M:%S UTC")))
    rows += [(name.removeprefix("version."), value) for name, value in meta.items()
             if name.startswith("version.") and name != "version.spacecraft-hil"]
    return rows


def _sources(log) -> list[tuple[str, str]]:
    """The scenario as written and as flown, as the log carries them."""
    if log is None:
        return []
    return [(name, log.attachments[name].decode(errors="replace")) for name in ("scenario.toml", "scenario.json")
            if name in log.attachments]


def suite_page(directory: Path) -> str:
    """A suite's page: its verdict table, each row linking its run's page, and the JUnit counts."""
    page = Page()
    record = _json_file(directory / SUITE_RECORD, page) or {}
    runs = []
    for verdict in record.get("verdicts", []):
        run_dir = directory / verdict["name"]
        summary = _json_file(run_dir / SUMMARY_JSON, Page()) or {}  # none: the verdict says why
        runs.append({**verdict, "report": f"{verdict['name']}/{REPORT}" if (run_dir / REPORT).exists() else None,
                     "met": requirements_met(summary),
                     "angle": summary.get("terminal_attitude_error_rad"),
                     "rate": summary.get("terminal_rate_error_rad_s"), "torque": summary.get("max_wheel_torque_nm")})
    passed = sum(r["verdict"] == "pass" for r in runs)
    return _render("suite.html", page=page, name=directory.name, runs=runs, passed=passed,
                   junit=record.get("junit", {}), status="pass" if runs and passed == len(runs) else "fail")


def campaign_page(directory: Path) -> str:
    """A campaign's page: its verdict and success rate with its interval, the percentiles, the
    requirements' rates, the pictures, the worst cases with their rerun commands, and the kept cases."""
    page = Page()
    summary = _json_file(directory / CAMPAIGN_SUMMARY, page) or {}
    rows = _rows_of(directory, page)
    if summary and summary.get("finished", 0) < summary.get("runs", 0):
        page.problems.append(f"partial: {summary['finished']} of {summary['runs']} cases finished; "
                             f"`hil campaign {summary.get('campaign', '')} --out {directory} --resume` completes it")
    worst = {key: sorted((r for r in rows if isinstance(r.get(key), int | float)), key=lambda r: -r[key])[:5]
             for key in CAMPAIGN}
    kept = [{"case": r["case"], "status": r["status"], "reason": r.get("reason") or "",
             "report": str(Path(r["log"]).parent / REPORT) if (directory / Path(r["log"]).parent / REPORT).exists()
             else None} for r in rows if r.get("log")]
    return _render("campaign.html", page=page, name=summary.get("campaign", directory.name), summary=summary,
                   status=summary.get("status", "no verdict"), percentiles=summary.get("percentiles", {}),
                   units={key: KEYS[key].unit for key in CAMPAIGN}, worst=worst, directory=str(directory),
                   pictures=[p for name in CAMPAIGN_PLOTS if (p := picture(directory / name))], kept=kept,
                   rates=summary.get("requirement_rates", {}))
