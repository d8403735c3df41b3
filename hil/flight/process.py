"""The autopilot node as an OS process of its own: `hil autopilot` (a user facing a bus), or the child the
bench's ProcessHost starts, which reads its scenario and bus from stdin and reports there when told
how many frames to wait for."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import sys
import threading
import time

from hil import child_process
from hil.flight.config import autopilot_config
from hil.flight.hosts import READY
from hil.flight.node import AutopilotNode
from hil.icd.bus import close_bus, open_bus
from hil.scenario.schema import Scenario, parse_scenario


def serve_autopilot(scenario: Scenario, bus_config: dict, sync_time: bool = False, frame_seconds: float = 0.0,
                    control: bool = False) -> int | None:
    """Serve on the bus until SIGTERM or SIGINT (or, with `control`, until stdin says how many frames to
    wait for); print READY first and the node's summary as JSON last. Returns the signal that stopped it."""
    bus = open_bus(bus_config)
    node = AutopilotNode(bus, autopilot_config(scenario), sync_time, frame_seconds)
    stopped_by: list[int] = []

    def stop(signum: int, frame: object) -> None:
        stopped_by.append(signum)
        node.stop()

    for signum in (signal.SIGTERM, signal.SIGINT):
        signal.signal(signum, stop)
    if control:
        threading.Thread(target=_await_finish, args=(node,), daemon=True).start()
    print(READY, flush=True)
    died = None
    try:
        node.run()
    except Exception as error:  # the bus went away under the node (its server died, its interface failed)
        died = f"the bus failed under the autopilot node: {type(error).__name__}: {error}"
        if not control:  # a user's `hil autopilot`; the bench's child says it in its report instead
            print(f"hil autopilot: {died}", file=sys.stderr, flush=True)
    finally:
        close_bus(bus)
    summary = node.summary(died=died)
    try:
        print(json.dumps(dataclasses.asdict(summary)), flush=True)
    except BrokenPipeError:  # nobody is left to read it
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return stopped_by[0] if stopped_by else None


def _await_finish(node: AutopilotNode, timeout: float = 10.0) -> None:
    """The bench writes {"finish": N}: stop once N frames have arrived (or the bench is gone)."""
    line = sys.stdin.readline()
    expected = json.loads(line).get("finish", 0) if line.strip() else 0
    end = time.monotonic() + timeout
    while line and node.received < expected and time.monotonic() < end:
        time.sleep(0.002)
    node.stop()


def main() -> None:
    child_process.die_with_parent()
    launch = json.loads(sys.stdin.readline())
    scenario = parse_scenario(launch["scenario"], "the bench's scenario")
    serve_autopilot(scenario, launch["bus"], launch["sync_time"], launch["frame_seconds"], control=True)


if __name__ == "__main__":
    main()
