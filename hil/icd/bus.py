"""Buses from python-can configuration: virtual in one process, a python-can-remote server on
127.0.0.1 hosting a virtual bus for separate processes, or any python-can INTERFACE:CHANNEL."""

from __future__ import annotations

import contextlib
import socket
import subprocess
import sys
import time
import uuid
from collections.abc import Iterator

import can


class BusSetupError(RuntimeError):
    """A bus could not be opened or its server did not start."""


def bus_config(spec: str) -> dict:
    """python-can keyword arguments for `virtual`, `virtual:CHANNEL` or `INTERFACE:CHANNEL`."""
    interface, _, channel = spec.partition(":")
    if interface == "virtual":
        return {"interface": "virtual", "channel": channel or f"hil-{uuid.uuid4().hex[:8]}"}
    if not channel:
        raise BusSetupError(f"bus {spec!r}: expected virtual, processes or INTERFACE:CHANNEL")
    return {"interface": interface, "channel": channel}


def open_bus(config: dict) -> can.BusABC:
    try:
        return can.Bus(**config)
    except (can.CanError, OSError, ValueError, ImportError) as error:
        raise BusSetupError(f"cannot open bus {config}: {error}") from error


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@contextlib.contextmanager
def remote_virtual_bus(timeout: float = 10.0) -> Iterator[dict]:
    """A python-can-remote server bound to 127.0.0.1 (never 0.0.0.0) hosting a virtual bus; yields
    the client configuration and stops the server on exit."""
    port = _free_port()
    server = subprocess.Popen([sys.executable, "-m", "can_remote", "-i", "virtual", "-c", f"hil-{port}",
                               "-H", "127.0.0.1", "-p", str(port), "-v"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        end = time.monotonic() + timeout
        while True:
            if server.poll() is not None:
                raise BusSetupError(f"the python-can-remote server exited with {server.returncode}")
            with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), timeout=0.2):
                break
            if time.monotonic() > end:
                raise BusSetupError(f"the python-can-remote server did not listen on 127.0.0.1:{port}")
            time.sleep(0.05)
        yield {"interface": "remote", "channel": f"ws://127.0.0.1:{port}/"}
    finally:
        server.terminate()
        try:
            server.wait(timeout=5)
        except subprocess.TimeoutExpired:
            server.kill()
