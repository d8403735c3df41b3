"""A suite of HIL tests: scenario files through the whole bench one after another, a verdict for each,
and a JUnit XML report that CI dashboards read. A scenario that cannot be loaded or run is an error
verdict (its reason kept; a traceback, if it had one, written beside its run); the suite goes on."""

from __future__ import annotations

import json
import time
import traceback
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from hil.errors import BAD_INPUT, FAILED, INTERNAL_ERROR, PASSED, BadInputError, BenchError
from hil.icd.bus import BusChoice
from hil.reporting.files import write_atomically
from hil.reporting.plots import write_report
from hil.running.outdir import claimed
from hil.running.runner import run_scenario
from hil.scenario.library import load_scenario
from hil.scenario.messages import ScenarioError

PASS, FAIL, ERROR = "pass", "fail", "error"
SUITE_RECORD = "suite.json"  # the suite's verdicts beside its runs, for its report page


@dataclass
class Verdict:
    name: str
    path: Path
    status: str  # pass | fail | error
    wall_time_s: float
    summary: dict | None  # None when the scenario did not run
    message: str  # the failed criteria, or the error
    bad_input: bool = False  # an error verdict for a file or field the bench cannot use


def scenario_files(paths: list[Path]) -> list[Path]:
    """The scenario files named, a directory standing for the *.toml files in it, in name order."""
    files = []
    for path in paths:
        if path.is_dir():
            files.extend(sorted(path.glob("*.toml")))
        elif path.exists():
            files.append(path)
        else:
            raise ScenarioError(f"{path}: no such file or directory")
    if not files:
        raise ScenarioError(f"no scenario files in {', '.join(map(str, paths))}")
    return files


def run_suite(files: list[Path], out_dir: Path, bus: BusChoice | None = None,
              started: Callable[[int, str, int], None] | None = None,
              progress: Callable[[int, int], None] | None = None, pacing: str | None = None,
              fmu: Path | None = None) -> list[Verdict]:
    """Run each file into out_dir/<scenario name>/; `started(index, name, cycles)` announces each run;
    `pacing` (lockstep or realtime) overrides every scenario's bus.pacing; `fmu`: the plant (default:
    built from the sources)."""
    verdicts = []
    for index, path in enumerate(files):
        begin = time.perf_counter()
        name = path.stem
        try:
            scenario = load_scenario(path)
            if pacing is not None:
                scenario = scenario.with_values({"bus.pacing": pacing}, str(path))
            name = scenario.name
            if started:
                started(index, name, scenario.cycles)
            with claimed(out_dir / name) as run_dir:
                result = run_scenario(scenario, run_dir.staging, bus=bus, progress=progress, source=path,
                                      log_path=run_dir.partial_log, fmu=fmu)
                write_report(result, scenario, run_dir.staging)
                run_dir.commit()
        except (BadInputError, BenchError) as error:
            verdicts.append(Verdict(name, path, ERROR, time.perf_counter() - begin, None, str(error),
                                    isinstance(error, BadInputError)))
            continue
        except Exception as error:  # a bug of the bench: its verdict is an error, and the suite goes on
            trace = out_dir / f"{name}.traceback.txt"
            write_atomically(trace, traceback.format_exc().encode())
            verdicts.append(Verdict(name, path, ERROR, time.perf_counter() - begin, None,
                                    f"internal error: {type(error).__name__}: {error} (traceback in {trace})"))
            continue
        summary = result.summary
        verdicts.append(Verdict(name, path, PASS if summary["passed"] else FAIL, time.perf_counter() - begin,
                                summary, "; ".join(summary["failures"])))
    if out_dir.is_dir():  # none there: nothing flew, and the suite leaves no directory of its own
        write_atomically(out_dir / SUITE_RECORD, (json.dumps(suite_record(verdicts), indent=2) + "\n").encode())
    return verdicts


def requirements_met(summary: dict) -> str | None:
    """`met/judged` of a run's numbered requirements; None for a run that judged none."""
    judged = summary.get("requirements") or []
    return f"{sum(r['passed'] for r in judged)}/{len(judged)}" if judged else None


def suite_record(verdicts: list[Verdict]) -> dict:
    """The suite's verdicts (each run's summary stays in its own directory) and its JUnit counts."""
    cases = [case for verdict in verdicts for case in _testcases(verdict, "suite")]
    return {"verdicts": [{"name": v.name, "path": str(v.path), "verdict": v.status, "wall_s": v.wall_time_s,
                          "message": v.message} for v in verdicts],
            "junit": {"tests": len(cases), "failures": sum(kind == "failure" for _, kind, _ in cases),
                      "errors": sum(kind == "error" for _, kind, _ in cases)}}


def exit_code(verdicts: list[Verdict]) -> int:
    """0 when every scenario passed; 1 when one failed or could not run while others flew (its error is
    a verdict of the suite); 2 when none flew, each for bad input; 3 when none flew and the bench failed."""
    if all(v.status == PASS for v in verdicts):
        return PASSED
    if any(v.summary is not None for v in verdicts):
        return FAILED
    return BAD_INPUT if all(v.bad_input for v in verdicts) else INTERNAL_ERROR


REQUIREMENT = "requirement "  # how a failed requirement opens its line among a summary's failures


def _testcases(verdict: Verdict, suite: str) -> list[tuple[dict[str, str], str | None, str]]:
    """(attributes, failure or error or None, message) for the scenario's own testcase (its terminal
    criteria), then one per requirement, named by its id under the scenario."""
    summary = verdict.summary or {}
    own = [f for f in summary.get("failures", []) if not f.startswith(REQUIREMENT)]
    status = verdict.status if verdict.status == ERROR or own else PASS
    cases = [({"classname": suite, "name": verdict.name, "file": str(verdict.path),
               "time": f"{verdict.wall_time_s:.3f}"},
              None if status == PASS else ("failure" if status == FAIL else "error"),
              "; ".join(own) if verdict.status != ERROR else verdict.message)]
    for r in summary.get("requirements", []):
        worst = "" if r["worst"] is None else f"worst {r['worst']:.6g}" + (
            "" if r["at"] is None else f" at {r['at']:.3f} s") + ": "
        cases.append(({"classname": f"{suite}.{verdict.name}", "name": r["id"], "file": str(verdict.path),
                       "time": "0.000"}, None if r["passed"] else "failure",
                      f"{r['verdict']}: {worst}{r['why']}" if not r["passed"] else ""))
    return cases


def junit_xml(verdicts: list[Verdict], suite: str = "spacecraft-hil") -> str:
    """The verdicts as a JUnit XML document: one testcase per scenario (its terminal criteria, or its error),
    and one per requirement under it, named by the requirement's id (its failure: the verdict, the worst
    value and when, why)."""
    cases = [case for verdict in verdicts for case in _testcases(verdict, suite)]
    root = ET.Element("testsuites")
    suite_element = ET.SubElement(root, "testsuite", name=suite, tests=str(len(cases)),
                                  failures=str(sum(kind == "failure" for _, kind, _ in cases)),
                                  errors=str(sum(kind == "error" for _, kind, _ in cases)),
                                  time=f"{sum(v.wall_time_s for v in verdicts):.3f}")
    for attributes, kind, message in cases:
        case = ET.SubElement(suite_element, "testcase", attributes)
        if kind is not None:
            ET.SubElement(case, kind, message=message)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n"
