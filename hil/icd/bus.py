"""Buses from python-can configuration: `virtual` (one process), `processes` (the confined bus server
of `bus_server`, for nodes in separate processes), or any python-can interface, named as
INTERFACE:CHANNEL or resolved the way python-can resolves it (-i/-c/-b/--bus-kwargs on the command line,
then the CAN_* environment variables, then ~/.canrc and its kin)."""

from __future__ import annotations

import secrets
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import can

from hil.errors import BadInputError

VIRTUAL, PROCESSES, INTERFACE = "virtual", "processes", "interface"


class BusSetupError(BadInputError):
    """A bus could not be opened or its server did not start."""


@dataclass(frozen=True)
class BusChoice:
    """Where a run's frames go: `mode` is virtual, processes or interface; `config` the python-can
    configuration of an interface (empty for the other two)."""

    mode: str
    config: Mapping[str, object] = field(default_factory=dict)

    def __str__(self) -> str:
        if self.mode != INTERFACE:
            return self.mode
        return f"{self.config.get('interface')}:{self.config.get('channel')}"


def parse_bus(spec: str) -> BusChoice:
    """`virtual`, `processes` or `INTERFACE:CHANNEL` (the channel may itself hold colons: a URL)."""
    if spec in (VIRTUAL, PROCESSES):
        return BusChoice(spec)
    interface, _, channel = spec.partition(":")
    if interface not in can.VALID_INTERFACES or not channel:
        raise BusSetupError(f"bus {spec!r}: expected virtual, processes or INTERFACE:CHANNEL with INTERFACE one "
                            f"of python-can's ({', '.join(sorted(can.VALID_INTERFACES))})")
    return BusChoice(INTERFACE, {"interface": interface, "channel": channel})


PYTHON_CAN_OPTIONS = ("interface", "channel", "bitrate", "fd", "data_bitrate", "timing")


def choice_from_options(options: Mapping[str, object]) -> BusChoice | None:
    """The bus python-can's command-line options name (`can.cli.add_bus_arguments`: -i, -c, -b,
    --bus-kwargs), or None when none was given."""
    config = {key: options[key] for key in PYTHON_CAN_OPTIONS if key in options}
    config.update(options.get("bus_kwargs") or {})  # type: ignore[call-overload]
    return BusChoice(INTERFACE, config) if config else None


def python_can_default() -> BusChoice:
    """The bus python-can itself would open with no arguments (CAN_* variables, ~/.canrc, can.ini)."""
    sources = [can.util.load_environment_config(), can.util.load_file_config()]
    if not any(source.get("interface") or source.get("bustype") for source in sources):
        raise BusSetupError("no bus given: use --bus, or -i/-c, or a python-can configuration (CAN_INTERFACE and "
                            "CAN_CHANNEL, or ~/.canrc)")
    try:
        config = dict(can.util.load_config())
    except (can.CanInterfaceNotImplementedError, ValueError) as error:
        raise BusSetupError(f"the python-can configuration names no usable interface: {error}") from error
    return BusChoice(INTERFACE, config)


def virtual_config(channel: str | None = None) -> dict:
    """A virtual bus: in-process only; the sender's timestamps travel with the frames."""
    return {"interface": "virtual", "channel": channel or f"hil-{secrets.token_hex(4)}",
            "preserve_timestamps": True}


def open_bus(config: Mapping[str, Any]) -> can.BusABC:
    """`can.Bus(**config)`; whatever stops an interface from opening (a missing driver library, a refused
    connection, a bad channel) is one BusSetupError saying so."""
    try:
        return can.Bus(**config)
    except Exception as error:  # interfaces raise what they like: NameError, AssertionError, OSError, ...
        shown = {k: ("…" if k == "channel" and "://" in str(v) else v) for k, v in config.items()}
        raise BusSetupError(f"cannot open bus {shown}: {type(error).__name__}: {error}") from error


def close_bus(bus: can.BusABC) -> None:
    """Shut a bus down; one whose peer is already gone (a server that died) is marked shut all the same."""
    try:
        bus.shutdown()
    except Exception:  # the interface could not say goodbye
        can.BusABC.shutdown(bus)


def drain(bus: can.BusABC, handle: Callable[[can.Message], object]) -> int:
    """Hand every frame already waiting on `bus` to `handle`; returns how many there were."""
    count = 0
    while (message := bus.recv(timeout=0)) is not None:
        handle(message)
        count += 1
    return count
