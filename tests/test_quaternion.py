"""The bench's quaternion arithmetic: one quaternion by one in floats is the stacked numpy path to the bit
(the same operations in the same order), and both are scipy's composition of rotations."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from hil import quaternion

QUATERNIONS = arrays(float, 4, elements=st.floats(-1.0, 1.0, allow_subnormal=False)).filter(
    lambda q: np.linalg.norm(q) > 1e-3)


@given(QUATERNIONS, QUATERNIONS)
def test_one_by_one_in_floats_is_the_stacked_path_to_the_bit(a, b):
    assert np.array_equal(quaternion.product(a, b), quaternion.product(a[None], b[None])[0])
    assert np.array_equal(quaternion.error(a, b), quaternion.error(a[None], b[None])[0])


@given(QUATERNIONS, QUATERNIONS)
def test_the_product_is_scipys_composition(a, b):
    a, b = quaternion.normalized(a), quaternion.normalized(b)
    scipy = (Rotation.from_quat(np.roll(b, -1)) * Rotation.from_quat(np.roll(a, -1))).as_quat()  # C(a) C(b)
    ours = np.roll(quaternion.product(a, b), -1)
    assert min(np.abs(ours - scipy).max(), np.abs(ours + scipy).max()) < 1e-12
    assert quaternion.error(a, b)[0] >= 0
