"""What a test needs to know of processes and ports on this machine, read from /proc."""

from __future__ import annotations

import contextlib
import os
import signal
import time
from pathlib import Path


def interruptible() -> None:
    """preexec_fn of a process a test interrupts: SIGINT at its default, as a terminal gives it, even when
    the tests run with it ignored (a shell without job control starts background commands so, and a
    Python started with SIGINT ignored keeps it ignored)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _stat(pid: int) -> list[str]:
    with contextlib.suppress(OSError):
        return Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()
    return []


def alive(pid: int) -> bool:
    state = _stat(pid)
    return bool(state) and state[0] != "Z"  # a zombie has ended; only its parent's wait is missing


def cpu_ticks(pid: int) -> int:
    """User plus system time the process has used, in clock ticks (0 once it is gone)."""
    state = _stat(pid)
    return int(state[11]) + int(state[12]) if state else 0


def children(pid: int) -> list[int]:
    return [int(p.name) for p in Path("/proc").iterdir() if p.name.isdigit()
            and (s := _stat(int(p.name))) and int(s[1]) == pid]


def descendants(pid: int) -> list[int]:
    found, todo = [], [pid]
    while todo:
        for child in children(todo.pop()):
            found.append(child)
            todo.append(child)
    return found


def command_line(pid: int) -> str:
    with contextlib.suppress(OSError):
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    return ""


def environment(pid: int) -> str:
    with contextlib.suppress(OSError):
        return Path(f"/proc/{pid}/environ").read_bytes().replace(b"\0", b"\n").decode()
    return ""


def _socket_inodes(pid: int) -> set[str]:
    inodes = set()
    with contextlib.suppress(OSError):
        for fd in Path(f"/proc/{pid}/fd").iterdir():
            with contextlib.suppress(OSError):
                target = os.readlink(fd)
                if target.startswith("socket:["):
                    inodes.add(target[8:-1])
    return inodes


def listening(pid: int | None = None) -> set[int]:
    """TCP ports in LISTEN state (of one process, or of any)."""
    inodes = _socket_inodes(pid) if pid is not None else None
    ports = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with contextlib.suppress(OSError):
            for line in Path(table).read_text().splitlines()[1:]:
                fields = line.split()
                if fields[3] == "0A" and (inodes is None or fields[9] in inodes):
                    ports.add(int(fields[1].rpartition(":")[2], 16))
    return ports


def wait_until(condition, timeout: float, period: float = 0.05) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(period)
    return condition()


def wait_settled(value, quiet: float, timeout: float) -> bool:
    """Wait until value() has stayed the same for `quiet` seconds: what was in flight has arrived."""
    end, last, since = time.monotonic() + timeout, value(), time.monotonic()
    while time.monotonic() < end:
        time.sleep(quiet / 10)
        now = value()
        if now != last:
            last, since = now, time.monotonic()
        elif time.monotonic() - since >= quiet:
            return True
    return False


def frames_so_far(path: Path) -> int:
    """Frames in a log still being written (read as far as it is whole; 0 before its first chunk)."""
    from hil.log.reader import read_run
    from hil.log.record import LogError

    try:
        return read_run(path, keep_frames=False).frame_count
    except LogError:
        return 0
