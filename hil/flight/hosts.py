"""The autopilot node as a thread (in-process bus) or as its own OS process (`hil autopilot`)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
from dataclasses import dataclass, field

from firmware_model.autopilot import Mode
from hil.flight.node import AutopilotNode, autopilot_config
from hil.icd.bus import BusSetupError, open_bus
from hil.scenario import Scenario

READY = "autopilot node ready"


@dataclass
class NodeSummary:
    sent: int = 0
    received: int = 0
    rejected: int = 0
    rejected_by_reason: dict = field(default_factory=dict)
    events: list = field(default_factory=list)
    h_inertial: list | None = None
    replans: int = 0
    mode: str = ""
    t_final: float = 0.0


def node_summary(node: AutopilotNode) -> NodeSummary:
    firmware = node.firmware
    h = firmware.h_inertial
    return NodeSummary(node.sent, node.received, node.codec.rejected.total, dict(node.codec.rejected.counts),
                       list(node.events), None if h is None else [float(v) for v in h], firmware.replans,
                       firmware.mode.name, float(firmware.t_final))


class AutopilotInline:
    """Lock-step on the virtual bus: the runner hands the node the floor after each burst of rig
    frames (cooperative scheduling, as a co-simulation master does). The same frames cross the same
    python-can bus; only the thread switching is gone, which halves the wall time."""

    def __init__(self, scenario: Scenario, bus_config: dict) -> None:
        self.bus = open_bus(bus_config)
        self.node = AutopilotNode(self.bus, autopilot_config(scenario))
        self.alive = True

    def pump(self) -> None:
        """Handle every frame waiting for the node (it answers each SYNC at once)."""
        while self.alive and (message := self.bus.recv(timeout=0)) is not None:
            self.node.handle(message)

    def crash(self) -> None:
        self.alive = False

    def finish(self, expected_received: int) -> NodeSummary:
        self.pump()
        self.bus.shutdown()
        return node_summary(self.node)


class AutopilotThread:
    """In-process: the node on its own bus object, served by a thread."""

    def __init__(self, scenario: Scenario, bus_config: dict) -> None:
        self.bus = open_bus(bus_config)
        self.node = AutopilotNode(self.bus, autopilot_config(scenario))
        self._thread = threading.Thread(target=self.node.run, name="autopilot", daemon=True)
        self._thread.start()

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def crash(self) -> None:
        self.node.stop(drain=False)
        self._thread.join()

    def finish(self, expected_received: int, timeout: float = 5.0) -> NodeSummary:
        self.node.wait_received(expected_received, timeout)
        self.node.stop()
        self._thread.join(timeout=timeout)
        self.bus.shutdown()
        return node_summary(self.node)


class AutopilotProcess:
    """A separate OS process running `hil autopilot`; it reports its counts as JSON when terminated."""

    def __init__(self, scenario: Scenario, bus_spec: str, timeout: float = 30.0) -> None:
        if scenario.path is None:
            raise BusSetupError("the separate-process mode needs a scenario file for the autopilot process")
        self._process = subprocess.Popen([sys.executable, "-m", "hil.cli", "autopilot", str(scenario.path),
                                          "--bus", bus_spec], stdout=subprocess.PIPE, text=True)
        line = self._process.stdout.readline().strip()
        if line != READY:
            self._process.kill()
            raise BusSetupError(f"the autopilot process did not start (said {line!r})")
        self._crashed = False

    @property
    def alive(self) -> bool:
        return self._process.poll() is None

    def crash(self) -> None:
        self._process.kill()
        self._process.wait()
        self._crashed = True

    def finish(self, expected_received: int, timeout: float = 10.0) -> NodeSummary:
        if self._crashed:
            return NodeSummary(events=["autopilot process killed (SIGKILL): no report"])
        self._process.send_signal(signal.SIGTERM)  # it drains what is in flight, then reports
        out, _ = self._process.communicate(timeout=timeout)
        return NodeSummary(**json.loads(out.strip().splitlines()[-1]))


class ExternalAutopilot:
    """A flight computer the bench does not run: all it knows of it is what the bus carried."""

    alive = True

    def crash(self) -> None:
        raise BusSetupError("an external autopilot cannot be crashed by the bench")

    def finish(self, expected_received: int) -> NodeSummary:
        return NodeSummary()

    def from_bus(self, report) -> NodeSummary:
        status = report.autopilot_status
        mode = Mode(int(status["mode"])).name if status else "unknown"
        return NodeSummary(sent=report.frames_received, received=report.frames_sent,
                           rejected=int(status.get("rejected", 0)), replans=int(status.get("replans", 0)),
                           mode=mode, t_final=float(status.get("t_final", 0.0)))


def serve_autopilot(scenario: Scenario, bus_config: dict) -> int:
    """Body of `hil autopilot`: serve until SIGTERM or SIGINT, then print the node's summary as JSON."""
    bus = open_bus(bus_config)
    node = AutopilotNode(bus, autopilot_config(scenario))
    for signum in (signal.SIGTERM, signal.SIGINT):
        signal.signal(signum, lambda *_: node.stop())
    print(READY, flush=True)
    try:
        node.run()
    finally:
        bus.shutdown()
    print(json.dumps(node_summary(node).__dict__), flush=True)
    return 0
