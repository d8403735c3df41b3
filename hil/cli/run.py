"""`hil run` (a scenario through the whole bench) and `hil rig` (the plant side alone, facing whatever
flight computer answers on the bus): the progress bar, the summary and timing tables, the events."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hil import errors
from hil.cli.common import Context, bus_choice, bus_options, number, plant_fmu, plant_options, show_library
from hil.cli.progress import progress_display
from hil.cli.tables import Column, cell, show
from hil.log.live import DEFAULT as LIVE_DEFAULT
from hil.summary import KEYS, TIMING, Shape, label

TABLES_OF_THEIR_OWN = (Shape.COUNTS, Shape.BY_ID, Shape.RECORDS)


def add(commands: argparse._SubParsersAction) -> None:
    run = commands.add_parser("run", help="run a scenario through the whole bench")
    run.add_argument("scenario", nargs="?", help="scenario TOML file, or the name of one in the library")
    run.add_argument("--list", action="store_true", help="list the scenario library")
    run.add_argument("--out", help="output directory (default runs/NAME)")
    run.set_defaults(run=_run, external=False)
    rig = commands.add_parser("rig", help="the plant side alone: FMU, rig and recorder, facing whatever "
                                          "flight computer answers on the bus")
    rig.add_argument("scenario", help="scenario TOML file, or the name of one in the library")
    rig.add_argument("--out", help="output directory (default runs/NAME)")
    rig.set_defaults(run=_run, external=True, list=False)
    for command in (run, rig):
        bus_options(command, "where the frames go (default: the scenario's bus.mode; for rig, python-can's "
                             "configuration)")
        command.add_argument("--pacing", choices=["lockstep", "realtime"], help="overrides the scenario's bus.pacing")
        command.add_argument("--duration", type=number(1e-6, 1e7), help="seconds to run (overrides the scenario)")
        plant_options(command)
        command.add_argument("--live", nargs="?", const=LIVE_DEFAULT, metavar="HOST:PORT",
                             help=f"serve the run's log as it is written to Foxglove (default {LIVE_DEFAULT})")
        command.add_argument("--speed", type=number(1e-3, 1e3), help="with --live, a lock-step run paced to this "
                                                                     "many times real time (default 1)")


def _run(args: argparse.Namespace, context: Context) -> int:
    if args.list:
        return show_library()
    if not args.scenario:
        raise errors.BadInputError("hil run: give a scenario file or library name (or --list)")
    from hil.reporting.plotter import Plotter

    plotter = Plotter()  # first: it imports matplotlib on the other core while this process imports the bench
    try:
        from hil.plant.build import build_fmu
        from hil.reporting.plots import write_report
        from hil.running.outdir import claimed
        from hil.running.runner import run_scenario

        scenario, path = _scenario(args)
        fmi, network = plant_fmu(args)
        live = _live(args, scenario.bus.pacing)
        out = Path(args.out or Path("runs") / scenario.name)
        context.error_dir = out
        with claimed(out) as run_dir:
            context.left = lambda: _run_left(run_dir)
            with progress_display() as bar:
                task = bar.add_task(scenario.name, total=scenario.cycles)
                result = run_scenario(scenario, run_dir.staging, bus=bus_choice(args, fallback=args.external),
                                      external=args.external, source=path, log_path=run_dir.partial_log,
                                      progress=lambda k, n: bar.update(task, completed=k), live=live,
                                      speed=args.speed or 1.0, fmu=build_fmu(fmi=fmi, network=network))
            write_report(result, scenario, run_dir.staging, plotter=plotter)
            from hil.pages import prepare_run_page, write_pages

            print_run(result, scenario.name)  # while the plots are drawn
            prepare_run_page()  # and the page's template compiled
            plotter.finish()
            run_dir.commit()
            write_pages(out)
    finally:
        plotter.close()
    print(f"wrote {out / 'run.mcap'}, {out / 'summary.json'}, plots and {out / 'report.html'} in {out}")
    return errors.PASSED if result.summary["passed"] else errors.FAILED


def _scenario(args: argparse.Namespace):
    from hil.scenario.library import find_scenario, load_scenario

    path = find_scenario(args.scenario)
    scenario = load_scenario(path)
    overrides: dict[str, object] = {}
    if args.duration is not None:
        overrides["duration"] = args.duration
    if args.pacing is not None:
        overrides["bus.pacing"] = args.pacing
    return (scenario.with_values(overrides, str(path)) if overrides else scenario), path


def _live(args: argparse.Namespace, pacing: str) -> tuple[str, int] | None:
    """--live's address, checked free before anything starts, and --speed's place beside it."""
    from hil.log.live import address, check_free

    if args.live is None:
        if args.speed is not None:
            raise errors.BadInputError("--speed paces a lock-step run served --live; without --live it flies as "
                                       "fast as it can")
        return None
    if args.speed is not None and pacing != "lockstep":
        raise errors.BadInputError("--speed paces a lock-step run; a real-time run keeps real time")
    host, port = address(args.live)
    check_free(host, port)
    pace = "real time" if pacing != "lockstep" else f"{args.speed or 1.0:g} x real time"
    print(f"live view on ws://{host}:{port} (Foxglove: Open connection, Foxglove WebSocket), paced at {pace}",
          file=sys.stderr)
    return host, port


def print_run(result, name: str) -> None:
    summary = result.summary
    rows = [(key, value) for key, value in summary.items()
            if not (KEYS[key].verdict or KEYS[key].shape in TABLES_OF_THEIR_OWN or key in TIMING)]
    show(f"{name}: {summary['status'].upper()}", ["quantity", Column("value")], rows)
    if any(value is None for _, value in rows):
        print("-: not measured in this run")
    _print_timing(summary)
    print_requirements(summary["requirements"])
    for t, who, text in result.events:
        print(f"t={t:.3f} s [{who}] {text}")
    for failure in summary["failures"]:
        print(f"FAIL: {failure}")


def print_requirements(verdicts: list[dict]) -> None:
    """Each requirement's verdict, its worst value and when, and its windows (the first, and how many)."""
    if not verdicts:
        return
    rows = [(v["id"], v["verdict"], v["bound"], v["worst"], v["at"],
             f"{v['windows'][0][0]:g}-{v['windows'][0][1]:g}" + (f" +{len(v['windows']) - 1}" if len(
                 v["windows"]) > 1 else "") if v["windows"] else None) for v in verdicts]
    passed = sum(v["passed"] for v in verdicts)
    show(f"requirements: {passed} of {len(verdicts)} met", ["id", "verdict", Column("bound"), Column("worst"),
                                                            Column("at (s)"), "window (s)"], rows, digits=4)


def _print_timing(summary: dict) -> None:
    """The flight computer's step times beside the rig's latency and jitter (the real-time figures)."""
    budget = summary.get("firmware_step_budget_ms")
    misses = f", {summary['deadline_misses']} deadline misses" if "deadline_misses" in summary else ""
    rows = [(label(key), *summary[key]) for key in TIMING if summary.get(key)]
    show(f"timing: step budget {cell(budget)} ms, {summary.get('firmware_overruns', 0)} overruns{misses}",
         ["quantity", Column("p50"), Column("p99"), Column("max")], rows, digits=4)


def _run_left(run_dir) -> str:
    log = run_dir.partial_log
    recorded = f"what was recorded is in {log}" if log.exists() else "nothing was recorded"
    if run_dir.earlier:
        return f"{recorded}; an earlier run's results in {run_dir.path} are as they were"
    return f"{recorded}; {run_dir.path} held no earlier results"
