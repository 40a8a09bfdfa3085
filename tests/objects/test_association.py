import math

import numpy as np
import pytest

from intellimove.objects.association import CHI2_2_99, assign, association_costs, inverse2, mahalanobis2
from intellimove.objects.existence import ExistenceModel


def test_mahalanobis_against_the_definition():
    rng = np.random.default_rng(0)
    z, m = rng.normal(size=(3, 2)), rng.normal(size=(4, 2))
    a = rng.normal(size=(3, 2, 2))
    r = a @ a.transpose(0, 2, 1) + 0.1 * np.eye(2)
    b = rng.normal(size=(4, 2, 2))
    p = b @ b.transpose(0, 2, 1) + 0.1 * np.eye(2)
    got = mahalanobis2(z, r, m, p)
    for i in range(3):
        for j in range(4):
            d = z[i] - m[j]
            assert got[i, j] == pytest.approx(d @ np.linalg.inv(r[i] + p[j]) @ d)
    assert inverse2(r) == pytest.approx(np.linalg.inv(r))


def test_assignment_is_global_and_new_tracks_cost_new_cost():
    # row 0 is cheapest on column 0, but only row 0 can take column 1
    cost = np.array([[1.0, 2.0], [1.5, np.inf]])
    assert assign(cost, 5.0) == ([(0, 1), (1, 0)], [])
    # a pair dearer than starting a new track is not made
    assert assign(np.array([[6.0, np.inf]]), 5.0) == ([], [0])
    assert assign(np.zeros((0, 3)), 5.0) == ([], [])
    assert assign(np.zeros((2, 0)), 5.0) == ([], [0, 1])


def test_label_cost_and_gate():
    z = np.array([[0.0, 0.0], [0.0, 0.0]])
    r = np.stack([np.eye(2) * 0.01] * 2)
    m = np.array([[0.1, 0.0], [0.0, 0.5]])
    p = np.stack([np.eye(2) * 0.01] * 2)
    share = np.array([[1.0, 0.0], [0.2, 0.8]])  # instance 0: all label 0; instance 1: 20 % label 0
    cost = association_costs(z, r, np.array([0, 1]), m, p, share, label_cost=6.0)
    assert cost[0, 0] == pytest.approx(0.5) and cost[1, 0] == pytest.approx(0.5 + 6.0)
    assert math.isinf(cost[0, 1]) and math.isinf(cost[1, 1])  # 0.5 m away: d2 = 12.5 > 9.21
    assert pytest.approx(-2 * math.log(0.01), rel=1e-4) == CHI2_2_99


def test_existence_model():
    ex = ExistenceModel(p_detect=0.9, p_false=0.1)
    assert ex.hit == pytest.approx(math.log(9.0)) and ex.miss == pytest.approx(-math.log(9.0))
    assert ex.misses_to_delete == math.ceil((ex.maximum - ex.delete) / math.log(9.0))
    assert ex.probability(0.0) == 0.5
    for bad in ({"p_detect": 1.0}, {"p_detect": 0.2, "p_false": 0.3}, {"confirm": 10.0}, {"min_hits": 1}):
        with pytest.raises(ValueError):
            ExistenceModel(**bad)
