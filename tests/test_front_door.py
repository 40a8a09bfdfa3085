"""The public API: ``import intellimove as im`` gives what the README uses, lazily."""

import subprocess
import sys

import pytest

import intellimove as im
from intellimove.core import errors


@pytest.mark.parametrize("name", im.__all__)
def test_every_public_name_resolves(name):
    value = getattr(im, name)
    assert value.__doc__, f"intellimove.{name} has no docstring"


def test_errors_are_the_library_s_own():
    assert im.GoalNotFound is errors.GoalNotFound
    assert issubclass(im.MapFormatError, im.IntelliMoveError)


def test_unknown_names_fail_clearly():
    with pytest.raises(AttributeError, match="no attribute 'plan_everything'"):
        _ = im.plan_everything


def test_import_is_cheap():
    code = "import sys, intellimove; print(sorted(m for m in ('cv2', 'scipy', 'matplotlib') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_the_readme_python_example(tmp_path):
    smap = im.import_floorplan(im.example_office_path(), furnished=True)[0]
    im.save_bundle(smap, tmp_path / "office")
    planner = im.SemanticPlanner(im.load_bundle(tmp_path / "office"))
    desk = next(o for o in planner.smap.objects.values() if o.label == "desk")
    plan = planner.plan(planner.smap.rooms[1].anchor, f"desk in {planner.smap.rooms[desk.room].name}")
    assert plan.mode in ("targeted", "multi-target") and plan.semantic_path[-1].startswith("object:desk")
    assert plan.cost > 0 and plan.waypoints.shape[1] == 2


def test_all_lists_every_export():
    assert sorted(im.__all__) == sorted(im._EXPORTS)
