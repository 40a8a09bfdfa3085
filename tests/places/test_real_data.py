"""The shipped priors against the shared real data (skipped when it is absent)."""

import json

import pytest

from conftest import SHARED_DATA
from intellimove.places.priors import shipped_document

R2V = SHARED_DATA / "floorplans" / "r2v"
needs_data = pytest.mark.skipif(not (SHARED_DATA / "discovery" / "procthor_object_room.csv").is_file()
                                or not R2V.is_dir(), reason=f"shared discovery/R2V data not found under {SHARED_DATA}")


@needs_data
def test_shipped_priors_are_what_the_build_script_makes_of_the_data():
    from intellimove.places.build import build_priors

    rebuilt = json.loads(json.dumps(build_priors(SHARED_DATA)))
    assert rebuilt == shipped_document("priors.json")


@needs_data
def test_r2v_plans_import_and_fixtures_land_in_their_rooms():
    from intellimove.importers.r2v import rasterise_wallplan
    from intellimove.io.floorplan_r2v import read_r2v

    plans = sorted(R2V.glob("*.txt"))[:10]
    toilets = in_bath = 0
    for p in plans:
        result = rasterise_wallplan(read_r2v(p))
        smap, report = result.map, result.report
        assert report.interior_doors > 0 and 20 <= smap.provenance["pixels_per_metre"] <= 250
        for o in smap.objects.values():
            if o.label == "toilet" and o.room is not None:
                toilets += 1
                in_bath += smap.rooms[o.room].category == "bathroom"
    assert toilets >= 8 and in_bath / toilets >= 0.9
