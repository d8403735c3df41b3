"""Where the flight computer runs: the hosts of an autopilot node, one per topology, all behind one
protocol. The runner picks one by bus mode and pacing (`hil.running.topology`)."""

from __future__ import annotations

import json
import subprocess
import threading
import time
import traceback
from typing import Protocol

import can

from hil import child_process
from hil.errors import BadInputError, BenchError
from hil.flight.config import autopilot_config
from hil.flight.node import AutopilotNode, NodeSummary
from hil.icd.bus import close_bus, drain, open_bus
from hil.icd.codec import Codec
from hil.icd.database import AP_STATUS, message
from hil.scenario.schema import Scenario
from hil.summary import FLIGHT

READY = "autopilot node ready"


class HostFactory(Protocol):
    """What the topology table holds: a host built for a scenario on a bus."""

    def __call__(self, scenario: Scenario, bus_config: dict, sync_time: bool, frame_seconds: float) -> FlightHost: ...


class FlightHost(Protocol):
    """An autopilot node as the runner sees it."""

    def pump(self) -> None:
        """Give the node the floor once the rig has sent a burst (cooperative scheduling); a node that runs
        in a thread or process of its own needs nothing."""

    @property
    def alive(self) -> bool: ...

    def crash(self) -> None:
        """The scenario's fault: the flight computer stops dead, sending nothing more."""

    def finish(self, rig_frames_sent: int) -> NodeSummary:
        """Once the node has received what the rig sent, stop it and return what it reports."""


class InlineHost:
    """Lock-step on the virtual bus: the node answers in the runner's own loop when handed the floor (as
    a co-simulation master schedules its slaves). The same frames cross the same python-can bus; only
    the thread switching is gone, which halves the wall time."""

    def __init__(self, scenario: Scenario, bus_config: dict, sync_time: bool, frame_seconds: float) -> None:
        self.bus = open_bus(bus_config)
        self.node = AutopilotNode(self.bus, autopilot_config(scenario), sync_time, frame_seconds)
        self.alive = True
        self._failure: str | None = None

    def pump(self) -> None:
        if self.alive:
            try:
                drain(self.bus, self.node.handle)
            except Exception:  # the flight software crashed: it says nothing more, the rig goes on
                self.alive, self._failure = False, traceback.format_exc()

    def crash(self) -> None:
        self.alive = False

    def finish(self, rig_frames_sent: int) -> NodeSummary:
        self.pump()
        close_bus(self.bus)
        return self.node.summary(died=self._failure)


class ThreadHost:
    """The node on its own bus object, served by a thread (real time, or an interface)."""

    def __init__(self, scenario: Scenario, bus_config: dict, sync_time: bool, frame_seconds: float) -> None:
        self.bus = open_bus(bus_config)
        self.node = AutopilotNode(self.bus, autopilot_config(scenario), sync_time, frame_seconds)
        self._failure: str | None = None
        self._thread = threading.Thread(target=self._serve, name="autopilot", daemon=True)
        self._thread.start()

    def _serve(self) -> None:
        try:
            self.node.run()
        except Exception:
            self._failure = traceback.format_exc()

    def pump(self) -> None:
        pass

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    def crash(self) -> None:
        self.node.stop(drain=False)
        self._thread.join()

    def finish(self, rig_frames_sent: int, timeout: float = 5.0) -> NodeSummary:
        end = time.monotonic() + timeout
        while self.alive and self.node.received < rig_frames_sent and time.monotonic() < end:
            time.sleep(0.002)
        self.node.stop()
        self._thread.join(timeout=timeout)
        close_bus(self.bus)
        return self.node.summary(died=self._failure)


class ProcessHost:
    """The node in an OS process of its own (`python -m hil.flight.process`), told its scenario and bus
    on its stdin (the bus server's secret never appears on a command line), asked for its report there."""

    def __init__(self, scenario: Scenario, bus_config: dict, sync_time: bool, frame_seconds: float,
                 timeout: float = 30.0) -> None:
        self._process = child_process.start("hil.flight.process", stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                            text=True)
        assert self._process.stdin and self._process.stdout
        self._process.stdin.write(json.dumps({"scenario": scenario.model_dump(mode="json"), "bus": bus_config,
                                              "sync_time": sync_time, "frame_seconds": frame_seconds}) + "\n")
        self._process.stdin.flush()
        said = _line_within(self._process, timeout)
        if said != READY:
            child_process.stop(self._process)
            raise BenchError(f"the autopilot process did not start (said {said!r}, exit code {self._process.poll()})")
        self._crashed = False

    def pump(self) -> None:
        pass

    @property
    def alive(self) -> bool:
        return self._process.poll() is None

    def crash(self) -> None:
        self._process.kill()
        self._process.wait()
        self._crashed = True

    def finish(self, rig_frames_sent: int, timeout: float = 15.0) -> NodeSummary:
        if self._crashed:
            return NodeSummary(events=["autopilot process killed (SIGKILL) by the scenario: no report"])
        died = None if self.alive else f"the autopilot process exited with code {self._process.returncode}"
        report = ""
        try:
            if died is None:
                assert self._process.stdin
                self._process.stdin.write(json.dumps({"finish": rig_frames_sent}) + "\n")
                self._process.stdin.flush()
                report = _line_within(self._process, timeout)
        except OSError:
            died = "the autopilot process went away before it reported"
        finally:
            child_process.stop(self._process)
        try:
            return NodeSummary(**json.loads(report))
        except (ValueError, TypeError):
            return NodeSummary(died=died or f"the autopilot process gave no report (said {report[:200]!r})")


def _line_within(process: subprocess.Popen, timeout: float) -> str:
    lines: list[str] = []
    assert process.stdout
    reader = threading.Thread(target=lambda: lines.append(process.stdout.readline()), daemon=True)  # type: ignore[union-attr]
    reader.start()
    reader.join(timeout)
    return lines[0].strip() if lines else ""


class ExternalHost:
    """A flight computer the bench does not run (`hil rig`): all it knows of it is what the bus carries.
    Its frames are counted where the rig's interface hears them (the recorder's count: a listener of its
    own, a client of its own on a bus server, can hear them later than the rig, which has them by its
    WHEEL_CMD); its last AP_STATUS is read by a listening node of its own."""

    def __init__(self, scenario: Scenario, bus_config: dict, sync_time: bool, frame_seconds: float) -> None:
        if scenario.faults.autopilot_crash_at is not None:
            raise BadInputError("faults.autopilot_crash_at: the bench cannot crash a flight computer it does not run")
        self.bus = open_bus(bus_config)
        self._status_id = message(AP_STATUS).frame_id
        self._codec = Codec()
        self._status: dict = {}
        self.alive = True

    def _listen(self, frame: can.Message) -> None:
        if frame.arbitration_id == self._status_id and (decoded := self._codec.decode(frame)):
            self._status = decoded.signals

    def pump(self) -> None:
        drain(self.bus, self._listen)

    def crash(self) -> None:
        raise BadInputError("an external autopilot cannot be crashed by the bench")

    def finish(self, rig_frames_sent: int) -> NodeSummary:
        self.pump()
        close_bus(self.bus)
        s = self._status
        modes: dict = dict(message(AP_STATUS).get_signal_by_name("mode").choices or {})
        mode = str(modes.get(int(s["mode"]), s["mode"])) if s else "unknown"
        return NodeSummary(sent=None, rejected=int(s.get("ap_rejected", 0)), replans=int(s.get("replans", 0)),
                           mode=mode, t_final=float(s["t_final"]) if s else None,
                           unmeasured=FLIGHT)
