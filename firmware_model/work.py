"""Background work of the flight software, done in bounded slices: a generator that yields once per unit
of work (one check of a plan, a stretch of a predicted detumble) and returns its result. The mode machine
advances it a fixed number of units per control step, so a step's work is bounded by a count, not a
clock, and in lock-step a plan takes effect at the cycle its work fixes, whatever the machine."""

from __future__ import annotations

from collections.abc import Generator
from typing import Generic, TypeVar

T = TypeVar("T")
Work = Generator[None, None, T]


def finished(work: Work[T]) -> T:
    """The work done at once, to its end (a test, a prediction made off the flight computer)."""
    while True:
        try:
            next(work)
        except StopIteration as done:
            return done.value


class Task(Generic[T]):
    """A piece of work under way: `advance(units)` does at most that many units; once `done`, `result`
    holds what it returned, or `error` the exception it raised."""

    def __init__(self, work: Work[T]) -> None:
        self._work = work
        self.units = 0  # units done so far
        self.done = False
        self.result: T | None = None
        self.error: Exception | None = None

    def advance(self, units: int) -> int:
        """Do up to `units` units of work; returns how many were done."""
        done = 0
        while not self.done and done < units:
            try:
                next(self._work)
                done += 1
            except StopIteration as end:  # the last stretch of work, done in this call too
                self.done, self.result = True, end.value
                done += 1
            except Exception as error:  # the work's own refusal, kept for the mode machine to act on
                self.done, self.error = True, error
                done += 1
        self.units += done
        return done
