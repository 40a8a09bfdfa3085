"""Two real benchmark maps (Bormann et al. 2016), when ../shared/data is there."""

from pathlib import Path

import pytest

from intellimove.evaluation.rooms import rooms_from_ground_truth, score
from intellimove.io.image_map import load_image_map, read_grey_image
from intellimove.rooms import METHODS, segment_rooms

BENCH = (Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "room_segmentation").resolve()
needs_benchmark = pytest.mark.skipif(not (BENCH / "lab_d_scan.png").is_file(),
                                     reason=f"room segmentation benchmark maps not found at {BENCH}")


def scored(name: str, variant: str, method: str):
    truth = rooms_from_ground_truth(read_grey_image(BENCH / f"{name}_gt_segmentation.png"))
    grid = load_image_map(BENCH / (f"{name}.png" if variant == "plain" else f"{name}_furnitures.png"), 0.05)
    return score(segment_rooms(grid, method).labels, truth)


@needs_benchmark
@pytest.mark.parametrize(("name", "variant", "recall", "precision"), [
    ("lab_d_scan", "plain", 0.95, 0.93),
    ("lab_d_scan", "furnished", 0.90, 0.88),
    ("Freiburg52_scan", "plain", 0.95, 0.90),
    ("Freiburg52_scan", "furnished", 0.88, 0.90),
])
def test_constriction_on_real_maps(name, variant, recall, precision):
    s = scored(name, variant, "constriction")
    assert s.recall >= recall and s.precision >= precision, s


@needs_benchmark
@pytest.mark.parametrize("method", [m for m in METHODS if m != "constriction"])
def test_reference_methods_on_a_real_map(method):
    s = scored("Freiburg52_scan", "plain", method)
    assert s.recall >= 0.8 and s.precision >= 0.6, s
