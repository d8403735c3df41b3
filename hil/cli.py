"""The `hil` command: a thin shell over the bench's library."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections import Counter
from pathlib import Path

from hil.icd.bus import BusSetupError
from hil.log.reader import LogError
from hil.log.writer_process import RecorderError
from hil.plant.build import FmuBuildError, build_fmu
from hil.scenario import Scenario, ScenarioError, load_scenario


def _fmu_build(args: argparse.Namespace) -> int:
    print("building Spacecraft.fmu from fmu/ (cached by source hash)", file=sys.stderr)
    print(build_fmu(force=args.force))
    return 0


def _positive(text: str) -> float:
    """An argparse type: a finite number above zero."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return value


def _shown(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, list):
        return "[" + ", ".join(_shown(v) for v in value) + "]"
    return str(value)


def _autopilot(args: argparse.Namespace) -> int:
    from hil.flight.hosts import serve_autopilot
    from hil.icd.bus import bus_config

    return serve_autopilot(load_scenario(args.scenario), bus_config(args.bus))


def _overridden(scenario: Scenario, args: argparse.Namespace) -> Scenario:
    """The scenario with the command line's --pacing and --duration, where given."""
    if args.duration is not None:
        scenario = dataclasses.replace(scenario, duration=args.duration)
    if args.pacing is not None:
        scenario = dataclasses.replace(scenario, bus=dataclasses.replace(scenario.bus, pacing=args.pacing))
    return scenario


def _run(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.progress import Progress
    from rich.table import Table

    from hil.report import write_report
    from hil.runner import run_scenario

    scenario = _overridden(load_scenario(args.scenario), args)
    out = Path(args.out or Path("runs") / scenario.name)
    console = Console(stderr=True)
    build_fmu()
    with Progress(console=console, transient=True) as bar:
        task = bar.add_task(f"{scenario.name}", total=round(scenario.duration / scenario.period))
        result = run_scenario(scenario, out, bus_mode=args.bus, external_autopilot=args.external,
                              progress=lambda k, n: bar.update(task, completed=k))
    summary = result.summary
    write_report(result, scenario, out)
    table = Table(title=f"{scenario.name}: {'PASS' if summary['passed'] else 'FAIL'}")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    for key, value in summary.items():
        if key not in ("failures", "rejected_by_reason"):
            table.add_row(key, _shown(value))
    Console().print(table)
    for event in result.events:
        print(event)
    for failure in summary["failures"]:
        print(f"FAIL: {failure}")
    print(f"wrote {out / 'run.mcap'}, {out / 'summary.json'} and plots in {out}")
    return 0 if summary["passed"] else 1


def _suite(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.progress import Progress
    from rich.table import Table

    from hil.suite import ERROR, FAIL, PASS, junit_xml, run_suite, scenario_files

    files = scenario_files([Path(p) for p in args.paths])
    out = Path(args.out)
    build_fmu()
    with Progress(console=Console(stderr=True), transient=True) as bar:
        suite = bar.add_task("suite", total=len(files))
        run = bar.add_task("", total=1)

        def started(index: int, name: str, cycles: int) -> None:
            bar.update(suite, completed=index)
            bar.reset(run, total=cycles, description=name)

        verdicts = run_suite(files, out, bus_mode=args.bus, started=started,
                             progress=lambda k, n: bar.update(run, completed=k))
    table = Table(title=f"{len(verdicts)} scenarios: {sum(v.status == PASS for v in verdicts)} passed")
    table.add_column("scenario", no_wrap=True)
    table.add_column("verdict")
    for column in ("angle err rad", "rate err rad/s", "peak torque N m", "wall s"):
        table.add_column(column, justify="right")
    for v in verdicts:
        s = v.summary or {}
        table.add_row(v.name, v.status.upper(), *(f"{s[k]:.3g}" if k in s else "-" for k in (
            "terminal_attitude_error_rad", "terminal_rate_error_rad_s", "max_wheel_torque_nm")),
            f"{v.wall_time_s:.2f}")
    Console().print(table)
    for v in verdicts:
        if v.message:
            print(f"{v.status.upper()} {v.name}: {v.message}")
    if args.junit:
        Path(args.junit).write_text(junit_xml(verdicts))
        print(f"wrote {args.junit}")
    print(f"runs in {out}")
    statuses = {v.status for v in verdicts}
    return 2 if ERROR in statuses else 1 if FAIL in statuses else 0


def _replay(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.progress import Progress

    from hil.icd.bus import bus_config, open_bus
    from hil.log.reader import read_run
    from hil.log.replay import check_firmware, play

    log = _read_log(args.log, read_run)
    if args.check_firmware:
        compared, difference = check_firmware(log)
        if difference:
            print(f"FAIL: {difference} ({compared} autopilot frames matched before it)")
            return 1
        print(f"PASS: all {compared} autopilot frames equal the recording, bit for bit")
        return 0
    if not args.bus:
        raise BusSetupError("replay needs --bus (or --check-firmware)")
    frames = [f for f in log.frames if args.sender is None or f["sender"] == args.sender]
    speed = None if args.as_fast_as_possible else args.speed
    bus = open_bus(bus_config(args.bus))
    try:
        with Progress(console=Console(stderr=True), transient=True) as bar:
            task = bar.add_task("replaying", total=len(frames))
            sent = play(frames, bus, speed, progress=lambda n: bar.update(task, completed=n))
    finally:
        bus.shutdown()
    print(f"replayed {sent} frames onto {args.bus}")
    return 0


def _read_log(path: str, read_run):
    if not Path(path).is_file():
        raise LogError(f"{path}: no such file")
    log = read_run(path)
    if not log.frames and not log.truth:
        raise LogError(f"{path}: not a run log (no /can/frames or /plant/state messages)")
    if not log.complete:
        print(f"warning: {path} ends before its footer (a killed run); read {len(log.frames)} frames",
              file=sys.stderr)
    return log


def _inspect(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    from hil.log.reader import read_run
    from hil.runner import FRAME_BITS_WORST

    log = _read_log(args.log, read_run)
    console = Console()
    simulated = log.truth[-1]["time"] + _last_signal(log, "SYNC", "period_us") * 1e-6 if log.truth else log.duration
    topics = Table(title=f"{args.log}: {simulated:.3f} s simulated in {log.duration:.3f} s, "
                         f"{'complete' if log.complete else 'cut short'}")
    topics.add_column("topic")
    topics.add_column("messages", justify="right")
    for topic, count in sorted(log.topic_counts.items()):
        topics.add_row(topic, str(count))
    console.print(topics)
    senders = Counter(f["sender"] for f in log.frames)
    rejected = {name: _last_signal(log, name, "rejected") for name in ("AP_STATUS", "RIG_STATUS")}
    bitrate = 1_000_000
    load = 100 * len(log.frames) * FRAME_BITS_WORST / simulated / bitrate if simulated > 0 else 0.0
    facts = Table(title="run")
    facts.add_column("quantity")
    facts.add_column("value", justify="right")
    for key, value in [("frames", len(log.frames)), *((f"frames from {k}", v) for k, v in sorted(senders.items())),
                       ("rejected by the autopilot", rejected["AP_STATUS"]),
                       ("rejected by the rig", rejected["RIG_STATUS"]),
                       ("bus load at 1 Mbit/s, simulated time (worst-case stuffing)", f"{load:.2f} %"),
                       *sorted(log.metadata.items()), *((f"attachment {n}", f"{len(d)} bytes")
                                                        for n, d in log.attachments.items())]:
        facts.add_row(str(key), str(value))
    console.print(facts)
    return 0


def _last_signal(log, message: str, signal: str) -> int:
    import cantools

    from hil.icd.codec import DBC_PATH

    definition = cantools.database.load_file(str(DBC_PATH)).get_message_by_name(message)
    for frame in reversed(log.frames):
        if frame["arbitration_id"] == definition.frame_id:
            return int(definition.decode(bytes.fromhex(frame["data"]))[signal])
    return 0


def _export(args: argparse.Namespace) -> int:
    import can

    from hil.log.reader import read_run, to_can_message

    log = _read_log(args.log, read_run)
    out = Path(args.out or Path(args.log).with_suffix(f".{args.format}"))
    with can.Logger(str(out)) as writer:
        for frame in log.frames:
            writer.on_message_received(to_can_message(frame))
    print(f"wrote {len(log.frames)} frames to {out}")
    return 0


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog="hil", description="Spacecraft slew HIL bench")
    commands = top.add_subparsers(dest="command", required=True)
    fmu = commands.add_parser("fmu", help="the plant FMU").add_subparsers(dest="fmu_command", required=True)
    build = fmu.add_parser("build", help="build Spacecraft.fmu (cached) and print its path")
    build.add_argument("--force", action="store_true", help="rebuild even if the sources did not change")
    build.set_defaults(run=_fmu_build)
    run = commands.add_parser("run", help="run a scenario through the whole bench")
    run.add_argument("scenario", help="scenario TOML file")
    run.add_argument("--out", help="output directory (default runs/NAME)")
    run.add_argument("--bus", help="virtual, processes, or INTERFACE:CHANNEL (overrides the scenario)")
    run.set_defaults(run=_run, external=False)
    suite = commands.add_parser("suite", help="run scenario files (a directory: its *.toml) one after another; "
                                              "a verdict table and JUnit XML")
    suite.add_argument("paths", nargs="*", default=["scenarios"], help="scenario files or directories "
                                                                        "(default: scenarios)")
    suite.add_argument("--out", default="runs", help="each run goes to OUT/NAME (default runs)")
    suite.add_argument("--bus", help="virtual, processes, or INTERFACE:CHANNEL (overrides the scenarios)")
    suite.add_argument("--junit", help="write a JUnit XML report here")
    suite.set_defaults(run=_suite)
    rig = commands.add_parser("rig", help="the plant side alone: FMU, rig and recorder, facing whatever "
                                          "flight computer answers on the bus")
    rig.add_argument("scenario")
    rig.add_argument("--bus", required=True, help="INTERFACE:CHANNEL, e.g. socketcan:can0 or remote:ws://HOST:PORT/")
    rig.add_argument("--out", help="output directory (default runs/NAME)")
    rig.set_defaults(run=_run, external=True)
    for command in (run, rig):
        command.add_argument("--pacing", choices=["lockstep", "realtime"], help="overrides the scenario's bus.pacing")
        command.add_argument("--duration", type=_positive, help="seconds to run (overrides the scenario's duration)")
    autopilot = commands.add_parser("autopilot", help="the emulated flight computer alone, on a bus")
    autopilot.add_argument("scenario", help="scenario TOML file (the firmware's configuration comes from it)")
    autopilot.add_argument("--bus", required=True, help="virtual:CHANNEL or INTERFACE:CHANNEL")
    autopilot.set_defaults(run=_autopilot)
    replay = commands.add_parser("replay", help="play a run.mcap onto a bus, or re-check the firmware against it")
    replay.add_argument("log", help="run.mcap")
    replay.add_argument("--bus", help="virtual:CHANNEL or INTERFACE:CHANNEL to play onto")
    pace = replay.add_mutually_exclusive_group()
    pace.add_argument("--speed", type=_positive, default=1.0, help="time scale (2 = twice as fast)")
    pace.add_argument("--as-fast-as-possible", action="store_true")
    replay.add_argument("--sender", choices=["RIG", "AUTOPILOT", "unknown"], help="only this node's frames")
    replay.add_argument("--check-firmware", action="store_true",
                        help="feed the recorded inputs to a fresh autopilot; compare its frames bit for bit")
    replay.set_defaults(run=_replay)
    inspect = commands.add_parser("inspect", help="topics, counts, duration, rejected frames, bus load of a log")
    inspect.add_argument("log")
    inspect.set_defaults(run=_inspect)
    export = commands.add_parser("export", help="write the frames of a log in a format other CAN tools read")
    export.add_argument("log")
    export.add_argument("--format", choices=["csv", "asc", "blf"], required=True)
    export.add_argument("--out", help="output file (default: beside the log)")
    export.set_defaults(run=_export)
    return top


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.run(args)
    except (FmuBuildError, ScenarioError, BusSetupError, LogError, RecorderError) as error:
        print(f"hil: {error}", file=sys.stderr)
        return 2
    except OSError as error:  # a file or device the command was pointed at
        print(f"hil: {error.strerror or error}: {error.filename or ''}".rstrip(": "), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hil: interrupted; what was recorded is in the log", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
