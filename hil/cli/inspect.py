"""`hil inspect`: what a log holds, as tables or as JSON."""

from __future__ import annotations

import argparse

from hil.cli.common import Context, damaged, read_log
from hil.cli.tables import Column, show


def add(commands: argparse._SubParsersAction) -> None:
    inspect = commands.add_parser("inspect", help="topics, counts, durations, rejected frames, bus load of a log")
    inspect.add_argument("log")
    inspect.add_argument("--json", action="store_true", help="the same facts as JSON, whole")
    inspect.set_defaults(run=_inspect)


def _inspect(args: argparse.Namespace, context: Context) -> int:
    import json

    from hil.reviewing.inspection import describe

    log = read_log(args.log, keep_frames=False)  # one pass, the frames counted, not kept
    facts = describe(log)
    if args.json:
        print(json.dumps(facts, indent=2))
    else:
        _print_inspection(facts)
    return damaged(log)


def _print_inspection(facts: dict) -> None:
    from hil.reviewing.inspection import FRAME_TIMES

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
