"""`hil suite`: scenario files one after another, a verdict table and JUnit XML."""

from __future__ import annotations

import argparse
from pathlib import Path

from hil.cli.common import Context, bus_choice, bus_options, plant_fmu, plant_options
from hil.cli.progress import progress_display
from hil.cli.tables import Column, plural, show


def add(commands: argparse._SubParsersAction) -> None:
    suite = commands.add_parser("suite", help="run scenario files (a directory: its *.toml) one after another; "
                                              "a verdict table and JUnit XML")
    suite.add_argument("paths", nargs="*", default=[str(_library_dir())],
                       help="scenario files or directories (default: the scenario library)")
    suite.add_argument("--out", default="runs", help="each run goes to OUT/NAME (default runs)")
    suite.add_argument("--junit", help="write a JUnit XML report here")
    suite.add_argument("--pacing", choices=["lockstep", "realtime"], help="overrides every scenario's bus.pacing")
    plant_options(suite)
    bus_options(suite, "where the frames go (default: each scenario's bus.mode)")
    suite.set_defaults(run=_suite)


SUITE_UNITS = ("angle, rate: the terminal errors (rad, rad/s; to [manoeuvre]'s target); torque: the peak wheel torque "
               "(N m); step: the longest control step (ms); reqs: the numbered requirements met; wall: the run's "
               "wall time (s); -: not measured")


def _suite(args: argparse.Namespace, context: Context) -> int:
    from rich.console import Console

    from hil.plant.build import build_fmu
    from hil.reporting.files import write_atomically
    from hil.running.outdir import check_output_dir, check_output_file
    from hil.running.suite import PASS, exit_code, junit_xml, requirements_met, run_suite, scenario_files

    files = scenario_files([Path(p) for p in args.paths])
    fmi, network = plant_fmu(args)
    out = Path(args.out)
    check_output_dir(out, "the suite's runs")
    if args.junit:
        check_output_file(Path(args.junit), "the JUnit report (--junit)")
    context.error_dir = out
    started_names: list[str] = []
    context.left = lambda: _suite_left(out, started_names)
    with progress_display() as bar:
        suite = bar.add_task("suite", total=len(files))
        run = bar.add_task("", total=1)

        def started(index: int, name: str, cycles: int) -> None:
            started_names.append(name)
            bar.update(suite, completed=index)
            bar.reset(run, total=cycles, description=name)

        verdicts = run_suite(files, out, bus=bus_choice(args, fallback=False), started=started,
                             progress=lambda k, n: bar.update(run, completed=k), pacing=args.pacing,
                             fmu=build_fmu(fmi=fmi, network=network))
    context.left = None
    passed = sum(v.status == PASS for v in verdicts)
    Console().print(SUITE_UNITS, highlight=False)  # wrapped between words at the terminal's width
    rows = []
    for v in verdicts:
        s = v.summary or {}
        step = s.get("firmware_step_ms")
        rows.append((v.name, v.status.upper(), s.get("terminal_attitude_error_rad"), s.get("terminal_rate_error_rad_s"),
                     s.get("max_wheel_torque_nm"), step[2] if step else None, requirements_met(s), v.wall_time_s))
    show(f"{plural(len(verdicts), 'scenario')}: {passed} passed",
         [Column("scenario", right=False), Column("verdict", right=False), *map(Column, ("angle", "rate", "torque",
                                                                                        "step", "reqs", "wall"))],
         rows, digits=3)
    for v in verdicts:
        if v.message:
            print(f"{v.status.upper()} {v.name}: {v.message}")
    if args.junit:
        write_atomically(Path(args.junit), junit_xml(verdicts).encode())
        print(f"wrote {args.junit}")
    from hil.pages import write_pages
    from hil.running.suite import SUITE_RECORD

    if (out / SUITE_RECORD).exists():
        print(f"runs in {out}; the report: {write_pages(out)[0]}")
    return exit_code(verdicts)


def _suite_left(out: Path, started: list[str]) -> str:
    """What an interrupted suite kept: the runs that had their verdict, and the stopped run's log."""
    if not started:
        return "no scenario had started flying"
    finished, stopped = started[:-1], started[-1]
    partial = out / stopped / "run.partial.mcap"
    kept = f"{plural(len(finished), 'finished run')} kept in {out}" + (f" ({', '.join(finished)})" if finished else "")
    recorded = f"what {stopped} recorded is in {partial}" if partial.exists() else f"{stopped} recorded nothing"
    return f"{kept}; {recorded}; no JUnit report was written"


def _library_dir() -> Path:
    from importlib.resources import files

    return Path(str(files("hil.scenarios")))
