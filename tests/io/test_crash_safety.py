"""Writers killed or failing at any moment leave the path holding exactly the old or the new map.

Three ways to interrupt ``save_bundle`` and ``save_map`` over an existing bundle/map:

* SIGKILL at seeded random moments of a forked child that saves in a loop;
* a forked child that dies (``os._exit``, no clean-up) at the k-th rename, link or fsync, for
  every k the save reaches;
* an ``OSError`` raised at the k-th rename, link or fsync in this process.

Each time the path must load as the old or the new map (grids, geometry and semantic
documents compared), and the next save must load as what it saved and leave no hidden file.
"""

from __future__ import annotations

import os
import random
import shutil
import signal
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from conftest import TINY_PORTALS, TINY_SPACES, floorplan_xml
from intellimove.core.grid import OccupancyGrid
from intellimove.core.semantic_map import SemanticMap
from intellimove.io.bundle import load_bundle, save_bundle, semantic_document
from intellimove.io.mapserver import load_map, save_map
from intellimove.pipeline import import_floorplan

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="kills forked writers (POSIX)")

BUNDLE_FILES = ["map.pgm", "map.yaml", "rooms.png", "semantic.json"]
#: The calls at which a write is interrupted (each is a step of the write protocol).
STEPS = ("replace", "rename", "link", "fsync")


@pytest.fixture(scope="module")
def two_maps(tmp_path_factory) -> tuple[SemanticMap, SemanticMap]:
    """An old and a new map of one floor: the same shape, the new one shifted by 1.9 m, with
    other cells occupied, other objects and another provenance (so any mix shows)."""
    plan = tmp_path_factory.mktemp("plan") / "tiny.xml"
    plan.write_text(floorplan_xml(TINY_SPACES, TINY_PORTALS))
    old, _ = import_floorplan(plan, furnished=True, seed=3)
    other, _ = import_floorplan(plan, furnished=True, seed=4)
    data = old.grid.data.copy()
    data[: data.shape[0] // 3] = np.where(data[: data.shape[0] // 3] == 0, 100, data[: data.shape[0] // 3])
    x0, y0, yaw = old.grid.origin
    grid = OccupancyGrid(data, old.grid.resolution, (x0 + 1.9, y0, yaw))
    new = SemanticMap(grid, old.room_labels, old.rooms.values(), old.doors.values(), other.objects.values(),
                      old.edges, old.robot_radius, {**old.provenance, "version": "new"}, old.warnings)
    return old, new


def grid_key(grid: OccupancyGrid) -> tuple:
    return grid.data.tobytes(), grid.shape, grid.resolution, tuple(grid.origin)


def which_bundle(path: Path, maps: tuple[SemanticMap, ...]) -> int:
    """The index in ``maps`` of the map ``path`` loads as (fails if it is none of them)."""
    loaded = load_bundle(path)
    doc = semantic_document(loaded)
    for i, smap in enumerate(maps):
        if (grid_key(loaded.grid) == grid_key(smap.grid) and doc == semantic_document(smap)
                and np.array_equal(loaded.room_labels, smap.room_labels)):
            # the ROS view (map.yaml and the image it names) is the same map
            assert grid_key(load_map(path / "map.yaml")) == grid_key(smap.grid)
            return i
    raise AssertionError(f"{path} loads as neither the old nor the new map")


def which_map(path: Path, grids: tuple[OccupancyGrid, ...]) -> int:
    key = grid_key(load_map(path))
    for i, grid in enumerate(grids):
        if key == grid_key(grid):
            return i
    raise AssertionError(f"{path} loads as neither the old nor the new map")


def hidden(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def assert_clean_bundle(path: Path) -> None:
    assert sorted(p.name for p in path.iterdir()) == BUNDLE_FILES
    assert hidden(path.parent) == []
    assert "image: map.pgm" in (path / "map.yaml").read_text()


def assert_clean_map(folder: Path) -> None:
    assert sorted(p.name for p in folder.iterdir()) == ["map.pgm", "map.yaml"]


def in_child(work: Callable[[], None]) -> int:
    """Fork; the child runs ``work`` and exits without any clean-up. Returns the child's pid."""
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        try:
            work()
        except BaseException:
            os._exit(1)
        os._exit(0)
    return pid


def saves_forever(save: Callable[[int], None], ready: int) -> Callable[[], None]:
    def loop() -> None:
        os.write(ready, b"x")
        i = 1
        while True:
            save(i % 2)
            i += 1
    return loop


def kill_at_random(save: Callable[[int], None], check: Callable[[], int], reset: Callable[[], None],
                   kills: int, seed: int) -> list[int]:
    """SIGKILL a child that saves maps 1, 0, 1, ... at ``kills`` seeded random moments; after
    each kill ``check()`` names the map found, then ``reset()`` saves map 0 again. The moments
    are drawn over the first three saves of the child, however fast this machine saves."""
    rng = random.Random(seed)
    t0 = time.perf_counter()
    reset()
    span = 3 * (time.perf_counter() - t0)
    found = []
    for _ in range(kills):
        r, w = os.pipe()
        pid = in_child(saves_forever(save, w))
        os.close(w)
        os.read(r, 1)  # the child runs
        os.close(r)
        time.sleep(rng.uniform(0.0, span))
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        found.append(check())
        reset()
    return found


def test_sigkill_during_save_bundle_leaves_old_or_new(two_maps, tmp_path):
    path = tmp_path / "b"
    save_bundle(two_maps[0], path)
    found = kill_at_random(lambda i: save_bundle(two_maps[i], path), lambda: which_bundle(path, two_maps),
                           lambda: (save_bundle(two_maps[0], path), assert_clean_bundle(path)), kills=12, seed=16)
    # each kill left the old or the new bundle (which_bundle fails on anything else); where in the
    # save the kills land depends on the machine's load: every step is covered by the injected kills below
    assert len(found) == 12 and set(found) <= {0, 1}


def test_sigkill_during_save_map_leaves_old_or_new(two_maps, tmp_path):
    grids = (two_maps[0].grid, two_maps[1].grid)
    path = tmp_path / "map.yaml"
    save_map(grids[0], path)
    found = kill_at_random(lambda i: save_map(grids[i], path), lambda: which_map(path, grids),
                           lambda: (save_map(grids[0], path), assert_clean_map(tmp_path)), kills=10, seed=61)
    assert len(found) == 10 and set(found) <= {0, 1}


class Interrupt:
    """Patches the protocol's steps (os.replace, os.rename, os.link, os.fsync) so that the
    ``k``-th call runs ``action`` instead; counts the calls."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch, k: int, action: Callable[[str], None]) -> None:
        self.calls, self.k, self.hit = 0, k, None
        for name in STEPS:
            real = getattr(os, name)
            monkeypatch.setattr(os, name, self._wrap(name, real, action))

    def _wrap(self, name: str, real: Callable, action: Callable[[str], None]) -> Callable:
        def step(*args, **kwargs):
            self.calls += 1
            if self.calls == self.k:
                self.hit = name
                action(name)
            return real(*args, **kwargs)
        return step


def fail(name: str) -> None:
    raise OSError(f"injected failure at os.{name}")


def die(name: str) -> None:  # pragma: no cover - runs in the child
    os._exit(3)


def every_step(monkeypatch, save: Callable[[], None], check: Callable[[], int], reset: Callable[[], None],
               *, kill: bool) -> list[int]:
    """Interrupt ``save`` at its 1st, 2nd, ... protocol step until it completes untouched;
    returns what ``check`` found after each interruption (``reset`` restores the old map)."""
    found = []
    for k in range(1, 200):
        with monkeypatch.context() as mp:
            if kill:
                Interrupt(mp, k, die)
                pid = in_child(save)
                status = os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])
                done = status == 0  # the child exits with 3 at the k-th step
            else:
                interrupt = Interrupt(mp, k, fail)
                try:
                    save()
                    done = interrupt.hit is None  # else a failure the writer may ignore (a folder's fsync)
                except OSError as err:
                    assert "injected failure" in str(err)
                    done = False
        found.append(check())
        reset()
        if done:
            assert found[-1] == 1  # the untouched save wrote the new map
            return found
    raise AssertionError("the save never completed")


@pytest.mark.parametrize("kill", [True, False], ids=["killed", "failing"])
def test_each_step_of_save_bundle(two_maps, tmp_path, monkeypatch, kill):
    path = tmp_path / "b"
    save_bundle(two_maps[0], path)
    found = every_step(monkeypatch, lambda: save_bundle(two_maps[1], path), lambda: which_bundle(path, two_maps),
                       lambda: (save_bundle(two_maps[0], path), assert_clean_bundle(path)), kill=kill)
    assert len(found) > 10 and set(found) == {0, 1}
    if kill:  # killed at step k: once the commit point is passed, every later kill leaves the new map
        assert all(f == 1 for f in found[found.index(1):])


@pytest.mark.parametrize("kill", [True, False], ids=["killed", "failing"])
def test_each_step_of_save_map(two_maps, tmp_path, monkeypatch, kill):
    grids = (two_maps[0].grid, two_maps[1].grid)
    path = tmp_path / "map.yaml"
    save_map(grids[0], path)
    found = every_step(monkeypatch, lambda: save_map(grids[1], path), lambda: which_map(path, grids),
                       lambda: (save_map(grids[0], path), assert_clean_map(tmp_path)), kill=kill)
    assert len(found) > 5 and set(found) == {0, 1}
    if kill:
        assert all(f == 1 for f in found[found.index(1):])


def test_a_new_bundle_appears_whole_or_not_at_all(two_maps, tmp_path, monkeypatch):
    path = tmp_path / "new"
    for k in range(1, 200):
        with monkeypatch.context() as mp:
            Interrupt(mp, k, die)
            pid = in_child(lambda: save_bundle(two_maps[1], path))
            done = os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1]) == 0
        if path.exists():
            assert which_bundle(path, two_maps) == 1
        if done:
            break
        if k == 2:
            save_bundle(two_maps[0], tmp_path / "other")  # another bundle's save leaves these leftovers alone
        save_bundle(two_maps[1], path)
        assert_clean_bundle(path)
        assert hidden(tmp_path) == []
        shutil.rmtree(path)
    assert k > 5 and path.is_dir()


def test_leftovers_of_the_old_writer_are_cleaned(two_maps, tmp_path):
    """What the two-rename writer left after a kill (a hidden .tmp copy, the old bundle aside
    in a hidden .old folder) goes with the next save to the same path, and nothing else."""
    path = tmp_path / "b"
    save_bundle(two_maps[0], path)
    for name in (".b.k2j4_x9a.tmp", ".b.abcd1234.old"):
        (tmp_path / name / "b").mkdir(parents=True)
    (tmp_path / ".b.q1w2e3r4.tmp").write_bytes(b"")
    (tmp_path / ".notes").write_text("mine")
    (tmp_path / ".bb.abcd1234.old").mkdir()  # another path's leftover: not ours to clean
    (path / ".map.yaml.x1y2z3w4.tmp").write_text("half a yaml")
    (path / ".map.v-0123456789abcdef.pgm").write_bytes(b"P5")
    save_bundle(two_maps[1], path)
    assert which_bundle(path, two_maps) == 1
    assert sorted(p.name for p in path.iterdir()) == BUNDLE_FILES
    assert hidden(tmp_path) == [".bb.abcd1234.old", ".notes"]


def test_bundles_of_the_old_writer_and_a_changed_image_mode(two_maps, tmp_path):
    """A bundle whose map.yaml names map.png (scale mode) is replaced by a trinary one
    without leaving the old image behind, as the old writer's directory swap did not."""
    path = tmp_path / "b"
    old = two_maps[0]
    data = old.grid.data.copy()
    data[0, 0] = 37
    scale = SemanticMap(OccupancyGrid(data, old.grid.resolution, old.grid.origin), old.room_labels,
                        old.rooms.values(), old.doors.values(), old.objects.values(), old.edges, old.robot_radius,
                        old.provenance, old.warnings)
    save_bundle(scale, path)
    assert sorted(p.name for p in path.iterdir()) == ["map.png", "map.yaml", "rooms.png", "semantic.json"]
    assert which_bundle(path, (scale,)) == 0
    save_bundle(two_maps[1], path)
    assert_clean_bundle(path)
    assert which_bundle(path, two_maps) == 1


# --- output paths are checked before any work ----------------------------------------------
BAD_OUTPUTS = [
    (["slam", "none.log", "-o", "out/map.yaml", "--picture", "afile/pic.png"], "afile/pic.png"),
    (["slam", "none.log", "-o", "out/map.yaml", "--trajectory", "adir"], "adir"),
    (["slam", "none.log", "-o", "adir/map.yaml"], "adir/map.pgm"),  # a folder named map.pgm
    (["simulate-detections", "none", "-o", "det.jsonl", "--truth", "adir"], "adir"),
    (["simulate-detections", "none", "-o", "nodir/det.jsonl"], "nodir/det.jsonl"),
    (["plan", "none", "--from-xy", "1", "1", "--to", "desk", "--render", "nodir/p.png"], "nodir/p.png"),
    (["render", "none", "-o", "nodir/x.png"], "nodir/x.png"),
    (["categorize", "none", "-o", "afile/b"], "afile/b"),
    (["segment", "none.yaml", "-o", "adir.png"], "adir.png"),
    (["build", "none.yaml", "-o", "afile"], "afile"),
    (["build", "none.yaml", "-o", "adir"], "adir"),  # a folder that is not a bundle
    (["import-floorplan", "none.xml", "-o", "afile/deeper/b"], "afile/deeper/b"),
    (["import-dsg", "none.json", "-o", "afile"], "afile"),
    (["import-building", "none.yaml", "-o", "afile"], "afile"),
    (["import-building", "none.yaml", "-o", "adir"], "adir"),  # a folder that holds files
    (["map-objects", "none", "none.jsonl", "-o", "afile/b"], "afile/b"),
    (["export-dsg", "none", "-o", "adir.json"], "adir.json"),
    (["export-ros", "none", "-o", "nodir/bag"], "nodir/bag"),
    (["export-route-graph", "none", "-o", "nodir/g.geojson"], "nodir/g.geojson"),
    (["export-route-graph", "none", "-o", "adir.json"], "adir.json"),
    (["demo", "-o", "afile"], "afile"),
]


@pytest.mark.parametrize(("argv", "named"), BAD_OUTPUTS, ids=[" ".join(a[:1] + a[-2:]) for a, _ in BAD_OUTPUTS])
def test_a_bad_output_path_fails_first_with_one_line_and_writes_nothing(argv, named, tmp_path, monkeypatch,
                                                                       capsys):
    from intellimove import cli

    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("a file")
    for folder in ("adir/map.pgm", "adir.png", "adir.json"):
        (tmp_path / folder).mkdir(parents=True)
    (tmp_path / "adir" / "photo.jpg").write_bytes(b"x")
    before = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*"))
    monkeypatch.setattr("sys.argv", ["intellimove", *argv])
    monkeypatch.delenv("INTELLIMOVE_DEBUG", raising=False)
    with pytest.raises(SystemExit) as exited:
        cli.main()
    err = capsys.readouterr().err
    assert exited.value.code == 2, err
    assert err.count("\n") == 1 and err.startswith(f"intellimove: error: {named}: "), err
    assert "none" not in err  # the output was checked before the missing input was read
    assert sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*")) == before
