import numpy as np
import pytest

from intellimove.core.errors import RecordingFormatError
from intellimove.core.recording import Trajectory
from intellimove.io.relations import read_relations
from intellimove.io.trajectory import read_trajectory, write_trajectory


def test_relations_file(tmp_path):
    p = tmp_path / "a.relations"
    p.write_text("# t1 t2 x y z roll pitch yaw\n10.5 11.5 0.3 -0.1 0 0 0 0.2\n\n11.5 12.0 0.1 0.0 0.0 0.0 0.0 -0.05\n")
    rel = read_relations(p)
    assert len(rel) == 2
    assert rel.t1.tolist() == [10.5, 11.5] and rel.delta[0].tolist() == [0.3, -0.1, 0.2]
    p.write_text("10.5 11.5 0.3 -0.1 0 0 0 0.2\n10.5 11.5 0.3 -0.1 0 0 0\n")
    with pytest.raises(RecordingFormatError, match=r"a.relations:2: expected 8 fields .* got 7"):
        read_relations(p)
    p.write_text("10.5 11.5 0.3 oops 0 0 0 0.2\n")
    with pytest.raises(RecordingFormatError, match=r"a.relations:1: field 'y' is 'oops'"):
        read_relations(p)
    p.write_text("# only a comment\n")
    with pytest.raises(RecordingFormatError, match="no relations"):
        read_relations(p)


def test_trajectory_round_trip_and_errors(tmp_path):
    traj = Trajectory(np.array([1.0, 2.5]), np.array([[0.0, 1.0, 0.5], [1.25, -2.0, -3.0]]))
    path = write_trajectory(tmp_path / "t.txt", traj, comments=["made by a test"])
    text = path.read_text().splitlines()
    assert text[0] == "# made by a test" and text[1].startswith("# timestamp x y theta")
    back = read_trajectory(path)
    assert back.timestamps.tolist() == [1.0, 2.5] and np.allclose(back.poses, traj.poses)
    assert np.allclose(np.loadtxt(path), np.column_stack([traj.timestamps, traj.poses]))
    assert traj.path_length == pytest.approx(np.hypot(1.25, 3.0))
    (tmp_path / "bad.txt").write_text("1 2 3 4\n5 6 7\n")
    with pytest.raises(RecordingFormatError, match=r"bad.txt:2: expected 4 fields"):
        read_trajectory(tmp_path / "bad.txt")
