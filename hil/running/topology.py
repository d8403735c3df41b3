"""Who runs where in a run: the bus each mode provides, and the flight host each bus mode and pacing
take (as python-can picks a log writer by suffix, the runner picks a host from this table)."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from hil.flight.hosts import ExternalHost, HostFactory, InlineHost, ProcessHost, ThreadHost
from hil.icd.bus import INTERFACE, PROCESSES, VIRTUAL, BusChoice, virtual_config
from hil.scenario.schema import LOCKSTEP, REALTIME

HOSTS: dict[tuple[str, str], HostFactory] = {
    # one process, one thread: the runner hands the node the floor after each burst of rig frames (in
    # real time too: threads in one interpreter would add the GIL's switching to every latency)
    (VIRTUAL, LOCKSTEP): InlineHost,
    (VIRTUAL, REALTIME): InlineHost,
    # the node in a process of its own, on the confined bus server
    (PROCESSES, LOCKSTEP): ProcessHost,
    (PROCESSES, REALTIME): ProcessHost,
    # any python-can interface: the node on its own bus object in a thread
    (INTERFACE, LOCKSTEP): ThreadHost,
    (INTERFACE, REALTIME): ThreadHost,
}


def flight_host(choice: BusChoice, pacing: str, external: bool) -> HostFactory:
    """The host for a bus mode and pacing; `external`: the flight computer is whatever answers (`hil rig`)."""
    return ExternalHost if external else HOSTS[(choice.mode, pacing)]


@contextlib.contextmanager
def bus_config(choice: BusChoice) -> Iterator[dict]:
    """The python-can configuration every node of the run opens its bus with, for as long as the run lasts."""
    if choice.mode == VIRTUAL:
        yield virtual_config(choice.config.get("channel"))  # type: ignore[arg-type]
    elif choice.mode == PROCESSES:
        from hil.icd.bus_server import confined_bus  # python-can-remote only when it is asked for

        with confined_bus() as config:
            yield config
    else:
        yield dict(choice.config)
