"""The bench's own quaternion arithmetic (scalar first, the paper's convention of Eqs. 5-6): scenarios
state attitudes with it and the bench scores plant truth with it, independently of the firmware's code."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def from_axis_angle(axis: Sequence[float], angle_deg: float) -> np.ndarray:
    """A rotation by angle about axis (Eq. 5)."""
    e = np.asarray(axis, dtype=float)
    half = math.radians(angle_deg) / 2
    return np.concatenate([[math.cos(half)], math.sin(half) * e / np.linalg.norm(e)])


def normalized(q: np.ndarray | Sequence[float]) -> np.ndarray:
    v = np.asarray(q, dtype=float)
    return v / np.linalg.norm(v)


def product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The quaternion of C(a) C(b) in the convention of Eq. 6; a may be a stack of quaternions (N x 4)."""
    if a.ndim == 1 == b.ndim:
        return np.array(_product(a.tolist(), b.tolist()))
    a0, av, b0, bv = a[..., :1], a[..., 1:], b[..., :1], b[..., 1:]
    return np.concatenate([a0 * b0 - (av * bv).sum(axis=-1, keepdims=True), a0 * bv + b0 * av - np.cross(av, bv)],
                          axis=-1)


def _product(a: Sequence[float], b: Sequence[float]) -> list[float]:
    """`product` of one quaternion by one in floats: numpy's operations in numpy's order (the sum, the
    cross product's terms), so the same bits, at a twentieth of the cost of numpy on 4 elements (the bench
    scores every cycle's truth with it)."""
    a0, a1, a2, a3 = a
    b0, b1, b2, b3 = b
    return [a0 * b0 - (a1 * b1 + a2 * b2 + a3 * b3), a0 * b1 + b0 * a1 - (a2 * b3 - a3 * b2),
            a0 * b2 + b0 * a2 - (a3 * b1 - a1 * b3), a0 * b3 + b0 * a3 - (a1 * b2 - a2 * b1)]


def inverse(q: np.ndarray) -> np.ndarray:
    return np.concatenate([q[..., :1], -q[..., 1:]], axis=-1)


def error(q: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The attitude (or attitudes, N x 4) relative to the target, with a non-negative scalar part."""
    if q.ndim == 1 == target.ndim:
        t0, t1, t2, t3 = target.tolist()
        one = _product(q.tolist(), (t0, -t1, -t2, -t3))
        return np.array(one if one[0] >= 0 else [-x for x in one])
    e = product(q, inverse(target))
    return np.where(e[..., :1] >= 0, e, -e)


def angle(q: np.ndarray) -> np.ndarray:
    """The rotation angle of a unit quaternion (or of each of a stack), in [0, pi]."""
    return 2.0 * np.arctan2(np.linalg.norm(q[..., 1:], axis=-1), np.abs(q[..., 0]))


def angle_to(q: np.ndarray, target: np.ndarray) -> np.ndarray:
    """How far attitude q (or each of a stack) is from the target, rad."""
    return angle(product(q, inverse(target)))


def rotation_matrix(q: np.ndarray) -> np.ndarray:
    """The rotation a unit quaternion turns vectors by (the transpose of C(q), Eq. 6)."""
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
