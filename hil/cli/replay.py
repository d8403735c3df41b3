"""`hil replay`: a log played onto a bus, checked against a fresh firmware bit for bit, or served to
Foxglove at its recorded pace."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hil import errors
from hil.cli.common import Context, bus_choice, bus_options, damaged, number, read_log
from hil.cli.progress import progress_display
from hil.log.live import DEFAULT as LIVE_DEFAULT


def add(commands: argparse._SubParsersAction) -> None:
    replay = commands.add_parser("replay", help="play a run.mcap onto a bus, or re-check the firmware against it")
    replay.add_argument("log", help="run.mcap")
    bus_options(replay, "the bus to play onto (default: python-can's configuration)")
    pace = replay.add_mutually_exclusive_group()
    pace.add_argument("--speed", type=number(1e-3, 1e6), default=1.0, help="time scale (2 = twice as fast)")
    pace.add_argument("--as-fast-as-possible", action="store_true")
    replay.add_argument("--sender", choices=["RIG", "AUTOPILOT", "unknown"], help="only this node's frames")
    replay.add_argument("--live", nargs="?", const=LIVE_DEFAULT, metavar="HOST:PORT",
                        help=f"serve the whole log to Foxglove at its recorded pace instead (default {LIVE_DEFAULT})")
    replay.add_argument("--check-firmware", action="store_true",
                        help="feed the recorded inputs to a fresh autopilot; compare its frames bit for bit")
    replay.add_argument("--out", metavar="DIR", help="with --check-firmware: write the check's frames to "
                                                     "DIR/run.mcap, for `hil compare` (a directory holding no run)")
    replay.set_defaults(run=_replay)


def _replay(args: argparse.Namespace, context: Context) -> int:
    from hil.icd.bus import close_bus, open_bus
    from hil.log.replay import play
    from hil.running.topology import bus_config

    if args.live is not None:
        return _replay_live(args, context)
    if args.out and not args.check_firmware:
        raise errors.BadInputError("--out keeps the log of a --check-firmware replay; a replay onto a bus writes "
                                   "nothing")
    if args.check_firmware:
        return _check_firmware(args)
    log = read_log(args.log)
    choice = bus_choice(args, fallback=True)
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
    return damaged(log)


def _check_firmware(args: argparse.Namespace) -> int:
    """Feed a recording's inputs to a fresh autopilot; with --out, keep its frames as OUT/run.mcap, only in
    a directory that holds no run (never over the recording or another run's log)."""
    from hil.flight.regression import check_firmware, replayed_log
    from hil.reporting.files import write_atomically
    from hil.running.outdir import RUN_LOG, check_output_dir, locked, refuse_another_run

    out = Path(args.out) if args.out else None
    if out is not None:
        refuse_another_run(out, "the firmware check's log")
        check_output_dir(out, "the firmware check's log")
    log = read_log(args.log, keep_truth=out is not None)
    if out is not None and not log.complete:
        return damaged(log, "nothing was checked or written")
    on_bus: list | None = [] if out is not None else None
    compared, difference = check_firmware(log, on_bus)
    if on_bus is not None and out is not None:
        with locked(out, what="the firmware check's log") as folder:
            write_atomically(folder / RUN_LOG, replayed_log(log, on_bus))
        print(f"wrote the check's frames to {out / RUN_LOG} (`hil compare {args.log} {out / RUN_LOG}`)")
    if difference:
        print(f"FAIL: {difference} ({compared} autopilot frames matched before it)")
        return errors.FAILED if log.complete else damaged(log)
    if not log.complete:
        print(f"the {compared} autopilot frames before the damage equal the recording; the rest is not checked")
        return damaged(log)
    kept = "" if out is not None else " (the check's frames are not kept: --out DIR keeps them as DIR/run.mcap)"
    print(f"PASS: all {compared} autopilot frames equal the recording, bit for bit{kept}")
    return errors.PASSED


def _replay_live(args: argparse.Namespace, context: Context) -> int:
    from hil.log.live import LiveServer, address, channels_of, check_free, recorded, serve_log

    if args.check_firmware or args.sender or args.as_fast_as_possible:
        raise errors.BadInputError("--live serves the whole log at its pace (--speed): not with --check-firmware, "
                                   "--sender or --as-fast-as-possible")
    log = read_log(args.log, keep_frames=False)  # refused here if it is not a log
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
    return damaged(log)
