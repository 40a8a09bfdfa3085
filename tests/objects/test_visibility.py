import math

import numpy as np
import pytest

from intellimove.core.detections import Sensor
from intellimove.objects.visibility import LineOfSight, in_view, view_probability
from tinymaps import two_rooms


def test_field_of_view_and_range():
    s = Sensor(0.0, 0.0, math.pi / 2, math.radians(90), 4.0, 0.5)
    pts = np.array([[0.0, 2.0], [0.0, 0.3], [0.0, 4.5], [2.0, 2.1], [2.0, 1.9], [0.0, -2.0]])
    assert in_view(s, pts).tolist() == [True, False, False, True, False, False]
    all_round = Sensor(0.0, 0.0, 0.0, 2 * math.pi, 4.0)
    assert in_view(all_round, pts).tolist() == [True, True, False, True, True, True]


def test_view_probability_of_uncertain_places():
    s = np.array([0.0, 0.0, math.pi / 2, math.radians(90), 4.0, 0.5])  # looking along +y
    pts = np.array([[0.0, 2.0], [0.0, 4.0], [0.0, 0.5], [2.0, 2.0], [0.0, 6.0], [0.0, -2.0]])
    cov = np.array([0.05 ** 2, 0.0, 0.0, 0.05 ** 2]).reshape(2, 2)
    q = view_probability(s, pts, cov)
    assert q[0] == pytest.approx(1.0) and q[1:4] == pytest.approx([0.5, 0.5, 0.5], abs=1e-9)
    assert q[4:] == pytest.approx([0.0, 0.0])
    # one sigma inside the range limit, radially uncertain only: Phi(1); a blurred limit lowers it
    radial = np.diag([1e-12, 0.05 ** 2])
    assert view_probability(s, [0.0, 3.95], radial) == pytest.approx(0.8413, abs=1e-4)
    assert view_probability(s, [0.0, 3.95], radial, range_edge=0.05) == pytest.approx(0.7602, abs=1e-4)
    # tangential uncertainty scales with the range into the bearing: at 2 m, 0.05 m is 1/40 rad
    turned = s.copy()
    turned[2] = math.pi / 4 + 1 / 40  # (0, 2) now 1/40 rad inside the left edge of the view
    assert view_probability(turned, [0.0, 2.0], np.diag([0.05 ** 2, 1e-12])) == pytest.approx(0.8413, abs=1e-4)
    # one place against many sensors (broadcast), and an all-round sensor ignores the bearing
    many = np.array([s, [0.0, 0.0, -math.pi / 2, math.radians(90), 4.0, 0.5], [0.0, 0.0, 0.0, 2 * math.pi, 4.0, 0.5]])
    assert view_probability(many, [0.0, 2.0], cov) == pytest.approx([1.0, 0.0, 1.0])


def test_walls_block_the_line_of_sight_and_the_doorway_does_not():
    smap = two_rooms()
    sight = LineOfSight(smap.grid)
    pts = np.array([[4.0, 1.0], [4.0, 1.6], [2.0, 1.0], [8.0, 1.0]])
    assert sight.clear((1.0, 1.0), pts).tolist() == [False, False, True, False]
    assert sight.clear((1.0, 2.0), pts[:2]).tolist() == [False, True]
    # widened walls: a line grazing the doorway's edge is no longer clear
    grazing = np.array([[4.0, 1.56]])
    assert sight.clear((2.0, 1.56), grazing).tolist() == [True]
    assert LineOfSight(smap.grid, grow=1).clear((2.0, 1.56), grazing).tolist() == [False]
    # an object standing on an obstacle cell is seen when its own footprint is not checked
    assert sight.clear((2.5, 0.5), np.array([[3.05, 1.0]])).tolist() == [False]
    assert sight.clear((2.5, 0.5), np.array([[3.05, 1.0]]), stop_short=0.6).tolist() == [True]
    s = Sensor(1.0, 2.0, 0.0, math.radians(90), 5.0)
    assert sight.visible(s, pts).tolist() == [False, True, True, False]
