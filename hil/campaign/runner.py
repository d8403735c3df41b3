"""Runs a campaign: every case not yet in DIR through the bench on a Dask cluster, each row on the disk as
it arrives; then the verdict (campaign.json) and the pictures. A case whose worker dies is run again on
another (Dask reschedules it); one that keeps killing its workers is an error row, and the campaign goes
on. `rerun_case` flies one case alone with its full log and plots, and says whether it reproduced."""

from __future__ import annotations

import contextlib
import json
import math
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hil.campaign.cases import case
from hil.campaign.cluster import client, finished
from hil.campaign.loading import load_campaign
from hil.campaign.plots import write_campaign_plots
from hil.campaign.results import JOURNAL, SUMMARY, Results, read_journal
from hil.campaign.spec import Campaign
from hil.campaign.status import ERROR
from hil.campaign.verdict import campaign_summary
from hil.campaign.worker import Outcome, Plan, case_row, flown_row, run_case
from hil.errors import BadInputError
from hil.icd.bus import parse_bus
from hil.plant.build import build_fmu
from hil.reporting.files import write_atomically, write_summary
from hil.running.outdir import RUN_MARKS, OutputError, locked, refuse_another_run
from hil.running.runner import RunResult, run
from hil.scenario.messages import validated
from hil.scenario.schema import parse_scenario
from hil.summary import MACHINE, VERDICT, base

SPEC = "spec.json"  # the campaign and its base scenario as validated: what --resume and rerun work from
CASES = "cases"  # the retained logs: cases/<case>/run.mcap
Progress = Callable[[int, int, int], None]  # cases finished, cases in all, finished without a pass


@dataclass
class CampaignResult:
    summary: dict[str, Any]
    rows: list[dict[str, Any]]
    out_dir: Path


def run_campaign(path: str | Path, out: str | Path, *, workers: int | None = None, scheduler: str | None = None,
                 resume: bool = False, bus: str | None = None, progress: Progress | None = None,
                 announce: Callable[[str], None] | None = None, fmu: Path | None = None) -> CampaignResult:
    """Run the campaign file at `path` into `out`. `workers`: the size of the local cluster (default: a
    worker per core); `scheduler`: a running cluster's address instead; `resume`: run only the cases `out`
    does not hold yet; `bus`: a bus mode for every case (default the base scenario's); `announce` is told
    where the Dask dashboard is. Everything is checked (the file, the bus, the directory, the cluster)
    before anything is written: a refused campaign leaves `out` as it was."""
    campaign, base, _ = load_campaign(path)
    if bus is not None:
        parse_bus(bus)
    plan = Plan(campaign, base, bus)
    with locked(Path(out), RUN_MARKS, "a campaign") as out_dir:
        spec = _spec(plan)
        _check_resume(out_dir, spec, resume)
        held = {k for k, _ in read_journal(out_dir / JOURNAL)} if resume else set()
        todo = [k for k in range(campaign.runs) if k not in held]
        with contextlib.ExitStack() as stack:
            # a named cluster is checked even when no case is left to fly
            dask = stack.enter_context(client(workers, scheduler)) if todo or scheduler else None
            plant = Path(fmu or build_fmu()).read_bytes() if todo else b""
            write_atomically(out_dir / SPEC, (json.dumps(spec, indent=2) + "\n").encode())
            results = Results(out_dir, resume)
            started = time.perf_counter()
            try:
                if todo and dask is not None:
                    if announce:
                        announce(dask.dashboard_link)
                    _fly(dask, plan, todo, plant, results, out_dir, progress)
            finally:
                results.close()
                wall = time.perf_counter() - started
                summary = campaign_summary(campaign, results.rows, wall)
                summary["cases_per_hour"] = len(todo) / wall * 3600 if todo and wall > 0 else None
                write_atomically(out_dir / SUMMARY, (json.dumps(summary, indent=2) + "\n").encode())
        write_campaign_plots(campaign, base, results.rows, out_dir)
    return CampaignResult(summary, results.rows, out_dir)


def _spec(plan: Plan) -> dict[str, Any]:
    return {"campaign": plan.campaign.model_dump(mode="json"), "base": plan.base.model_dump(mode="json"),
            "bus": plan.bus}


def _check_resume(out_dir: Path, spec: dict[str, Any], resume: bool) -> None:
    """Refuse to mix two campaigns, or to start afresh over finished cases."""
    held = read_journal(out_dir / JOURNAL)
    if held and not resume:
        raise OutputError(f"{out_dir} holds {len(held)} finished cases of a campaign: --resume completes it, "
                          "another --out starts afresh")
    if held and (out_dir / SPEC).is_file():
        try:
            earlier = json.loads((out_dir / SPEC).read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
            raise OutputError(f"{out_dir / SPEC}: cannot be read ({error}); another --out starts afresh") from None
        changed = [key for key in spec if not isinstance(earlier, dict) or earlier.get(key) != spec[key]]
        if changed:
            raise OutputError(f"{out_dir} holds another campaign (its {', '.join(changed)} differ): --resume "
                              "completes a campaign with the same file, another --out starts this one")


def _fly(dask: Any, plan: Plan, todo: list[int], fmu: bytes, results: Results, out_dir: Path,
         progress: Progress | None) -> None:
    from distributed import KilledWorker

    shipped_plan, shipped_fmu = dask.scatter([plan, fmu], broadcast=True)
    tag = uuid.uuid4().hex[:8]
    futures = {dask.submit(run_case, shipped_plan, k, shipped_fmu, key=f"hil-case-{tag}-{k}", pure=False): k
               for k in todo}
    total, bad = plan.campaign.runs, sum(row["status"] != "pass" for row in results.rows)
    with contextlib.closing(finished(futures)) as done:  # its Ctrl-C handler is given back however it ends
        for future in done:
            k = futures.pop(future)
            try:
                outcome = future.result()
            except KilledWorker as error:
                outcome = Outcome({**case_row(k, None, {}), "status": ERROR,
                                   "reason": f"the case killed every worker that ran it ({error})"})
            future.release()
            row = outcome.row
            if outcome.log is not None:
                kept = out_dir / CASES / f"{k:05d}" / "run.mcap"
                kept.parent.mkdir(parents=True, exist_ok=True)
                write_atomically(kept, outcome.log)
                if outcome.summary is not None:
                    write_summary(outcome.summary, kept.parent)
                row["log"] = str(kept.relative_to(out_dir))
            results.add(row)
            bad += row["status"] != "pass"
            if progress:
                progress(len(results.done), total, bad)


def read_plan(out_dir: Path) -> Plan:
    """The campaign a DIR holds, validated afresh from its spec.json."""
    path = out_dir / SPEC
    try:
        spec = json.loads(path.read_text())
        return Plan(validated(Campaign, spec["campaign"], str(path)), parse_scenario(spec["base"], str(path)),
                    spec.get("bus"))
    except FileNotFoundError:
        raise BadInputError(f"{out_dir}: not a campaign's directory (no {SPEC})") from None
    except (json.JSONDecodeError, KeyError, TypeError) as error:
        raise BadInputError(f"{path}: not a campaign spec ({error})") from None


def rerun_case(campaign_dir: str | Path, k: int, out: str | Path,
               progress: Callable[[int, int], None] | None = None) -> tuple[RunResult, list[str], list[str]]:
    """Case k of the campaign in `campaign_dir`, flown alone into `out` with its full log and plots; the
    columns where its row differs from the campaign's (timing left out; none, for a lock-step run), and
    the campaign's failed criteria on timing that this run did not fail (the machine's, not the flight's)."""
    campaign_dir = Path(campaign_dir)
    plan = read_plan(campaign_dir)
    rows = dict(read_journal(campaign_dir / JOURNAL))
    if k not in rows:
        raise BadInputError(f"{campaign_dir}: no case {k} among its {len(rows)} finished cases")
    scenario, values = case(plan.campaign, plan.base, k)
    refuse_another_run(Path(out), f"case {k}'s rerun", own=scenario.name)
    result = run(scenario, out, bus=plan.bus, progress=progress)
    again = flown_row(k, scenario, values, result.summary)
    return result, differences(rows[k], again), [f for f in _failures(rows[k]) if _timing(f)
                                                  and f not in _failures(again)]


VERDICT_COLUMNS = (*VERDICT, "reason")  # what follows from the criteria, timing's among them


def differences(row: dict[str, Any], again: dict[str, Any]) -> list[str]:
    """The columns two rows of one case disagree in, leaving out timing and where the log went; the
    verdict compared on the criteria that judge the flight (a criterion on timing judges the machine)."""
    def compared(name: str) -> bool:
        return name not in ("log", "traceback", *VERDICT_COLUMNS) and not _timing(name)

    found = [name for name in dict.fromkeys([*row, *again])
             if compared(name) and not _same(row.get(name), again.get(name))]
    flight = [[f for f in _failures(r) if not _timing(f)] for r in (row, again)]
    errors = [r.get("status") == ERROR for r in (row, again)]
    return found + (["failures"] if flight[0] != flight[1] or errors[0] != errors[1] else [])


def _failures(row: dict[str, Any]) -> list[str]:
    return list(row.get("failures") or [])


def _timing(name: str) -> bool:
    """A column, or a failed criterion (`firmware_step_ms max = ...`), on what measures the machine."""
    key = name.split(" ", 1)[0]
    return base(key) in MACHINE


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b
