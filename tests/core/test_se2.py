import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from intellimove.core.se2 import between, compose, inverse, transform_points, wrap

pose = st.tuples(st.floats(-50, 50), st.floats(-50, 50), st.floats(-math.pi, math.pi)).map(np.array)


def test_compose_by_hand():
    a = np.array([1.0, 2.0, math.pi / 2])
    b = np.array([3.0, 0.0, 0.0])
    assert np.allclose(compose(a, b), [1.0, 5.0, math.pi / 2])
    assert np.allclose(transform_points(a, [[3.0, 0.0], [0.0, 1.0]]), [[1.0, 5.0], [0.0, 2.0]])


@given(pose, pose)
def test_between_inverts_compose(a, b):
    assert np.allclose(compose(a, between(a, b))[:2], b[:2], atol=1e-9)
    assert abs(float(wrap(compose(a, between(a, b))[2] - b[2]))) < 1e-9
    assert np.allclose(compose(a, inverse(a)), 0.0, atol=1e-9)


def test_wrap_range():
    w = wrap(np.array([math.pi, -math.pi, 3 * math.pi, 0.5]))
    assert np.all(w >= -math.pi) and np.all(w < math.pi)
    assert np.isclose(w[3], 0.5)
