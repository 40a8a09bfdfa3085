"""Straight pieces of metric paths: which cells a segment touches, and the simplification."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from intellimove.core.grid import COST_INSCRIBED, COST_LETHAL, Costmap
from intellimove.graph.metric import _sight, segments_clear, simplify


def costmap(data: np.ndarray) -> Costmap:
    return Costmap(data.astype(np.uint8), 0.05, (0.0, 0.0, 0.0), 0.2, 0.2)


def test_segments_clear_exact_cases():
    data = np.zeros((10, 10), np.uint8)
    data[4, 5] = COST_INSCRIBED
    a = np.array([[4, 0], [3, 0], [0, 0], [3, 5], [5, 5], [2, 2]], float)
    b = np.array([[4, 9], [3, 9], [9, 9], [3, 5], [9, 9], [2, 9.6]], float)
    # through the cell; beside it (row 3 only); diagonal through its corner (touches it);
    # a point next to it; diagonal from the cell below-right; off the grid's edge
    assert segments_clear(data, a, b).tolist() == [False, True, False, True, True, False]
    assert segments_clear(data, np.zeros((0, 2)), np.zeros((0, 2))).tolist() == []


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.floats(-1, 60), st.floats(-1, 60), st.floats(-1, 60), st.floats(-1, 60)),
                min_size=1, max_size=8), st.integers(0, 2**31 - 1), st.sampled_from([0.002, 0.02]))
def test_a_clear_segment_touches_no_blocked_cell(segs, seed, density):
    """Every point of a segment called clear (sampled every 1/100 cell) lies on a walkable
    cell, and the one-segment form (with its quick look along long segments) agrees with the
    batch."""
    rng = np.random.default_rng(seed)
    data = np.where(rng.random((60, 60)) < density, COST_LETHAL, 0).astype(np.uint8)
    a = np.array([s[:2] for s in segs])
    b = np.array([s[2:] for s in segs])
    clear = segments_clear(data, a, b)
    cm = costmap(data)
    for p, q, ok in zip(a, b, clear, strict=True):
        assert _sight(cm, tuple(p), tuple(q)) == ok
        if ok:
            t = np.linspace(0.0, 1.0, int(100 * np.abs(q - p).max()) + 2)[:, None]
            cells = np.floor(p + t * (q - p) + 0.5).astype(int)
            assert (cells >= 0).all() and (cells < 60).all()
            assert (data[cells[:, 0], cells[:, 1]] < COST_INSCRIBED).all()


def test_simplify_splits_a_chord_that_would_touch_a_blocked_cell():
    """Douglas-Peucker within half a cell drops the middle point (0.4 cells off the chord),
    but the chord would touch the blocked cell beside it: the point is put back."""
    data = np.zeros((12, 12), np.uint8)
    data[6, 5] = COST_INSCRIBED
    cm = costmap(data)
    pts = np.array([[5.0, 0.0], [5.0, 5.0], [5.8, 10.0]])  # (row, col), cell centres at whole numbers
    assert not segments_clear(data, pts[:1], pts[2:])
    assert len(simplify(costmap(np.zeros_like(data)), pts)) == 2  # with nothing in the way
    assert np.allclose(simplify(cm, pts), pts)
