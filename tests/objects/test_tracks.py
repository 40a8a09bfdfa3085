import numpy as np
import pytest

from intellimove.core.semantic_map import ObjectInstance
from intellimove.objects.duplicates import PairEvidence
from intellimove.objects.ids import InstanceIds
from intellimove.objects.tracks import TrackStore

R = 0.01 * np.eye(2)


def store_with(*points, label="chair"):
    st = TrackStore(object_radius=0.25)
    k = st.label_number(label)
    return st, [st.start(np.array(p, float), R, k, 0.0, 2.2, None) for p in points]


def test_a_started_track_is_tentative_and_reads_back():
    st, (s,) = store_with((2.0, 1.0))
    t = st.view(s, 0.9)
    assert (t.id, t.label, t.label_counts, t.x, t.y, t.hits, t.confirmed) == (None, "chair", (("chair", 1),), 2.0,
                                                                               1.0, 1, False)
    assert t.covariance == (0.01, 0.0, 0.01) and st.radius[s] == st.half_side[s] == 0.25
    assert st.confirmed_slots().tolist() == [] and st.within(2.5, 1.0, 0.5).tolist() == [s]


def test_update_is_the_kalman_update_and_counts_the_label():
    st, (s,) = store_with((2.0, 1.0))
    sofa = st.label_number("sofa")
    slots = np.array([s])
    st.update(slots, np.array([[2.2, 1.0]]), R[None], st.P[slots], np.array([sofa]), [(1.0, 0.5, 0.8)], 1.0,
              hit=2.2, cap=3.0)
    assert st.mu[s].tolist() == pytest.approx([2.1, 1.0]) and st.P[s] == pytest.approx(R / 2)
    assert st.hits[s] == 2 and st.logodds[s] == 3.0 and st.last_seen[s] == 1.0
    assert st.label_counts(s) == (("chair", 1), ("sofa", 1)) and st.label_of(s) == "chair"  # a tie: the first label
    assert (st.radius[s], st.half_side[s]) == (0.5, 0.25)


def test_labels_beyond_the_first_columns_and_slots_beyond_the_capacity():
    st = TrackStore(object_radius=0.25, capacity=2)
    slots = [st.start(np.array([float(k), 0.0]), R, st.label_number(f"label {k}"), 0.0, 2.2, None) for k in range(20)]
    assert [st.label_of(s) for s in slots] == [f"label {k}" for k in range(20)]
    assert len(st.live()) == 20 and st.counts.shape[1] >= 20


def test_a_dropped_slot_is_reused_under_a_new_uid():
    st, (a, b) = store_with((2.0, 1.0), (3.0, 1.0))
    uid = st.uid[a]
    st.drop(a)
    assert st.live().tolist() == [b]
    c = st.start(np.array([4.0, 1.0]), R, st.label_number("chair"), 0.0, 2.2, None)
    assert c == a and st.uid[c] != uid and st.hits[c] == 1


def test_absorb_fuses_two_estimates_of_one_object():
    st, (a, b) = store_with((2.0, 1.0), (2.2, 1.0))
    st.absorb(a, b)
    assert st.mu[a].tolist() == pytest.approx([2.1, 1.0]) and st.P[a] == pytest.approx(R / 2)
    assert st.hits[a] == 2 and st.label_counts(a) == (("chair", 2),)


def test_an_input_map_instance_starts_confirmed_and_its_label_counts_once():
    st = TrackStore(object_radius=0.25)
    obj = ObjectInstance("desk#4", "desk", 2.0, 1.0, size=(1.4, 0.7, 0.75))
    s = st.add_instance(obj, (0.01, 0.0, 0.01), 9.0)
    assert st.confirmed[s] and st.from_map[s] and st.instance_id(s) == "desk#4" and st.label_of(s) == "desk"
    assert st.label_counts(s) == () and st.first_seen[s] == -np.inf and (st.radius[s], st.half_side[s]) == (0.7, 0.35)
    assert st.confirmed_near(2.1, 1.0, 0.5) == [s] and st.confirmed_near(2.1, 1.0, 0.5, label="chair") == []


def test_pairs_detected_alone_in_turn_are_one_object_and_pairs_seen_together_two():
    st, (a, b, c) = store_with((2.0, 1.0), (2.4, 1.0), (2.8, 1.0))
    evidence, resolved = PairEvidence(st, radius=1.0, frames=3), []
    for detected, missed in [(a, b), (a, b), (b, a)]:
        evidence.observe(np.array([detected]), np.array([missed]), lambda w, lo: resolved.append((w, lo)))
    assert resolved == [(a, b)]  # a was detected in two of the three frames
    evidence.observe(np.array([b, c]), np.zeros(0, np.int64), lambda w, lo: resolved.append((w, lo)))
    st.confirm(c, "chair#1", fresh=True)
    assert resolved == [(a, b)] and not evidence.possible_duplicate(b) and evidence.possible_duplicate(a)


def test_instance_ids_count_on_from_the_highest_number_and_skip_taken_ones():
    ids = InstanceIds()
    ids.reserve("coffee_table#4")
    ids.reserve("no number")
    assert ids.new("coffee table", taken={"coffee_table#5"}) == "coffee_table#6"
    assert ids.new("a:b c", taken=()) == "a_b_c#1"
