"""Momentum steering at rest: the attitudes through which a body at rest turns its stored momentum, in
body axes, to where the target has it, without a wheel past its speed limit. At rest the wheels hold all
the momentum, h = IA Omega in body axes (Eq. 2 with omega = 0), and a slow eigenaxis turn moves h along a
great circle of the sphere |h| = const; each wheel's limit bounds its component, a cube. A start whose
direct or half-way slew would take h out of the cube turns it along arcs through the octants' corner
directions (1, +-1, +-1)/sqrt(3), whose arcs between neighbours peak at (1, 1, 0)/sqrt(2): inside the
cube whenever |h| <= sqrt(2) times a wheel's limit (beyond that the corners' regions are cut apart, and
no route at rest exists). The last turn, about h itself, leaves it where it is: from the attitude where
h is as the target has it, to the target."""

from __future__ import annotations

import math

import numpy as np

from firmware_model.attitude import compose, cross

ARC_SAMPLES = 33  # points along an arc where its components are checked
LARGEST_TURN = math.radians(120.0)  # a longer turn of the route is split in two (gamma0 stays >= 0.5)
ROUNDING = 1e-12  # a component this far past the bound is on it: a unit vector normalised again, an arc's
# end rebuilt from sines and cosines, land a few ulps either side of where they are


def inside(u: np.ndarray, v: np.ndarray, bound: float) -> bool:
    """Does the great circle arc from unit vector u to v keep every component within `bound`?"""
    angle = math.acos(max(-1.0, min(1.0, float(u @ v))))
    if angle < 1e-12:
        return bool(np.max(np.abs(u)) <= bound + ROUNDING)
    w = v - (u @ v) * u
    if np.linalg.norm(w) < 1e-12:  # opposite: no one arc joins them
        return False
    w /= np.linalg.norm(w)
    s = np.linspace(0.0, angle, ARC_SAMPLES)[:, None]
    return bool(np.max(np.abs(np.cos(s) * u + np.sin(s) * w)) <= bound + ROUNDING)


def directions(start: np.ndarray, end: np.ndarray, bound: float) -> list[np.ndarray] | None:
    """Unit momentum directions from `start` to `end` (body axes) whose arcs keep every component within
    `bound`: through the corners of the octants between them (one sign changed at a time), shortened
    where an arc skipping corners stays inside; None when the two are not connected inside the bound."""
    start, end = start / np.linalg.norm(start), end / np.linalg.norm(end)
    if np.max(np.abs(end)) > bound + ROUNDING:
        return None
    bound = max(bound, float(np.max(np.abs(start))))  # a start past it (SAFE's hold drifted there) goes no further
    corner = np.where(start >= 0, 1.0, -1.0)
    points = [start, corner / math.sqrt(3.0)]
    for i in range(3):
        if np.sign(end[i] or 1.0) != corner[i]:
            corner = corner.copy()
            corner[i] = -corner[i]
            points.append(corner / math.sqrt(3.0))
    points.append(end)
    route, i = [start], 0
    while i < len(points) - 1:
        j = next(j for j in range(len(points) - 1, i, -1) if inside(points[i], points[j], bound) or j == i + 1)
        if not inside(points[i], points[j], bound):
            return None
        route.append(points[j])
        i = j
    return route


def turning(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The quaternion r of the body's turn that brings a vector's body components from u to v (unit
    vectors): C(r) u = v with C of Eq. 14 (inertial to body), about u x v."""
    axis = cross(u, v)
    norm = float(np.linalg.norm(axis))
    angle = math.atan2(norm, float(u @ v))
    if norm < 1e-12:  # along or against u: no turn, or half a turn about any axis across it
        if u @ v > 0:
            return np.array([1.0, 0.0, 0.0, 0.0])
        axis = cross(u, np.eye(3)[int(np.argmin(np.abs(u)))])
        norm, angle = float(np.linalg.norm(axis)), math.pi
    return np.concatenate([[math.cos(angle / 2)], -math.sin(angle / 2) * axis / norm])


def route(attitude: np.ndarray, h_body: np.ndarray, h_target: np.ndarray, limit: float) -> list[np.ndarray] | None:
    """The attitudes at rest from `attitude` (whose momentum in body axes is h_body) to the one where it is
    h_target (the target's), each turn keeping every component of h within `limit`; the caller turns
    about h from there to the target. None when no such route exists."""
    dirs = directions(h_body, h_target, limit / float(np.linalg.norm(h_body)))
    if dirs is None:
        return None
    attitudes = [np.asarray(attitude, dtype=float)]
    for u, v in zip(dirs, dirs[1:], strict=False):
        attitudes.append(compose(turning(u, v), attitudes[-1]))
    return attitudes[1:]
