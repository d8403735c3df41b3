"""The `hil` command: a thin shell over the bench's library.

Exit codes (hil.errors): 0 passed, 1 a criterion failed, 2 bad input (one line naming the file and the
field or option), 3 internal error (one line; the traceback in a file it names), 130 interrupted (Ctrl-C),
143 terminated (SIGTERM). Environment: HIL_CACHE_DIR (where FMUs are built and unpacked; default the user
cache directory), HIL_MAX_CYCLES (the run-length limit, default 200 000 cycles), and python-can's own
CAN_INTERFACE, CAN_CHANNEL, CAN_BITRATE, CAN_CONFIG and ~/.canrc for commands that face a bus."""

from __future__ import annotations

import argparse
import gc
import logging
import signal
import sys
import tempfile
import traceback
import typing
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import can.cli

from hil import errors
from hil.cli.progress import progress_display
from hil.cli.tables import Column, cell, plural, show
from hil.icd.bus import BusChoice, choice_from_options, parse_bus, python_can_default
from hil.log.live import DEFAULT as LIVE_DEFAULT

log = logging.getLogger("hil")


class Terminated(BaseException):
    """SIGTERM: unwinds like Ctrl-C, so every run finishes its log and stops its helper processes."""


def _terminate(signum: int, frame: object) -> None:
    raise Terminated


@dataclass
class Context:
    """What the exit handler needs of the command under way: where a traceback goes, and, for a command
    stopped by a signal, a line saying what it leaves."""

    error_dir: Path | None = None
    left: Callable[[], str] | None = None


class UsageError(errors.BadInputError):
    """A mistake in the command line: its message names the command itself."""


class Parser(argparse.ArgumentParser):
    """Usage mistakes are bad input like any other: one line, exit 2."""

    def error(self, message: str) -> typing.NoReturn:
        raise UsageError(f"{self.prog}: {message} (see {self.prog} --help)")


def _number(low: float, high: float):
    """An argparse type: a finite number in [low, high]."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = float("nan")
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be a number from {low:g} to {high:g}, got {text!r}")
        return value

    return parse


def _count(low: int, high: int):
    """An argparse type: a whole number in [low, high]."""

    def parse(text: str) -> int:
        if not text.strip().isdigit() or not low <= int(text) <= high:
            raise argparse.ArgumentTypeError(f"must be a whole number from {low} to {high}, got {text!r}")
        return int(text)

    return parse


def _bus(args: argparse.Namespace, fallback: bool) -> BusChoice | None:
    """--bus, else python-can's options (-i, -c, ...); with `fallback`, else python-can's own configuration."""
    if getattr(args, "bus", None):
        return parse_bus(args.bus)
    choice = choice_from_options(vars(args))
    if choice is None and fallback:
        return python_can_default()
    return choice


def _plant_options(command: argparse.ArgumentParser) -> None:
    command.add_argument("--fmi", type=int, choices=[2, 3],
                         help="the plant FMU's FMI version, flown through fmpy's FMU2Slave or FMU3Slave "
                              "(default 2; 3 for --plant lsbus)")
    command.add_argument("--plant", choices=["fmu", "lsbus"], default="fmu",
                         help="fmu: the plain FMU and the Python rig (default); lsbus: the network FMU "
                              "SpacecraftCAN.fmu, which packs, checks and drives itself, bridged to the bus")


def _plant_fmu(args: argparse.Namespace) -> tuple[int, bool]:
    """--fmi and --plant as the FMI version and whether the plant is the network FMU (FMI 3.0 only)."""
    network = args.plant == "lsbus"
    if network and args.fmi == 2:
        raise errors.BadInputError("--plant lsbus is an FMI 3.0 network FMU (FMI-LS-BUS needs clocks): drop --fmi 2")
    return args.fmi or (3 if network else 2), network


def _fmu_build(args: argparse.Namespace, context: Context) -> int:
    if args.flight:
        from hil.flight.fmu import build_flight_fmu
        from hil.scenario import find_scenario, load_scenario

        path = find_scenario(args.flight)
        load_scenario(path)  # refused here, with the field, rather than when the FMU is instantiated
        what = f"SpacecraftFlight.fmu for {path}, the flight computer as an FMI-LS-BUS CAN network FMU"
        return _built(what, lambda announce: build_flight_fmu(path, force=args.force, announce=announce))
    from hil.plant.build import build_fmu

    fmi, network = _plant_fmu(args)
    what = "SpacecraftCAN.fmu, FMI 3.0 co-simulation with an FMI-LS-BUS CAN terminal" if network else \
        f"Spacecraft.fmu, FMI {fmi}.0 co-simulation"
    return _built(what, lambda announce: build_fmu(force=args.force, fmi=fmi, network=network, announce=announce))


def _built(what: str, build) -> int:
    """Build (or find in the cache) an FMU and print its path; stderr says which of the two it was."""
    announced = []

    def announce() -> None:
        announced.append(True)
        print(f"building {what}", file=sys.stderr)

    path = build(announce)
    if not announced:
        print(f"{what}: found in the cache (built from the same sources)", file=sys.stderr)
    print(path)
    return errors.PASSED


def _scenario(args: argparse.Namespace):
    from hil.scenario import find_scenario, load_scenario

    path = find_scenario(args.scenario)
    scenario = load_scenario(path)
    overrides: dict[str, object] = {}
    if args.duration is not None:
        overrides["duration"] = args.duration
    if args.pacing is not None:
        overrides["bus.pacing"] = args.pacing
    return (scenario.with_values(overrides, str(path)) if overrides else scenario), path


def _list(kind: str = "") -> int:
    from hil.campaign.spec import load_campaign
    from hil.scenario import library, load_scenario

    rows = [(name, load_campaign(path)[0].description if kind else load_scenario(path).description)
            for name, path in library(kind).items()]
    show("campaign library (hil campaign NAME)" if kind else "scenario library (hil run NAME)",
         [Column("name", right=False), "description"], rows)
    return errors.PASSED


def _run(args: argparse.Namespace, context: Context) -> int:
    if args.list:
        return _list()
    if not args.scenario:
        raise errors.BadInputError("hil run: give a scenario file or library name (or --list)")
    from hil.report import Plotter

    plotter = Plotter()  # first: it imports matplotlib on the other core while this process imports the bench
    try:
        from hil.outdir import claimed
        from hil.plant.build import build_fmu
        from hil.plots import write_report
        from hil.runner import run_scenario

        scenario, path = _scenario(args)
        fmi, network = _plant_fmu(args)
        live = _live(args, scenario.bus.pacing)
        out = Path(args.out or Path("runs") / scenario.name)
        context.error_dir = out
        with claimed(out) as run_dir:
            context.left = lambda: _run_left(run_dir)
            with progress_display() as bar:
                task = bar.add_task(scenario.name, total=scenario.cycles)
                result = run_scenario(scenario, run_dir.staging, bus=_bus(args, fallback=args.external),
                                      external=args.external, source=path, log_path=run_dir.partial_log,
                                      progress=lambda k, n: bar.update(task, completed=k), live=live,
                                      speed=args.speed or 1.0, fmu=build_fmu(fmi=fmi, network=network))
            write_report(result, scenario, run_dir.staging, plotter=plotter)
            _print_run(result, scenario.name)  # while the plots are drawn
            plotter.finish()
            run_dir.commit()
    finally:
        plotter.close()
    print(f"wrote {out / 'run.mcap'}, {out / 'summary.json'} and plots in {out}")
    return errors.PASSED if result.summary["passed"] else errors.FAILED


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


TIMING_ROWS = {"firmware_step_ms": "control step, thread CPU (ms)", "firmware_step_wall_ms": "control step, wall (ms)",
               "command_latency_ms_p50_p99_max": "command latency (ms)",
               "cycle_jitter_ms_p50_p99_max": "cycle jitter (ms)"}


def _print_run(result, name: str) -> None:
    summary = result.summary
    rows = [(key, value) for key, value in summary.items()
            if key not in ("failures", "rejected_by_reason", "passed", "status", *TIMING_ROWS)]
    show(f"{name}: {summary['status'].upper()}", ["quantity", Column("value")], rows)
    if any(value is None for _, value in rows):
        print("-: not measured in this run")
    _print_timing(summary)
    for t, who, text in result.events:
        print(f"t={t:.3f} s [{who}] {text}")
    for failure in summary["failures"]:
        print(f"FAIL: {failure}")


def _print_timing(summary: dict) -> None:
    """The flight computer's step times beside the rig's latency and jitter (the real-time figures)."""
    budget = summary.get("firmware_step_budget_ms")
    misses = f", {summary['deadline_misses']} deadline misses" if "deadline_misses" in summary else ""
    rows = [(label, *summary[key]) for key, label in TIMING_ROWS.items() if summary.get(key)]
    show(f"timing: step budget {cell(budget)} ms, {summary.get('firmware_overruns', 0)} overruns{misses}",
         ["quantity", Column("p50"), Column("p99"), Column("max")], rows, digits=4)


SUITE_UNITS = ("angle, rate: the terminal errors (rad, rad/s); torque: the peak wheel torque (N m); step: the "
               "longest control step (ms); wall: the run's wall time (s); -: not measured")


def _suite(args: argparse.Namespace, context: Context) -> int:
    from rich.console import Console

    from hil.outdir import check_output_dir, check_output_file
    from hil.plant.build import build_fmu
    from hil.report import write_atomically
    from hil.suite import PASS, exit_code, junit_xml, run_suite, scenario_files

    files = scenario_files([Path(p) for p in args.paths])
    fmi, network = _plant_fmu(args)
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

        verdicts = run_suite(files, out, bus=_bus(args, fallback=False), started=started,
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
                     s.get("max_wheel_torque_nm"), step[2] if step else None, v.wall_time_s))
    show(f"{plural(len(verdicts), 'scenario')}: {passed} passed",
         [Column("scenario", right=False), Column("verdict", right=False), *map(Column, ("angle", "rate", "torque",
                                                                                        "step", "wall"))],
         rows, digits=3)
    for v in verdicts:
        if v.message:
            print(f"{v.status.upper()} {v.name}: {v.message}")
    if args.junit:
        write_atomically(Path(args.junit), junit_xml(verdicts).encode())
        print(f"wrote {args.junit}")
    print(f"runs in {out}")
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


def _campaign(args: argparse.Namespace, context: Context) -> int:
    if args.list:
        return _list("campaigns")
    if args.target[:1] == ["rerun"]:
        return _rerun(args, context)
    if args.target[:1] == ["worst"]:
        return _worst(args, context)
    if args.target[:1] == ["plot"]:
        return _plot(args, context)
    if len(args.target) != 1:
        raise errors.BadInputError("hil campaign: give one campaign file or library name (or rerun DIR CASE, "
                                   "worst DIR KEY, plot DIR X Y)")
    from hil.campaign.runner import run_campaign
    from hil.campaign.spec import load_campaign

    campaign, _, _ = load_campaign(args.target[0])
    out = Path(args.out or Path("runs") / campaign.name)
    context.error_dir = out
    context.left = lambda: _campaign_left(out, args.target[0])
    with progress_display() as bar:
        task = bar.add_task(campaign.name, total=campaign.runs)

        def progress(done: int, total: int, bad: int) -> None:
            bar.update(task, completed=done, description=f"{campaign.name} ({bad} not passed so far)")

        result = run_campaign(args.target[0], out, workers=args.workers, scheduler=args.scheduler,
                              resume=args.resume, bus=args.bus, progress=progress,
                              announce=lambda link: bar.console.print(f"Dask dashboard: {link}"))
    print_campaign_summary(result.summary)
    print(f"wrote {out / 'results.parquet'}, {out / 'campaign.json'} and plots in {out}")
    return errors.PASSED if result.summary["passed"] else errors.FAILED


def _campaign_left(out: Path, target: str) -> str:
    from hil.campaign.results import JOURNAL, read_journal

    finished = len(read_journal(out / JOURNAL))
    if not finished:
        return "no case had finished"
    return (f"the {finished} finished cases are in {out / JOURNAL}; `hil campaign {target} --out {out} --resume` "
            "flies the rest")


CAMPAIGN_LABELS = {"terminal_attitude_error_rad": "attitude error (rad)",
                   "terminal_rate_error_rad_s": "rate error (rad/s)", "max_wheel_torque_nm": "peak torque (N m)",
                   "max_wheel_speed_rad_s": "peak wheel speed (rad/s)", "arrival_time_s": "arrival time (s)"}


def print_campaign_summary(summary: dict) -> None:
    """A campaign's verdict and percentiles as a table that keeps every number whole at any width."""
    low, high = summary["success_rate_95"]
    title = (f"campaign {summary['campaign']}: {summary['status'].upper()}: {summary['passed_cases']} passed, "
             f"{summary['failed_cases']} failed, {summary['error_cases']} errors of {summary['finished']}; "
             f"success rate {cell(summary['success_rate'])} (95 % {low:.4f} to {high:.4f})")
    columns = ("p50", "p90", "p99", "max", "missing")
    rows = [(CAMPAIGN_LABELS.get(key, key), *(spread[c] for c in columns))
            for key, spread in summary["percentiles"].items()]
    show(title, ["quantity", *map(Column, columns)], rows, digits=4)
    for failure in summary["failures"]:
        print(f"FAIL: {failure}")


def _worst(args: argparse.Namespace, context: Context) -> int:
    from hil.campaign import exploration

    if len(args.target) != 3:
        raise errors.BadInputError("hil campaign worst: give the campaign's directory and a key (-n N cases)")
    directory = Path(args.target[1])
    rows = exploration.load_rows(directory)
    key = exploration.checked(args.target[2], rows, "hil campaign worst:")
    cases = exploration.worst(rows, key, args.n)
    which = f"the {plural(len(cases), 'worst case')}" if len(cases) == args.n else \
        f"all {plural(len(cases), 'case')} with a {key}"
    show(f"{which} of {directory} by {key} ({exploration.unit(key)}), largest first",
         [Column("case"), Column(key), Column("status", right=False)],
         [(row["case"], row[key], row.get("status")) for row in cases])
    for row in cases:  # whole lines, to copy: a table cell would fold them at the terminal's width
        print(f"hil campaign rerun {directory} {row['case']}")
    return errors.PASSED


def _plot(args: argparse.Namespace, context: Context) -> int:
    from hil.campaign import exploration
    from hil.outdir import check_output_file

    if len(args.target) != 4:
        raise errors.BadInputError("hil campaign plot: give the campaign's directory, X and Y (--color Z)")
    directory = Path(args.target[1])
    rows = exploration.load_rows(directory)
    x, y = (exploration.checked(c, rows, f"hil campaign plot: {axis}") for axis, c in zip("XY", args.target[2:]))
    color = None if args.color is None else exploration.checked(args.color, rows, "hil campaign plot: --color")
    path = Path(args.out) if args.out else directory / f"plot_{x}_{y}.png".replace("[", "_").replace("]", "")
    check_output_file(path, "the plot")
    exploration.write_scatter(rows, x, y, color, f"campaign {exploration.campaign_name(directory)}: {y} against {x}, "
                                                 f"{plural(len(rows), 'case')}", path)
    print(f"wrote {path}")
    return errors.PASSED


def _rerun(args: argparse.Namespace, context: Context) -> int:
    if len(args.target) != 3 or not args.target[2].isdigit():
        raise errors.BadInputError("hil campaign rerun: give the campaign's directory and a case number")
    if args.workers or args.scheduler or args.resume or args.bus:
        raise errors.BadInputError("hil campaign rerun: a case runs alone, as the campaign ran it "
                                   "(no --workers, --scheduler, --resume or --bus)")
    from hil.campaign.runner import rerun_case

    directory, k = Path(args.target[1]), int(args.target[2])
    out = Path(args.out or directory / "rerun" / f"{k:05d}")
    context.error_dir = out
    with progress_display() as bar:
        task = bar.add_task(f"case {k}", total=None)
        result, differences, machine = rerun_case(directory, k, out,
                                                  progress=lambda done, n: bar.update(task, completed=done, total=n))
    _print_run(result, f"case {k}")
    if differences:
        raise errors.BenchError(f"case {k} did not reproduce the campaign's row: {', '.join(differences)} differ")
    print(f"case {k} reproduces the campaign's row (timing left out); its run is in {out}")
    if machine:
        print(f"the campaign failed case {k} on the machine's timing, which this run did not: {'; '.join(machine)}")
    return errors.PASSED if result.summary["passed"] else errors.FAILED


def _autopilot(args: argparse.Namespace, context: Context) -> int:
    from hil.flight.process import serve_autopilot
    from hil.scenario import find_scenario, load_scenario
    from hil.topology import bus_config

    choice = _bus(args, fallback=True)
    assert choice is not None
    with bus_config(choice) as config:
        stopped_by = serve_autopilot(load_scenario(find_scenario(args.scenario)), config)
    if stopped_by == signal.SIGINT:
        return _stopped(context, "interrupted", errors.INTERRUPTED)
    if stopped_by == signal.SIGTERM:
        return _stopped(context, "terminated", errors.TERMINATED)
    return errors.PASSED


def _read_log(path: str, keep_frames: bool = True, keep_truth: bool = False):
    from hil.log.reader import read_run

    return read_run(path, keep_frames=keep_frames, keep_truth=keep_truth)


def _damaged(log, done: str = "") -> int:
    """Work done on what was intact still reports the damage, in one line: exit 2."""
    if log.complete:
        return errors.PASSED
    done = done or f"what was whole before that was used: {log.frame_count} frames"
    print(f"hil: {log.path} is damaged or cut short ({log.problem}); {done}", file=sys.stderr)
    return errors.BAD_INPUT


def _replay(args: argparse.Namespace, context: Context) -> int:
    from hil.icd.bus import close_bus, open_bus
    from hil.log.replay import play
    from hil.topology import bus_config

    if args.live is not None:
        return _replay_live(args, context)
    if args.out and not args.check_firmware:
        raise errors.BadInputError("--out keeps the log of a --check-firmware replay; a replay onto a bus writes "
                                   "nothing")
    if args.check_firmware:
        return _check_firmware(args)
    log = _read_log(args.log)
    choice = _bus(args, fallback=True)
    assert choice is not None
    from hil.icd.database import sender_of

    frames = [f for f in log.frames if args.sender is None or sender_of(f.arbitration_id) == args.sender]
    speed = None if args.as_fast_as_possible else args.speed
    with bus_config(choice) as config:
        bus = open_bus(config)
        try:
            with progress_display() as bar:
                task = bar.add_task("replaying", total=len(frames))
                sent = play(frames, bus, speed, progress=lambda n: bar.update(task, completed=n))
        finally:
            close_bus(bus)
    print(f"replayed {sent} frames onto {choice}")
    return _damaged(log)


def _check_firmware(args: argparse.Namespace) -> int:
    """Feed a recording's inputs to a fresh autopilot; with --out, keep its frames as OUT/run.mcap, only in
    a directory that holds no run (never over the recording or another run's log)."""
    from hil.flight.regression import check_firmware, replayed_log
    from hil.outdir import RUN_LOG, check_output_dir, locked, refuse_another_run
    from hil.report import write_atomically

    out = Path(args.out) if args.out else None
    if out is not None:
        refuse_another_run(out, "the firmware check's log")
        check_output_dir(out, "the firmware check's log")
    log = _read_log(args.log, keep_truth=out is not None)
    if out is not None and not log.complete:
        return _damaged(log, "nothing was checked or written")
    on_bus: list | None = [] if out is not None else None
    compared, difference = check_firmware(log, on_bus)
    if on_bus is not None and out is not None:
        with locked(out, what="the firmware check's log") as folder:
            write_atomically(folder / RUN_LOG, replayed_log(log, on_bus))
        print(f"wrote the check's frames to {out / RUN_LOG} (`hil compare {args.log} {out / RUN_LOG}`)")
    if difference:
        print(f"FAIL: {difference} ({compared} autopilot frames matched before it)")
        return errors.FAILED if log.complete else _damaged(log)
    if not log.complete:
        print(f"the {compared} autopilot frames before the damage equal the recording; the rest is not checked")
        return _damaged(log)
    kept = "" if out is not None else " (the check's frames are not kept: --out DIR keeps them as DIR/run.mcap)"
    print(f"PASS: all {compared} autopilot frames equal the recording, bit for bit{kept}")
    return errors.PASSED


def _replay_live(args: argparse.Namespace, context: Context) -> int:
    from hil.log.live import LiveServer, address, channels_of, check_free, recorded, serve_log

    if args.check_firmware or args.sender or args.as_fast_as_possible:
        raise errors.BadInputError("--live serves the whole log at its pace (--speed): not with --check-firmware, "
                                   "--sender or --as-fast-as-possible")
    log = _read_log(args.log, keep_frames=False)  # refused here if it is not a log
    host, port = address(args.live)
    check_free(host, port)
    server = LiveServer(host, port)
    print(f"live view on ws://{host}:{port} (Foxglove: Open connection, Foxglove WebSocket), {args.speed:g} x "
          "the recorded pace, from the moment a client subscribes", file=sys.stderr)
    try:
        for channel in channels_of(Path(args.log)):
            server.advertise(*channel)
        server.wait_for_viewer()  # a replay waits for its viewer (Ctrl-C stops the wait)
        with progress_display() as bar:
            task = bar.add_task("serving", total=None)
            sent = serve_log(recorded(Path(args.log)), server, args.speed,
                             progress=lambda n: bar.update(task, completed=n))
    finally:
        server.stop()
    print(f"served {sent} messages of {args.log} on ws://{host}:{port}")
    return _damaged(log)


def _inspect(args: argparse.Namespace, context: Context) -> int:
    import json

    from hil.inspection import describe

    log = _read_log(args.log, keep_frames=False)  # one pass, the frames counted, not kept
    facts = describe(log)
    if args.json:
        print(json.dumps(facts, indent=2))
    else:
        _print_inspection(facts)
    return _damaged(log)


def _print_inspection(facts: dict) -> None:
    from hil.inspection import FRAME_TIMES

    durations = (f"{facts['simulated_duration_s']:.3f} s simulated in " if facts["simulated_duration_s"] is not None
                 else "") + f"{facts['wall_duration_s']:.3f} s of " + \
        ("frame timestamps" if facts["time_base"] == FRAME_TIMES else "wall clock")
    show(f"{facts['file']}: {durations}, {'complete' if facts['complete'] else 'cut short'}",
         [Column("topic", right=False), Column("messages")], facts["topics"].items())
    load = f"{facts['bus_load_percent']:.2f} %"
    rows: list[tuple[str, object]] = [
        ("time base of the log", facts["time_base"]), ("frames", facts["frames"]),
        *((f"frames from {k}", v) for k, v in facts["frames_by_sender"].items()),
        ("rejected by the autopilot", facts["frames_rejected_by_the_autopilot"]),
        ("rejected by the rig", facts["frames_rejected_by_the_rig"]),
        (f"bus load at {facts['bitrate'] / 1e6:g} Mbit/s (worst-case stuffing)", load),
        *facts["metadata"].items(),
        *((f"attachment {n}", f"{a['bytes']} bytes, {a['media_type']}") for n, a in facts["attachments"].items())]
    show("run", ["quantity", Column("value")], rows)


def _export(args: argparse.Namespace, context: Context) -> int:
    from hil.log.export import export, export_target
    from hil.outdir import check_output_file

    target, fmt = export_target(Path(args.log), args.format, Path(args.out) if args.out else None)
    check_output_file(target, "the export")
    log = _read_log(args.log)
    if not log.complete:
        return _damaged(log, "nothing was exported")
    export(log, target, fmt, args.channel)
    print(f"wrote {plural(log.frame_count, 'frame')} to {target}")
    return errors.PASSED


def _compare(args: argparse.Namespace, context: Context) -> int:
    from rich.console import Console

    from hil import comparison
    from hil.outdir import check_output_dir

    atol = comparison.tolerances(args.atol)
    if not args.rtol >= 0:
        raise errors.BadInputError(f"--rtol {args.rtol}: a tolerance is a number >= 0")
    if args.out:
        check_output_dir(Path(args.out), "the overlay plots")
    a, b = comparison.load(args.a), comparison.load(args.b)
    for side, run in (("A", a), ("B", b)):
        if not run.log.complete:
            raise errors.BadInputError(f"{side}: {run.log.path} is damaged or cut short ({run.log.problem}): "
                                       "a comparison needs two whole logs")
    console = Console()
    console.print(f"A: {a.name}\nB: {b.name}", highlight=False)
    differences = []
    if a.summary is not None and b.summary is not None:
        differences = comparison.summary_differences(a.summary, b.summary, atol, args.rtol)
        _difference_table("summaries: the keys that differ", [d for d in differences if d.compared])
        _difference_table("not compared (the machine's numbers, or what a run could not measure)",
                          [d for d in differences if not d.compared])
        if not differences:
            console.print("summaries: the same")
    else:
        console.print("summaries: not compared (a summary.json is missing beside a log)")
    first = comparison.first_frame_difference(a.log, b.log)
    if first is None:
        console.print(f"frames: the same, {len(comparison.compared_frames(a.log))} of them (AP_TIMING left out: "
                      "it measures the machine)")
    else:
        console.print(f"frames: the first that differs is number {first.index + 1} (AP_TIMING left out; times "
                      f"from each log's first frame)\n"
                      f"  A: {comparison.describe_frame(first.a, comparison.start_time(a.log))}\n"
                      f"  B: {comparison.describe_frame(first.b, comparison.start_time(b.log))}",
                      highlight=False)
    if args.out and a.log.truth and b.log.truth:
        from hil.plots import write_overlay_plots

        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        paths = write_overlay_plots([("A", a.name, a.log.truth), ("B", b.name, b.log.truth)], out)
        console.print(f"wrote {len(paths)} overlay plots in {out}")
    agree = first is None and not any(d.compared for d in differences)
    console.print("AGREE" if agree else "DIFFER")
    return errors.PASSED if agree else errors.FAILED


def _difference_table(title: str, differences: list) -> None:
    from hil.comparison import both_numbers

    if not differences:
        return
    rows = [(d.key + (f" ({d.unit})" if d.unit else ""), d.a, d.b,
             d.b - d.a if both_numbers(d.a, d.b) else None) for d in differences]
    show(title, ["key (unit)", Column("A"), Column("B"), Column("B - A")], rows, digits=9)


def _bus_options(command: argparse.ArgumentParser, what: str) -> None:
    command.add_argument("--bus", help=f"{what}: virtual, processes, or INTERFACE:CHANNEL (e.g. socketcan:vcan0); "
                                       "or python-can's own options below")
    can.cli.add_bus_arguments(command, group_title="python-can bus options (instead of --bus)")


def parser() -> argparse.ArgumentParser:
    from hil import __version__

    top = Parser(prog="hil", description="Spacecraft slew HIL bench",
                                  epilog="exit codes: 0 passed, 1 a criterion failed, 2 bad input, 3 internal error, "
                                         "130 interrupted, 143 terminated")
    top.add_argument("--version", action="version", version=f"hil {__version__}")
    top.add_argument("-v", "--verbose", action="count", default=0, help="log more (-v info, -vv debug)")
    commands = top.add_subparsers(dest="command", required=True)
    fmu = commands.add_parser("fmu", help="the plant FMU").add_subparsers(dest="fmu_command", required=True)
    build = fmu.add_parser("build", help="build Spacecraft.fmu (cached) and print its path")
    build.add_argument("--force", action="store_true", help="rebuild even if the sources did not change")
    build.add_argument("--fmi", type=int, choices=[2, 3], help="the FMI version (default 2; 3 for --plant lsbus)")
    build.add_argument("--plant", choices=["fmu", "lsbus"], default="fmu",
                       help="fmu: Spacecraft.fmu (default); lsbus: SpacecraftCAN.fmu, the plant as an FMI-LS-BUS "
                            "CAN network FMU")
    build.add_argument("--flight", metavar="SCENARIO",
                       help="build SpacecraftFlight.fmu instead: the flight computer as an FMI-LS-BUS CAN network FMU, "
                            "configured for this scenario (file or library name); it runs the bench's Python flight "
                            "software in the importing Python process")
    build.set_defaults(run=_fmu_build)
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
        _bus_options(command, "where the frames go (default: the scenario's bus.mode; for rig, python-can's "
                              "configuration)")
        command.add_argument("--pacing", choices=["lockstep", "realtime"], help="overrides the scenario's bus.pacing")
        command.add_argument("--duration", type=_number(1e-6, 1e7), help="seconds to run (overrides the scenario)")
        _plant_options(command)
        command.add_argument("--live", nargs="?", const=LIVE_DEFAULT, metavar="HOST:PORT",
                             help=f"serve the run's log as it is written to Foxglove (default {LIVE_DEFAULT})")
        command.add_argument("--speed", type=_number(1e-3, 1e3), help="with --live, a lock-step run paced to this "
                                                                      "many times real time (default 1)")
    suite = commands.add_parser("suite", help="run scenario files (a directory: its *.toml) one after another; "
                                              "a verdict table and JUnit XML")
    suite.add_argument("paths", nargs="*", default=[str(_library_dir())],
                       help="scenario files or directories (default: the scenario library)")
    suite.add_argument("--out", default="runs", help="each run goes to OUT/NAME (default runs)")
    suite.add_argument("--junit", help="write a JUnit XML report here")
    suite.add_argument("--pacing", choices=["lockstep", "realtime"], help="overrides every scenario's bus.pacing")
    _plant_options(suite)
    _bus_options(suite, "where the frames go (default: each scenario's bus.mode)")
    suite.set_defaults(run=_suite)
    campaign = commands.add_parser(
        "campaign", help="a Monte Carlo campaign: dispersed cases through the bench, on a Dask cluster",
        usage="hil campaign CAMPAIGN [--out DIR] [--workers N | --scheduler ADDRESS] [--resume] [--bus MODE]\n"
              "       hil campaign rerun DIR CASE [--out OUT]\n       hil campaign worst DIR KEY [-n N]\n"
              "       hil campaign plot DIR X Y [--color Z] [--out PNG]\n       hil campaign --list")
    campaign.add_argument("target", nargs="*", metavar="CAMPAIGN | rerun DIR CASE",
                          help="a campaign file or library name; or `rerun`, a campaign's directory and a case")
    campaign.add_argument("--list", action="store_true", help="list the campaign library")
    campaign.add_argument("--out", help="output directory (default runs/NAME; for rerun DIR/rerun/CASE)")
    campaign.add_argument("--workers", type=_count(1, 4096), help="worker processes of the local cluster "
                                                                 "(default one per core)")
    campaign.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask cluster, e.g. tcp://HOST:8786")
    campaign.add_argument("--resume", action="store_true", help="run only the cases DIR does not hold yet")
    campaign.add_argument("--bus", help="every case's bus: virtual (default), processes, INTERFACE:CHANNEL")
    campaign.add_argument("-n", type=_count(1, 1_000_000), default=10, help="worst: how many cases (default 10)")
    campaign.add_argument("--color", metavar="Z", help="plot: the column that colours the points")
    campaign.set_defaults(run=_campaign)
    autopilot = commands.add_parser("autopilot", help="the emulated flight computer alone, on a bus")
    autopilot.add_argument("scenario", help="scenario file or library name (the firmware's configuration)")
    _bus_options(autopilot, "the bus to serve on (default: python-can's configuration)")
    autopilot.set_defaults(run=_autopilot)
    replay = commands.add_parser("replay", help="play a run.mcap onto a bus, or re-check the firmware against it")
    replay.add_argument("log", help="run.mcap")
    _bus_options(replay, "the bus to play onto (default: python-can's configuration)")
    pace = replay.add_mutually_exclusive_group()
    pace.add_argument("--speed", type=_number(1e-3, 1e6), default=1.0, help="time scale (2 = twice as fast)")
    pace.add_argument("--as-fast-as-possible", action="store_true")
    replay.add_argument("--sender", choices=["RIG", "AUTOPILOT", "unknown"], help="only this node's frames")
    replay.add_argument("--live", nargs="?", const=LIVE_DEFAULT, metavar="HOST:PORT",
                        help=f"serve the whole log to Foxglove at its recorded pace instead (default {LIVE_DEFAULT})")
    replay.add_argument("--check-firmware", action="store_true",
                        help="feed the recorded inputs to a fresh autopilot; compare its frames bit for bit")
    replay.add_argument("--out", metavar="DIR", help="with --check-firmware: write the check's frames to "
                                                     "DIR/run.mcap, for `hil compare`")
    replay.set_defaults(run=_replay)
    inspect = commands.add_parser("inspect", help="topics, counts, durations, rejected frames, bus load of a log")
    inspect.add_argument("log")
    inspect.add_argument("--json", action="store_true", help="the same facts as JSON, whole")
    inspect.set_defaults(run=_inspect)
    compare = commands.add_parser("compare", help="two runs side by side: summaries, the first frame that "
                                                  "differs, overlay plots; exit 0 when they agree, 1 when not")
    compare.add_argument("a", help="a run's directory (run.mcap, summary.json) or a log")
    compare.add_argument("b", help="the other")
    compare.add_argument("--atol", action="append", default=[], metavar="KEY=VALUE",
                         help="a summary key's absolute tolerance, in its unit (repeatable; default 0: the same)")
    compare.add_argument("--rtol", type=float, default=0.0, help="relative tolerance on every summary number")
    compare.add_argument("--out", help="directory for the overlay plots of Figs. D1-D3 and the wheel speeds")
    compare.set_defaults(run=_compare)
    export = commands.add_parser("export", help="write the frames of a log in another format, through python-can")
    export.add_argument("log")
    export.add_argument("--format", help="asc, blf, csv, db, log, trc, txt, ... (default: the suffix of --out)")
    export.add_argument("--out", help="output file (default: beside the log, with the format's suffix)")
    export.add_argument("--channel", type=int, default=1, help="the channel number ASC, BLF and TRC files get "
                                                                 "(default 1)")
    export.set_defaults(run=_export)
    return top


def _library_dir() -> Path:
    from importlib.resources import files

    return Path(str(files("hil.scenarios")))


def _internal_error(context: Context, error: BaseException) -> int:
    folder = context.error_dir
    try:
        Path(folder).mkdir(parents=True, exist_ok=True)  # type: ignore[arg-type]
        path = Path(tempfile.mkstemp(dir=folder, prefix="hil-error-", suffix=".txt")[1])
    except (OSError, TypeError):
        path = Path(tempfile.mkstemp(prefix="hil-error-", suffix=".txt")[1])
    path.write_text(traceback.format_exc())
    print(f"hil: internal error: {type(error).__name__}: {str(error).splitlines()[0] if str(error) else ''} "
          f"(the traceback is in {path})", file=sys.stderr)
    return errors.INTERNAL_ERROR


def _stopped(context: Context, how: str, code: int) -> int:
    """One line for a command stopped by a signal: what it leaves, where the command says (`context.left`)."""
    left = context.left
    print(f"hil: {how}" + (f"; {left()}" if left else ""), file=sys.stderr)
    return code


def _run_left(run_dir) -> str:
    log = run_dir.partial_log
    recorded = f"what was recorded is in {log}" if log.exists() else "nothing was recorded"
    if run_dir.earlier:
        return f"{recorded}; an earlier run's results in {run_dir.path} are as they were"
    return f"{recorded}; {run_dir.path} held no earlier results"


def command() -> int:
    """The `hil` command as a process: main(), then the process ends with its objects frozen, so that the
    interpreter's shutdown collections do not walk all of them (0.09 s after a run)."""
    code = main()
    gc.freeze()
    return code


def main(argv: list[str] | None = None) -> int:
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return _main(argv)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _main(argv: list[str] | None) -> int:
    context = Context()
    try:
        args = parser().parse_args(argv)
        logging.basicConfig(level=(logging.WARNING, logging.INFO, logging.DEBUG)[min(args.verbose, 2)],
                            format="%(levelname)s %(name)s: %(message)s")
        if not args.verbose:  # python-can warns of every driver library it lacks; the bench says what matters
            logging.getLogger("can").setLevel(logging.ERROR)
        return args.run(args, context)
    except errors.BadInputError as error:
        print(error if isinstance(error, UsageError) else f"hil: {error}", file=sys.stderr)
        return errors.BAD_INPUT
    except KeyboardInterrupt:
        return _stopped(context, "interrupted", errors.INTERRUPTED)
    except Terminated:
        return _stopped(context, "terminated", errors.TERMINATED)
    except OSError as error:
        if error.filename is None:
            return _internal_error(context, error)
        print(f"hil: {error.strerror or error}: {error.filename}", file=sys.stderr)  # a file it was pointed at
        return errors.BAD_INPUT
    except Exception as error:  # the bench could not finish (BenchError), or a bug: the story is in the file
        return _internal_error(context, error)


if __name__ == "__main__":
    sys.exit(main())
