"""Momentum steering at rest (firmware_model.steering): the turns that bring the stored momentum, in body
axes, to where the target has it along arcs that keep every wheel within its speed limit, checked with
the firmware's own Eq. 14 and Eq. 15 and by sampling every arc; and the planner's route through them from
a start at rest that neither the direct nor the half-way slew can fly (beyond_envelope's case 54, stopped
in SAFE: the momentum |h| = 1.27 of what a wheel holds at its margin)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_model.attitude import body_momentum, reduced_attitude, relative_to_target
from firmware_model.steering import directions, route, turning
from hil import quaternion

unit = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).map(np.array).filter(
    lambda v: np.linalg.norm(v) > 0.1).map(lambda v: v / np.linalg.norm(v))


def inertial_to_body(q: np.ndarray) -> np.ndarray:
    """C(q) from the whole quaternion, by the bench's own quaternion code (not the firmware's Eq. 14 on the
    reduced parameters, whose scalar part loses the digits of a turn within 1e-7 of half a turn)."""
    return quaternion.rotation_matrix(q).T


@given(unit, unit)
def test_a_turn_brings_the_vector_where_it_is_asked(u, v):
    assert np.allclose(inertial_to_body(turning(u, v)) @ u, v, atol=1e-9)


def test_half_a_turn_brings_a_vector_to_its_opposite():
    for u in np.eye(3):
        assert np.allclose(inertial_to_body(turning(u, -u)) @ u, -u, atol=1e-12)


def arc_peak(u: np.ndarray, v: np.ndarray) -> float:
    """The largest component along the arc from u to v, on a grid ten times finer than the route's check."""
    angle = math.acos(max(-1.0, min(1.0, float(u @ v))))
    if angle < 1e-12:
        return float(np.max(np.abs(u)))
    w = v - (u @ v) * u
    w /= np.linalg.norm(w)
    s = np.linspace(0.0, angle, 331)[:, None]
    return float(np.max(np.abs(np.cos(s) * u + np.sin(s) * w)))


@settings(max_examples=300)
@given(unit, unit, st.floats(0.0, 0.999))
def test_a_route_exists_below_sqrt2_of_a_wheels_storage_and_keeps_every_arc_inside(start, end, share):
    """|h| = `held` times a wheel's limit: the bound on each unit component is 1 / held. A start and an
    end inside it are joined (the corners' regions meet while held < sqrt 2), every arc inside to the
    route check's resolution. `held` is drawn from 1 to the most that keeps both inside (at most 1.4),
    not filtered: most pairs of directions are outside 1 / 1.4 (a health check failed on it)."""
    largest = max(np.max(np.abs(start)), np.max(np.abs(end)))
    held = 1.0 + share * (min(1.4, 1.0 / largest) - 1.0)
    bound = max(1.0 / held, largest)  # 1 / (1 / x) may round below x: both stay inside
    dirs = directions(start, end, bound)
    assert dirs is not None
    assert np.allclose(dirs[0], start) and np.allclose(dirs[-1], end)
    assert all(arc_peak(u, v) <= bound + 2e-3 for u, v in zip(dirs, dirs[1:], strict=False))


def test_an_end_whose_largest_component_is_the_bound_is_reached():
    """The bound exactly an end's largest component (hypothesis found it in a clean clone's CI): the arc to
    it is inside, but the end normalised again, and the arc's last point rebuilt from sines and cosines,
    land a few ulps past the bound, and the route was refused. Likewise for a start at the bound."""
    start = np.array([0.0, 0.5, 0.5]) / np.linalg.norm([0.0, 0.5, 0.5])
    end = np.array([0.0, 0.3, 2.86102294921875e-08]) / np.linalg.norm([0.0, 0.3, 2.86102294921875e-08])
    for a, b in ((start, end), (end, start)):
        dirs = directions(a, b, float(np.max(np.abs(end))))
        assert dirs is not None and np.allclose(dirs[0], a) and np.allclose(dirs[-1], b)


def test_beyond_sqrt2_the_octants_are_cut_apart():
    bound = 1.0 / 1.5
    start, end = np.array([1.0, 1.0, 1.0]) / math.sqrt(3), np.array([1.0, -1.0, -1.0]) / math.sqrt(3)
    assert directions(start, end, bound) is None


def test_the_routes_last_attitude_holds_the_momentum_as_the_target_does():
    """From case 54's rest (h in body axes (9.55, -22.14, -29.15) N m s, the target's (18.73, 23.07,
    23.41), a wheel's limit 29.85 N m s): every waypoint keeps |h| and, on its way, every component
    within the limit; at the last, h is where the target has it."""
    h_inertial = np.array([18.7277256825555, 23.072391753373573, 23.408491627149658])  # the target's frame
    attitude = np.array([-0.31616695137396283, 0.4315656570527164, 0.6017356992439842, -0.5930461118386201])
    target = np.array([1.0, 0.0, 0.0, 0.0])
    limit = 0.95 * 6000 * math.pi / 30 * 0.05

    def held(q: np.ndarray) -> np.ndarray:
        return body_momentum(reduced_attitude(relative_to_target(q, target)), h_inertial)  # Eq. 15

    start = held(attitude)
    assert np.allclose(start, [9.55252470862808, -22.142519061782114, -29.145815686135638], atol=1e-6)
    waypoints = route(attitude, start, h_inertial, limit)
    assert waypoints is not None and len(waypoints) == 3  # through two corners
    previous = start
    for q in waypoints:
        now = held(q)
        assert math.isclose(np.linalg.norm(now), np.linalg.norm(start), rel_tol=1e-12)
        assert arc_peak(previous / np.linalg.norm(previous), now / np.linalg.norm(now)) * np.linalg.norm(now) <= \
            limit * (1 + 1e-3)
        previous = now
    assert np.allclose(held(waypoints[-1]), h_inertial, atol=1e-9)
