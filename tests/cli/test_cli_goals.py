"""Goals and starts that name nothing, through the command line: exit 2 and one stderr line."""

import sys

import pytest

from conftest import TINY_PORTALS, TINY_SPACES, floorplan_xml
from intellimove import cli
from intellimove.io.bundle import save_bundle
from intellimove.pipeline import import_floorplan
from test_cli import assert_one_line_error, run


@pytest.fixture(scope="module")
def bundle(tmp_path_factory):
    folder = tmp_path_factory.mktemp("goals")
    (folder / "f.xml").write_text(floorplan_xml(TINY_SPACES, TINY_PORTALS))
    smap, _ = import_floorplan(folder / "f.xml")
    save_bundle(smap, folder / "B")
    return folder / "B"


def _main(monkeypatch, capsys, *args: str) -> tuple[int, str, str]:
    """Run the CLI's entry point in this process: (exit code, stdout, stderr)."""
    monkeypatch.setattr(sys, "argv", ["intellimove", *args])
    monkeypatch.delenv("INTELLIMOVE_DEBUG", raising=False)
    with pytest.raises(SystemExit) as exited:
        cli.main()
    captured = capsys.readouterr()
    return exited.value.code, captured.out, captured.err


@pytest.mark.parametrize(
    ("goal", "fragment"),
    [
        ("in", "'in' names no object, room or category"),
        ("find a", "'a' names no object"),
        ("chair in", "dangling relation (nothing after 'in')"),
        ("in kitchen", "dangling relation (nothing before 'in')"),
        ("go to", "'to' names no object"),
    ],
)
def test_plan_to_a_goal_naming_nothing_is_one_line(monkeypatch, capsys, bundle, goal, fragment):
    code, out, err = _main(monkeypatch, capsys, "plan", str(bundle), "--from", "office 1", "--to", goal)
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("intellimove: error: goal ") and fragment in lines[0], err
    assert "closest known: '" in lines[0]


@pytest.mark.parametrize("obj", ["in", "the", "chair in", "find a"])
def test_rank_rooms_of_nothing_is_one_line(monkeypatch, capsys, obj):
    code, out, err = _main(monkeypatch, capsys, "rank-rooms", obj, "--rooms", "kitchen,bedroom")
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"intellimove: error: OBJECT {obj!r}") and "closest known" in err


def test_from_and_from_xy_together_is_one_line_naming_both(bundle):
    proc = run("plan", bundle, "--from", "office 1", "--from-xy", "3", "1", "--to", "kitchen")
    assert_one_line_error(proc, "--from ", "--from-xy", "both")
    assert proc.stdout == ""


def test_neither_start_is_one_line(monkeypatch, capsys, bundle):
    code, _, err = _main(monkeypatch, capsys, "plan", str(bundle), "--to", "kitchen")
    assert code == 2 and err == ("intellimove: error: give exactly one of --from and --from-xy as the start "
                                 "(neither was given)\n")


def test_start_naming_nothing_is_one_line(monkeypatch, capsys, bundle):
    code, _, err = _main(monkeypatch, capsys, "plan", str(bundle), "--from", "the", "--to", "kitchen")
    assert code == 2 and len(err.strip().splitlines()) == 1 and "'the' names no object" in err


@pytest.mark.parametrize("goal", ["room 3", "office 12", "corridor 9"])
def test_plan_to_a_room_the_map_lacks_is_one_line(monkeypatch, capsys, bundle, goal):
    code, out, err = _main(monkeypatch, capsys, "plan", str(bundle), "--from", "office 1", "--to", goal)
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"intellimove: error: goal {goal!r}: this map has no room named")
    assert "closest room names: 'corridor" in lines[0] or "closest room names: 'office" in lines[0], err
