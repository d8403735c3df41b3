"""`hil autopilot`: the emulated flight computer alone, serving on a bus until it is stopped."""

from __future__ import annotations

import argparse
import signal

from hil import errors
from hil.cli.common import Context, bus_choice, bus_options, stopped


def add(commands: argparse._SubParsersAction) -> None:
    autopilot = commands.add_parser("autopilot", help="the emulated flight computer alone, on a bus")
    autopilot.add_argument("scenario", help="scenario file or library name (the firmware's configuration)")
    bus_options(autopilot, "the bus to serve on (default: python-can's configuration)")
    autopilot.set_defaults(run=_autopilot)


def _autopilot(args: argparse.Namespace, context: Context) -> int:
    from hil.flight.process import serve_autopilot
    from hil.running.topology import bus_config
    from hil.scenario.library import find_scenario, load_scenario

    choice = bus_choice(args, fallback=True)
    assert choice is not None
    with bus_config(choice) as config:
        stopped_by = serve_autopilot(load_scenario(find_scenario(args.scenario)), config)
    if stopped_by == signal.SIGINT:
        return stopped(context, "interrupted", errors.INTERRUPTED)
    if stopped_by == signal.SIGTERM:
        return stopped(context, "terminated", errors.TERMINATED)
    return errors.PASSED
