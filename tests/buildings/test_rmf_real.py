"""The shared Open-RMF buildings (skipped when absent): the office level and the hotel's lifts."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from intellimove.importers.rmf import read_rmf_building

RMF = (Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "buildings" / "rmf").resolve()
needs_rmf = pytest.mark.skipif(not RMF.is_dir(), reason=f"shared RMF buildings not found at {RMF}")


@needs_rmf
def test_office_level_rooms_named_from_vertices():
    rb = read_rmf_building(RMF / "office" / "office.building.yaml")
    (level,) = rb.levels
    names = {r.name for r in level.map.rooms.values()}
    assert {"pantry", "lounge"} <= names
    assert rb.lifts == ()  # the office has none
    # the measurements give ~the drawing's scale: the map spans tens of metres, not pixels
    x0, x1, y0, y1 = level.map.grid.extent
    assert 20 < x1 - x0 < 100 and 10 < y1 - y0 < 100


@needs_rmf
def test_hotel_lifts_stop_on_every_level_in_each_levels_frame():
    rb = read_rmf_building(RMF / "hotel" / "hotel.building.yaml")
    assert [lv.name for lv in rb.levels] == ["L1", "L2", "L3"]
    assert sorted(lift.name for lift in rb.lifts) == ["Lift1", "Lift2"]
    by_level = {lv.name: lv for lv in rb.levels}
    for lift in rb.lifts:
        assert [s[0] for s in lift.stops] == ["L1", "L2", "L3"]
        for level, room, *_ in lift.stops:
            assert by_level[level].map.rooms[room].category == "elevator"
        # L2 and L3 share one drawing (same fiducials): the cabin stands at the same point on both
        (_, _, x2, y2, _), (_, _, x3, y3, _) = lift.stops[1:]
        assert math.hypot(x2 - x3, y2 - y3) < 1e-6
    # the two cabins keep their distance on every level (registration is a similarity)
    d = [math.hypot(a[2] - b[2], a[3] - b[3]) for a, b in zip(rb.lifts[0].stops, rb.lifts[1].stops, strict=True)]
    assert max(d) - min(d) < 0.2
