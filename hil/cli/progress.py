"""Progress on long work, readable anywhere: a rich progress bar on a terminal; elsewhere (CI, a pipe,
`| tee`) a plain line per task every few seconds, and one when a task that took that long completes, so
a log shows long work going on and short work stays quiet."""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

PLAIN_EVERY_S = 10.0


class PlainProgress:
    """The part of rich's Progress the commands use, as lines of text on stderr."""

    def __init__(self, stream: TextIO, every_s: float = PLAIN_EVERY_S) -> None:
        self._stream, self._every = stream, every_s
        self._tasks: dict[int, dict[str, Any]] = {}
        self.console = self  # `bar.console.print(...)`, as with rich

    def __enter__(self) -> PlainProgress:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def print(self, text: str) -> None:
        print(text, file=self._stream, flush=True)

    def add_task(self, description: str, total: float | None = None, **_: object) -> int:
        key = len(self._tasks)
        self._tasks[key] = {"description": description, "total": total, "completed": 0, "shown": None,
                            "at": time.monotonic(), "start": time.monotonic()}
        return key

    def reset(self, key: int, total: float | None = None, description: str | None = None, **_: object) -> None:
        self._tasks[key].update(total=total, completed=0, shown=None, at=time.monotonic(), start=time.monotonic())
        if description is not None:
            self._tasks[key]["description"] = description

    def update(self, key: int, completed: float | None = None, total: float | None = None,
               description: str | None = None, **_: object) -> None:
        task = self._tasks[key]
        for name, value in (("completed", completed), ("total", total), ("description", description)):
            if value is not None:
                task[name] = value
        done = task["total"] is not None and task["completed"] >= task["total"]
        if (done and task["shown"] not in (None, task["completed"])) or time.monotonic() - task["at"] >= self._every:
            self._show(task)

    def _show(self, task: dict[str, Any]) -> None:
        task["at"], task["shown"] = time.monotonic(), task["completed"]
        total = task["total"]
        if not task["description"]:
            return
        share = f" ({100 * task['completed'] / total:.0f} %)" if total else ""
        of = f" of {total:g}" if total is not None else ""
        self.print(f"{task['description']}: {task['completed']:g}{of}{share}, "
                   f"{time.monotonic() - task['start']:.0f} s")


def progress_display() -> Any:
    """A progress display for long work, on stderr: a bar on a terminal, periodic lines elsewhere."""
    if not sys.stderr.isatty():
        return PlainProgress(sys.stderr)
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                    console=Console(stderr=True), transient=True)
