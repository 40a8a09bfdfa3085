import numpy as np
import pytest

from intellimove.core.errors import MapValueError
from intellimove.evaluation.rooms import rooms_from_ground_truth, score


def halves():
    t = np.zeros((20, 20), int)
    t[:, :10] = 1
    t[:, 10:] = 2
    return t


def test_perfect_merged_and_split():
    t = halves()
    s = score(t, t)
    assert (s.recall, s.precision, s.n_rooms, s.n_segments) == (1.0, 1.0, 2, 2)
    s = score(np.ones_like(t), t)  # one segment over both rooms
    assert (s.recall, s.precision) == (1.0, 0.5)
    p = np.arange(400).reshape(20, 20) % 20 // 5 + 1  # each room split in two 100 px bands
    s = score(p, t)
    assert s.n_segments == 0 and s.recall == 0.0  # 100 px parts are at the limit: dropped
    t40, p40 = np.repeat(t, 2, axis=0), np.repeat(p, 2, axis=0)  # now 200 px bands
    s = score(p40, t40)
    assert (s.recall, s.precision, s.n_segments) == (0.5, 1.0, 4)
    p = np.zeros_like(t)
    p[:10] = 1
    p[10:] = 2  # two 200 px bands across both rooms
    s = score(p, t)
    assert (s.recall, s.precision) == (0.5, 0.5)


def test_small_parts_are_ignored_and_labels_outside_rooms_count_against_precision():
    t = halves()
    t[0:3, 0:3] = 3  # a 9 px speck "room"
    p = halves()
    s = score(p, t)
    assert s.n_rooms == 2
    p = np.zeros((20, 20), int)
    p[:, :10] = 1
    t2 = np.zeros((20, 20), int)
    t2[:, :6] = 1  # segment 1 covers room 1 (120 px) and 80 px of no room
    s = score(p, t2)
    assert s.recall == 1.0 and s.precision == pytest.approx(0.6)


def test_ground_truth_rooms_are_bright_8_connected_parts():
    grey = np.full((10, 10), 255, np.uint8)
    grey[:, 5] = 0
    grey[2, 2] = 250  # not > 250: not a room pixel
    labels = rooms_from_ground_truth(grey)
    assert labels.max() == 2 and labels[2, 2] == 0


def test_errors():
    with pytest.raises(MapValueError, match="shape"):
        score(np.zeros((2, 2), int), np.zeros((3, 3), int))
    with pytest.raises(MapValueError, match="2D grey"):
        rooms_from_ground_truth(np.zeros((2, 2, 3), np.uint8))


def test_matched_counts_rooms_covered_one_to_one():
    t = np.zeros((40, 40), int)
    t[:, :10], t[:, 10:20], t[:, 20:] = 1, 2, 3  # two small rooms and a large one
    assert score(t, t).matched == 3
    merged = np.where(t == 3, 3, 1)  # the small rooms in one segment: recall stays 1
    s = score(merged, t)
    assert (s.recall, s.precision, s.matched) == (1.0, 0.75, 1)
    grown = t.copy()
    grown[:, 18:20] = 3  # room 2 loses a fifth of itself to room 3: still each its own
    assert score(grown, t).matched == 3
