"""The statistics a campaign is judged by: the Wilson score interval of its success rate, and the run
count a success rate needs."""

from __future__ import annotations

import math

Z95 = 1.959963984540054  # the two-sided 95 % quantile of the standard normal


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (Wilson 1927): sound near 0 and 1, unlike the
    normal approximation."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def runs_needed(rate: float) -> int:
    """The fewest runs whose Wilson lower bound, every case passing, reaches `rate` < 1 (n / (n + z^2))."""
    return math.ceil(rate * Z95 * Z95 / (1.0 - rate) - 1e-9)
