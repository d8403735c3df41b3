"""The helper processes of a run (the bus server, the autopilot process, the MCAP writer): each in a
process group of its own, so that a Ctrl-C reaches the bench alone and the bench ends them in order;
the bus server and the autopilot also die with the bench (a parent-death signal), so that even a
SIGKILL of the bench leaves none of them behind."""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import subprocess
import sys
from collections.abc import Mapping, Sequence

PR_SET_PDEATHSIG = 1
PARENT_PID = "HIL_PARENT_PID"


def start(module: str, args: Sequence[str] = (), env: Mapping[str, str] | None = None,
          **popen: object) -> subprocess.Popen:
    """`python -m module args` in a new session, told its parent's pid (see `die_with_parent`)."""
    environment = {**os.environ, **(env or {}), PARENT_PID: str(os.getpid())}
    return subprocess.Popen([sys.executable, "-m", module, *args], env=environment, start_new_session=True,
                            **popen)  # type: ignore[call-overload]


def die_with_parent() -> None:
    """Called first thing in a child started by `start`: the kernel sends it SIGTERM when the bench
    exits, however it exits; if the bench is already gone, it goes now."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    parent = os.environ.get(PARENT_PID)
    if parent is not None and os.getppid() != int(parent):
        sys.exit(0)  # orphaned between fork and prctl


def stop(process: subprocess.Popen, timeout: float = 5.0) -> int:
    """SIGTERM, then SIGKILL if it has not exited within `timeout`; returns its exit code."""
    if process.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            process.terminate()
        try:
            return process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            process.kill()
    return process.wait()
