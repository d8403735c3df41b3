"""The paper's reset policy for a saturated wheel: which saturations are news, when a re-plan from the
saturated state is due (at most once every reset_interval), and the share of the wheels' torque the plans
may use, lowered after each saturation. No mode logic: the mode machine decides whether to re-plan."""

from __future__ import annotations

import numpy as np

from firmware_model.planner import TORQUE_MARGIN

LEARNED_MARGIN = 0.8  # each re-plan after a saturation asks this much less of the wheels than the last
LOWEST_MARGIN = 0.3


class SaturationPolicy:
    def __init__(self, reset_interval: float) -> None:
        self.reset_interval = reset_interval
        self.saturated = np.zeros(3, dtype=bool)
        self._last_clamped = np.full(3, -np.inf)  # when each wheel was last saturated
        self._next_reset = -np.inf  # re-plans while saturated or off target: no more often than reset_interval
        self.margin = TORQUE_MARGIN  # of the wheels' torque the plans use; lowered when they gave less

    def clamped(self, time: float, clamped: np.ndarray) -> list[int]:
        """The wheels the driver clamped this step; returns those whose saturation is news: free of it for a
        reset_interval (a regulator frozen while saturated lets a wheel in and out of it cycle by cycle)."""
        quiet = time - self._last_clamped > self.reset_interval
        news = [int(i) for i in np.flatnonzero(clamped & quiet)]
        self._last_clamped[clamped] = time
        self.saturated = clamped.copy()
        return news

    def reset_due(self, time: float) -> bool:
        return time >= self._next_reset

    def replanned(self, time: float) -> None:
        """A re-plan was asked: the next one no sooner than reset_interval from now."""
        self._next_reset = time + self.reset_interval

    def ask_less(self) -> None:
        self.margin = max(LOWEST_MARGIN, self.margin * LEARNED_MARGIN)
