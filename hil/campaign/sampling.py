"""The dispersions a campaign draws from, each a small pure function of a numpy Generator: normal (per
component, optionally truncated), uniform, a choice from a list, a uniformly random rotation (all of SO(3)
or within a cone), a uniform direction times a magnitude, and inertias that stay physical."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.optimize import brentq

from hil import quaternion


def normal(rng: np.random.Generator, mean: np.ndarray, sigma: np.ndarray, truncate: float | None) -> np.ndarray:
    """mean + sigma N(0, 1) per component; with `truncate`, each component redrawn until within that many
    sigmas (a truncated normal, drawn by rejection)."""
    z = rng.standard_normal(mean.shape)
    while truncate is not None and np.any(far := np.abs(z) > truncate):
        z[far] = rng.standard_normal(int(far.sum()))
    return mean + sigma * z


def uniform_direction(rng: np.random.Generator) -> np.ndarray:
    """A unit vector uniform on the sphere (a normalised Gaussian vector)."""
    while True:
        v = rng.standard_normal(3)
        n = float(np.linalg.norm(v))
        if n > 1e-9:
            return v / n


def rotation_angle(rng: np.random.Generator, cone: float) -> float:
    """An angle in [0, cone] with the density the Haar measure on SO(3) gives it, (1 - cos phi), by
    inverting its distribution (phi - sin phi) / (c - sin c)."""
    u = rng.uniform()
    total = cone - math.sin(cone)
    if total <= 0.0:
        return 0.0
    return brentq(lambda phi: (phi - math.sin(phi)) / total - u, 0.0, cone, xtol=1e-14)


def rotation(rng: np.random.Generator, cone_deg: float = 180.0) -> np.ndarray:
    """A rotation (scalar-first quaternion) uniform on SO(3), or on the rotations of at most `cone_deg`:
    axis uniform on the sphere, angle from the Haar density restricted to the cone."""
    phi = rotation_angle(rng, math.radians(cone_deg))
    return np.concatenate([[math.cos(phi / 2)], math.sin(phi / 2) * uniform_direction(rng)])


def turned(rng: np.random.Generator, nominal: np.ndarray | Sequence[float], cone_deg: float) -> np.ndarray:
    """The nominal attitude turned by a random rotation within the cone (body axes)."""
    return quaternion.product(rotation(rng, cone_deg), quaternion.normalized(nominal))


def storage_along(direction: np.ndarray, IA: float, Omega_max: float) -> float:
    """The largest momentum three orthogonal wheels, each up to Omega_max, hold along a body direction."""
    return IA * Omega_max / float(np.max(np.abs(direction)))


def inertia(rng: np.random.Generator, I0: np.ndarray, moments_percent: float, axes_deg: float,
            IA: float) -> np.ndarray:
    """I0 with its principal moments each scaled by up to +- moments_percent (uniform) and its principal
    axes turned by a random rotation of angle N(0, axes_deg) about a uniform axis. Redrawn until the body
    is physical: positive definite, each moment no more than the sum of the other two, I0 - IA positive
    definite (Eq. 4)."""
    moments, axes = np.linalg.eigh(I0)
    while True:
        scaled = moments * (1.0 + rng.uniform(-1.0, 1.0, 3) * moments_percent / 100.0)
        angle = math.radians(axes_deg) * rng.standard_normal()
        turn = quaternion.rotation_matrix(np.concatenate([[math.cos(angle / 2)],
                                                          math.sin(angle / 2) * uniform_direction(rng)]))
        new_axes = turn @ axes
        dispersed = new_axes @ np.diag(scaled) @ new_axes.T
        dispersed = (dispersed + dispersed.T) / 2
        triangle = all(scaled[i] <= scaled[(i + 1) % 3] + scaled[(i + 2) % 3] for i in range(3))
        if triangle and np.linalg.eigvalsh(dispersed).min() > IA:
            return dispersed
