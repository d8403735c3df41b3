"""Replay of a recorded run onto a bus, paced by python-can's MessageSync (what `can.player` uses), the
recorded spacing divided by `speed`."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import cast

import can

SKIP = 5.0  # s: a longer pause between two recorded frames is cut to this (a damaged or idle log)


@dataclass(frozen=True)
class _Paced:
    """What MessageSync paces by (the timestamp, scaled) and the frame to send then."""

    timestamp: float
    frame: can.Message


def _scaled(frames: Iterable[can.Message], speed: float) -> Iterator[_Paced]:
    first = None
    for frame in frames:
        first = frame.timestamp if first is None else first
        yield _Paced((frame.timestamp - first) / speed, frame)


def play(frames: Iterable[can.Message], bus: can.BusABC, speed: float | None = 1.0,
         progress: Callable[[int], None] | None = None) -> int:
    """Send frames with their recorded spacing divided by `speed` (None: as fast as possible)."""
    paced = can.MessageSync(cast(Iterable[can.Message], _scaled(frames, speed or 1.0)), timestamps=speed is not None,
                            gap=0.0, skip=SKIP)
    sent = 0
    for item in paced:
        bus.send(cast(_Paced, item).frame)
        sent += 1
        if progress:
            progress(sent)
    return sent
