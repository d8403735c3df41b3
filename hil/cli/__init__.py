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
from pathlib import Path

import can.cli

from hil import errors
from hil.cli.progress import progress_display
from hil.icd.bus import BusChoice, choice_from_options, parse_bus, python_can_default
from hil.log.live import DEFAULT as LIVE_DEFAULT

log = logging.getLogger("hil")


class Terminated(BaseException):
    """SIGTERM: unwinds like Ctrl-C, so every run finishes its log and stops its helper processes."""


def _terminate(signum: int, frame: object) -> None:
    raise Terminated


class Parser(argparse.ArgumentParser):
    """Usage mistakes are bad input like any other: one line, exit 2."""

    def error(self, message: str) -> typing.NoReturn:
        raise errors.BadInputError(f"{self.prog}: {message} (see {self.prog} --help)")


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


def _shown(value: object, digits: int = 6) -> str:
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    if isinstance(value, list):
        return "[" + ", ".join(_shown(v, digits) for v in value) + "]"
    return str(value)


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


def _fmu_build(args: argparse.Namespace) -> int:
    if args.flight:
        from hil.flight.fmu import build_flight_fmu
        from hil.scenario import find_scenario, load_scenario

        path = find_scenario(args.flight)
        load_scenario(path)  # refused here, with the field, rather than when the FMU is instantiated
        print(f"building SpacecraftFlight.fmu for {path}: the flight computer as an FMI-LS-BUS CAN network FMU "
              "(cached)", file=sys.stderr)
        print(build_flight_fmu(path, force=args.force))
        return errors.PASSED
    from hil.plant.build import build_fmu

    fmi, network = _plant_fmu(args)
    what = "SpacecraftCAN.fmu, FMI 3.0 co-simulation with an FMI-LS-BUS CAN terminal" if network else \
        f"Spacecraft.fmu, FMI {fmi}.0 co-simulation"
    print(f"building {what} (cached by source hash)", file=sys.stderr)
    print(build_fmu(force=args.force, fmi=fmi, network=network))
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
    from rich.console import Console
    from rich.table import Table

    from hil.campaign.spec import load_campaign
    from hil.scenario import library, load_scenario

    table = Table(title="campaign library (hil campaign NAME)" if kind else "scenario library (hil run NAME)")
    table.add_column("name", no_wrap=True)
    table.add_column("description")
    for name, path in library(kind).items():
        table.add_row(name, load_campaign(path)[0].description if kind else load_scenario(path).description)
    Console().print(table)
    return errors.PASSED


def _run(args: argparse.Namespace) -> int:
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
        args.error_dir = out
        with claimed(out) as run_dir:
            args.left = lambda: _run_left(run_dir)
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


def _print_run(result, name: str) -> None:
    from rich.console import Console
    from rich.table import Table

    summary = result.summary
    table = Table(title=f"{name}: {summary['status'].upper()}")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    timing = {"firmware_step_ms": "control step, thread CPU (ms)", "firmware_step_wall_ms": "control step, wall (ms)",
              "command_latency_ms_p50_p99_max": "command latency (ms)",
              "cycle_jitter_ms_p50_p99_max": "cycle jitter (ms)"}
    for key, value in summary.items():
        if key not in ("failures", "rejected_by_reason", "passed", "status", *timing):
            table.add_row(key, _shown(value))
    Console().print(table)
    _print_timing(summary, timing)
    for t, who, text in result.events:
        print(f"t={t:.3f} s [{who}] {text}")
    for failure in summary["failures"]:
        print(f"FAIL: {failure}")


def _print_timing(summary: dict, rows: dict[str, str]) -> None:
    """The flight computer's step times beside the rig's latency and jitter (the real-time figures)."""
    from rich.console import Console
    from rich.table import Table

    budget = summary.get("firmware_step_budget_ms")
    table = Table(title=f"timing: step budget {_shown(budget)} ms, {summary.get('firmware_overruns', 0)} overruns"
                        + (f", {summary['deadline_misses']} deadline misses" if "deadline_misses" in summary else ""))
    table.add_column("quantity", overflow="fold")
    for column in ("p50", "p99", "max"):
        table.add_column(column, justify="right", no_wrap=True)
    for key, label in rows.items():
        if summary.get(key):
            table.add_row(label, *(_shown(v, 4) for v in summary[key]))
    Console().print(table)


def _suite(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    from hil.plant.build import build_fmu
    from hil.report import write_atomically
    from hil.suite import PASS, exit_code, junit_xml, run_suite, scenario_files

    files = scenario_files([Path(p) for p in args.paths])
    fmi, network = _plant_fmu(args)
    out = Path(args.out)
    args.error_dir = out
    with progress_display() as bar:
        suite = bar.add_task("suite", total=len(files))
        run = bar.add_task("", total=1)

        def started(index: int, name: str, cycles: int) -> None:
            bar.update(suite, completed=index)
            bar.reset(run, total=cycles, description=name)

        verdicts = run_suite(files, out, bus=_bus(args, fallback=False), started=started,
                             progress=lambda k, n: bar.update(run, completed=k), pacing=args.pacing,
                             fmu=build_fmu(fmi=fmi, network=network))
    table = Table(title=f"{len(verdicts)} scenarios: {sum(v.status == PASS for v in verdicts)} passed")
    table.add_column("scenario", no_wrap=True)
    table.add_column("verdict")
    for column in ("angle err rad", "rate err rad/s", "peak torque N m", "step max ms", "wall s"):
        table.add_column(column, justify="right")
    for v in verdicts:
        s = v.summary or {}
        step = s.get("firmware_step_ms")
        table.add_row(v.name, v.status.upper(), *(f"{s[k]:.3g}" if s.get(k) is not None else "-" for k in (
            "terminal_attitude_error_rad", "terminal_rate_error_rad_s", "max_wheel_torque_nm")),
            f"{step[2]:.3g}" if step else "-", f"{v.wall_time_s:.2f}")
    Console().print(table)
    for v in verdicts:
        if v.message:
            print(f"{v.status.upper()} {v.name}: {v.message}")
    if args.junit:
        write_atomically(Path(args.junit), junit_xml(verdicts).encode())
        print(f"wrote {args.junit}")
    print(f"runs in {out}")
    return exit_code(verdicts)


def _campaign(args: argparse.Namespace) -> int:
    if args.list:
        return _list("campaigns")
    if args.target[:1] == ["rerun"]:
        return _rerun(args)
    if args.target[:1] == ["worst"]:
        return _worst(args)
    if args.target[:1] == ["plot"]:
        return _plot(args)
    if len(args.target) != 1:
        raise errors.BadInputError("hil campaign: give one campaign file or library name (or rerun DIR CASE, "
                                   "worst DIR KEY, plot DIR X Y)")
    from hil.campaign.runner import run_campaign
    from hil.campaign.spec import load_campaign

    campaign, _, _ = load_campaign(args.target[0])
    out = Path(args.out or Path("runs") / campaign.name)
    args.error_dir = out
    args.left = lambda: _campaign_left(out, args.target[0])
    with progress_display() as bar:
        task = bar.add_task(campaign.name, total=campaign.runs)

        def progress(done: int, total: int, bad: int) -> None:
            bar.update(task, completed=done, description=f"{campaign.name}: {bad} not passed")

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


def print_campaign_summary(summary: dict) -> None:
    """A campaign's verdict and percentiles as a table that keeps every number whole at any width."""
    from rich.console import Console
    from rich.table import Table

    low, high = summary["success_rate_95"]
    rate = summary["success_rate"]
    table = Table(title=f"campaign {summary['campaign']}: {summary['status'].upper()}: "
                        f"{summary['passed_cases']} passed, {summary['failed_cases']} failed, "
                        f"{summary['error_cases']} errors of {summary['finished']}; success rate "
                        f"{_shown(rate)} (95 % {low:.4f} to {high:.4f})")
    table.add_column("quantity", overflow="fold")  # the label wraps, so that no number is ever cut short
    for column in ("p50", "p90", "p99", "max", "missing"):
        table.add_column(column, justify="right", no_wrap=True)
    labels = {"terminal_attitude_error_rad": "attitude error (rad)", "terminal_rate_error_rad_s": "rate error (rad/s)",
              "max_wheel_torque_nm": "peak torque (N m)", "max_wheel_speed_rad_s": "peak wheel speed (rad/s)",
              "arrival_time_s": "arrival time (s)"}
    for key, spread in summary["percentiles"].items():
        table.add_row(labels.get(key, key), *(_shown(spread[c], 4) if spread[c] is not None else "-"
                                              for c in ("p50", "p90", "p99", "max", "missing")))
    Console().print(table)
    for failure in summary["failures"]:
        print(f"FAIL: {failure}")


def _worst(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    from hil.campaign import exploration

    if len(args.target) != 3:
        raise errors.BadInputError("hil campaign worst: give the campaign's directory and a key (-n N cases)")
    directory = Path(args.target[1])
    rows = exploration.load_rows(directory)
    key = exploration.checked(args.target[2], rows, "hil campaign worst:")
    table = Table(title=f"the {args.n} worst cases of {directory} by {key} ({exploration.unit(key)}), largest first")
    for column in ("case", key, "status"):
        table.add_column(column, overflow="fold")
    cases = exploration.worst(rows, key, args.n)
    for row in cases:
        table.add_row(str(row["case"]), _shown(row[key], 6), str(row.get("status", "")))
    Console().print(table)
    for row in cases:  # whole lines, to copy: a table cell would fold them at the terminal's width
        print(f"hil campaign rerun {directory} {row['case']}")
    return errors.PASSED


def _plot(args: argparse.Namespace) -> int:
    from hil.campaign import exploration

    if len(args.target) != 4:
        raise errors.BadInputError("hil campaign plot: give the campaign's directory, X and Y (--color Z)")
    directory = Path(args.target[1])
    rows = exploration.load_rows(directory)
    x, y = (exploration.checked(c, rows, f"hil campaign plot: {axis}") for axis, c in zip("XY", args.target[2:]))
    color = None if args.color is None else exploration.checked(args.color, rows, "hil campaign plot: --color")
    path = Path(args.out) if args.out else directory / f"plot_{x}_{y}.png".replace("[", "_").replace("]", "")
    exploration.write_scatter(rows, x, y, color, f"{directory.name}: {len(rows)} cases", path)
    print(f"wrote {path}")
    return errors.PASSED


def _rerun(args: argparse.Namespace) -> int:
    if len(args.target) != 3 or not args.target[2].isdigit():
        raise errors.BadInputError("hil campaign rerun: give the campaign's directory and a case number")
    if args.workers or args.scheduler or args.resume or args.bus:
        raise errors.BadInputError("hil campaign rerun: a case runs alone, as the campaign ran it "
                                   "(no --workers, --scheduler, --resume or --bus)")
    from hil.campaign.runner import rerun_case

    directory, k = Path(args.target[1]), int(args.target[2])
    out = Path(args.out or directory / "rerun" / f"{k:05d}")
    args.error_dir = out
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


def _autopilot(args: argparse.Namespace) -> int:
    from hil.flight.process import serve_autopilot
    from hil.scenario import find_scenario, load_scenario
    from hil.topology import bus_config

    choice = _bus(args, fallback=True)
    assert choice is not None
    with bus_config(choice) as config:
        stopped_by = serve_autopilot(load_scenario(find_scenario(args.scenario)), config)
    if stopped_by == signal.SIGINT:
        return _stopped(args, "interrupted", errors.INTERRUPTED)
    if stopped_by == signal.SIGTERM:
        return _stopped(args, "terminated", errors.TERMINATED)
    return errors.PASSED


def _read_log(path: str, keep_frames: bool = True, keep_truth: bool = False):
    from hil.log.reader import read_run

    return read_run(path, keep_frames=keep_frames, keep_truth=keep_truth)


def _damaged(log) -> int:
    """Work done on what was intact still reports the damage, in one line: exit 2."""
    if log.complete:
        return errors.PASSED
    print(f"hil: {log.path} is damaged or cut short ({log.problem}); what was whole before that was used: "
          f"{log.frame_count} frames", file=sys.stderr)
    return errors.BAD_INPUT


def _replay(args: argparse.Namespace) -> int:
    from hil.icd.bus import close_bus, open_bus
    from hil.log.replay import play
    from hil.topology import bus_config

    if args.live is not None:
        return _replay_live(args)
    if args.out and not args.check_firmware:
        raise errors.BadInputError("--out keeps the log of a --check-firmware replay; a replay onto a bus writes "
                                   "nothing")
    log = _read_log(args.log, keep_truth=bool(args.out))
    if args.check_firmware:
        from hil.flight.regression import check_firmware, replayed_log
        from hil.report import write_atomically

        on_bus: list | None = [] if args.out else None
        compared, difference = check_firmware(log, on_bus)
        if on_bus is not None:
            out = Path(args.out) / "run.mcap"
            out.parent.mkdir(parents=True, exist_ok=True)
            write_atomically(out, replayed_log(log, on_bus))
            print(f"wrote the check's frames to {out} (`hil compare {args.log} {out}`)")
        if difference:
            print(f"FAIL: {difference} ({compared} autopilot frames matched before it)")
            return errors.FAILED
        print(f"PASS: all {compared} autopilot frames equal the recording, bit for bit")
        return _damaged(log)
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


def _replay_live(args: argparse.Namespace) -> int:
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


def _inspect(args: argparse.Namespace) -> int:
    import json

    from hil.inspection import describe, render

    log = _read_log(args.log, keep_frames=False)  # one pass, the frames counted, not kept
    facts = describe(log)
    if args.json:
        print(json.dumps(facts, indent=2))
    else:
        render(facts)
    return _damaged(log)


def _export(args: argparse.Namespace) -> int:
    from hil.log.export import export

    log = _read_log(args.log)
    out = export(log, Path(args.log), args.format, Path(args.out) if args.out else None, args.channel)
    print(f"wrote {log.frame_count} frames to {out}")
    return _damaged(log)


def _compare(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    from hil import comparison
    from hil.plots import write_overlay_plots

    atol = comparison.tolerances(args.atol)
    if not args.rtol >= 0:
        raise errors.BadInputError(f"--rtol {args.rtol}: a tolerance is a number >= 0")
    a, b = comparison.load(args.a), comparison.load(args.b)
    console = Console(stderr=False)
    differences = []
    if a.summary is not None and b.summary is not None:
        differences = comparison.summary_differences(a.summary, b.summary, atol, args.rtol)
        table = Table(title=f"summaries: {a.name} and {b.name}")
        for column in ("key", "A", "B", "B - A", "unit", ""):
            table.add_column(column, overflow="fold")  # at 80 columns a cell wraps; nothing is cut
        for d in differences:
            delta = f"{d.b - d.a:.6g}" if comparison.both_numbers(d.a, d.b) else ""
            table.add_row(d.key, _shown(d.a, 9), _shown(d.b, 9), delta, d.unit or "", "" if d.compared else "machine")
        console.print(table if differences else "summaries: the same")
    else:
        console.print("summaries: not compared (a summary.json is missing beside a log)")
    first = comparison.first_frame_difference(a.log, b.log)
    if first is None:
        console.print(f"frames: the same, {len(comparison.compared_frames(a.log))} of them (AP_TIMING left out: "
                      "it measures the machine)")
    else:
        console.print(f"frames: the first that differs is number {first.index + 1} (AP_TIMING left out)\n"
                      f"  A: {comparison.describe_frame(first.a)}\n  B: {comparison.describe_frame(first.b)}")
    if args.out and a.log.truth and b.log.truth:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        paths = write_overlay_plots([("A", a.log.truth), ("B", b.log.truth)], out)
        console.print(f"wrote {len(paths)} overlay plots in {out}")
    agree = first is None and not any(d.compared for d in differences)
    console.print("AGREE" if agree else "DIFFER")
    return errors.PASSED if agree else errors.FAILED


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


def _internal_error(args: argparse.Namespace | None, error: BaseException) -> int:
    folder = getattr(args, "error_dir", None)
    try:
        Path(folder).mkdir(parents=True, exist_ok=True)  # type: ignore[arg-type]
        path = Path(tempfile.mkstemp(dir=folder, prefix="hil-error-", suffix=".txt")[1])
    except (OSError, TypeError):
        path = Path(tempfile.mkstemp(prefix="hil-error-", suffix=".txt")[1])
    path.write_text(traceback.format_exc())
    print(f"hil: internal error: {type(error).__name__}: {str(error).splitlines()[0] if str(error) else ''} "
          f"(the traceback is in {path})", file=sys.stderr)
    return errors.INTERNAL_ERROR


def _stopped(args: argparse.Namespace | None, how: str, code: int) -> int:
    """One line for a command stopped by a signal: what it leaves, where the command says (`args.left`)."""
    left = getattr(args, "left", None)
    print(f"hil: {how}" + (f"; {left()}" if left else ""), file=sys.stderr)
    return code


def _run_left(run_dir) -> str:
    log = run_dir.partial_log
    recorded = f"what was recorded is in {log}" if log.exists() else "nothing was recorded"
    return f"{recorded}; an earlier run's results in {run_dir.path} are as they were"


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
    args = None
    try:
        args = parser().parse_args(argv)
        logging.basicConfig(level=(logging.WARNING, logging.INFO, logging.DEBUG)[min(args.verbose, 2)],
                            format="%(levelname)s %(name)s: %(message)s")
        if not args.verbose:  # python-can warns of every driver library it lacks; the bench says what matters
            logging.getLogger("can").setLevel(logging.ERROR)
        return args.run(args)
    except errors.BadInputError as error:
        print(f"hil: {error}", file=sys.stderr)
        return errors.BAD_INPUT
    except KeyboardInterrupt:
        return _stopped(args, "interrupted", errors.INTERRUPTED)
    except Terminated:
        return _stopped(args, "terminated", errors.TERMINATED)
    except OSError as error:
        if error.filename is None:
            return _internal_error(args, error)
        print(f"hil: {error.strerror or error}: {error.filename}", file=sys.stderr)  # a file it was pointed at
        return errors.BAD_INPUT
    except Exception as error:  # the bench could not finish (BenchError), or a bug: the story is in the file
        return _internal_error(args, error)


if __name__ == "__main__":
    sys.exit(main())
