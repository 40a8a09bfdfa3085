import math

import numpy as np
import pytest

from intellimove.core.errors import RecordingFormatError
from intellimove.io.carmen import read_carmen
from intellimove.io.recording import read_recording


def flaser(t, ranges=(1.0, 2.0, 81.83, 3.0), odom=(1.0, 2.0, 0.5)):
    r = " ".join(str(v) for v in ranges)
    x, y, th = odom
    return f"FLASER {len(ranges)} {r} {x} {y} {th} {x} {y} {th} {t} host {t + 0.001}"


def robotlaser(t, ranges=(1.0, 2.0, 3.0), laser=(1.0, 0.0, math.pi / 2), robot=(1.0, -0.2, math.pi / 2)):
    r = " ".join(str(v) for v in ranges)
    return (f"ROBOTLASER1 0 -1.5707963 3.1415926 0.0174533 8.0 0.01 0 {len(ranges)} {r} 0 "
            f"{laser[0]} {laser[1]} {laser[2]} {robot[0]} {robot[1]} {robot[2]} 0.1 0.0 0.5 0.3 0 {t} host {t}")


def write(tmp_path, *lines, name="log.clf"):
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


def test_flaser_fields_angles_and_no_return(tmp_path):
    rec = read_carmen(write(tmp_path, "# comment", "", "PARAM robot_frontlaser_offset 0.25", "NEFF 12",
                            flaser(10.5), flaser(11.5, odom=(1.5, 2.0, 0.6))))
    assert len(rec.scans) == 2 and rec.warnings == ()
    s = rec.scans[0]
    assert s.timestamp == 10.5 and s.odometry == (1.0, 2.0, 0.5)
    assert s.angles.tolist() == pytest.approx(np.radians([-90, -45, 0, 45]).tolist())   # even n: pi / n apart
    assert s.valid().tolist() == [True, True, False, True]                               # 81.83 m: no return
    assert s.sensor_offset == (0.25, 0.0, 0.0)
    assert s.points(frame="sensor")[0] == pytest.approx([0.0, -1.0], abs=1e-12)
    assert s.points()[0] == pytest.approx([0.25, -1.0], abs=1e-12)
    assert s.source.endswith("log.clf:5")
    assert rec.scan_odometry().tolist() == [[1.0, 2.0, 0.5], [1.5, 2.0, 0.6]]
    assert rec.duration == 1.0
    odd = read_carmen(write(tmp_path, flaser(1.0, ranges=(1.0,) * 181), name="odd.log"))
    assert odd.scans[0].angles[[0, 90, 180]].tolist() == pytest.approx([-math.pi / 2, 0.0, math.pi / 2])


def test_robotlaser_gives_the_laser_offset_and_odometry(tmp_path):
    rec = read_carmen(write(tmp_path, robotlaser(3.0), "RAWLASER1 0 -1.57 3.14 0.0175 8.0 0.01 0 1 1.0 0 3.0 h 3.0"))
    s = rec.scans[0]
    assert s.odometry == (1.0, -0.2, math.pi / 2)
    assert s.sensor_offset == pytest.approx((0.2, 0.0, 0.0))   # laser 0.2 m ahead of the base
    assert s.range_max == 8.0 and s.angle_min == pytest.approx(-1.5707963)
    assert any("ignored 1 RAWLASER1" in w for w in rec.warnings)


def test_rawlaser_takes_odometry_from_odom_lines(tmp_path):
    rec = read_carmen(write(tmp_path,
                            "ODOM 0 0 0 0 0 0 1.0 h 1.0", "ODOM 1 0 0.2 0 0 0 2.0 h 2.0",
                            "RAWLASER1 0 -1.57 3.14 0.0175 8.0 0.01 0 2 1.0 2.0 0 1.5 h 1.5"))
    assert rec.scans[0].odometry is None
    assert rec.scan_odometry()[0].tolist() == pytest.approx([0.5, 0.0, 0.1])


def test_out_of_order_scans_are_sorted_and_gaps_reported(tmp_path):
    times = [1.0, 2.0, 4.0, 3.0, 5.0, 6.0, 30.0, 31.0]
    rec = read_carmen(write(tmp_path, *(flaser(t) for t in times)))
    assert rec.timestamps.tolist() == sorted(times)
    assert rec.scans[3].source.endswith(":3")          # the scan of line 3 (t=4) comes after t=3
    assert any("1 scan(s) had timestamps earlier" in w for w in rec.warnings)
    gap = [w for w in rec.warnings if "gap" in w]
    assert len(gap) == 1 and "24.00 s after t=6.000" in gap[0]
    assert read_carmen(write(tmp_path, *(flaser(t) for t in times)), gap_seconds=100).warnings[-1].startswith("1 scan")


@pytest.mark.parametrize(("line", "fragments"), [
    ("FLASER 4 1.0 2.0 x 3.0 1 2 0.5 1 2 0.5 10 host 10", [":2:", "range 3", "'x'", "expected a number"]),
    ("FLASER 4 1.0 2.0 3.0", [":2:", "FLASER line has 4 fields, expected at least 5", "4 range readings"]),
    ("FLASER 4 1.0 2.0 3.0 4.0 1 2 0.5 1 2", [":2:", "odom_theta"]),
    ("FLASER 2.5 1 2", [":2:", "num_readings", "a count"]),
    ("FLASER 2 1.0 nan 1 2 3 1 2 3 10 h 10", [":2:", "range 2", "finite"]),
    ("FLASER 2 1.0 2.0 1 2 3 1 2 3 later h 10", [":2:", "ipc_timestamp", "'later'"]),
    ("ODOM 1 2", [":2:", "ODOM line has 2 fields", "tv rv accel"]),
    ("LIDAR 3 1 2 3", [":2:", "unknown message type 'LIDAR'", "FLASER, ROBOTLASER1"]),
    ("ROBOTLASER1 0 -1.57 3.14 0.0175 8.0 0.01 0 2 1.0 2.0 0 1 2 3", [":2:", "ROBOTLASER1", "expected at least"]),
])
def test_malformed_lines_name_file_line_and_field(tmp_path, line, fragments):
    path = write(tmp_path, flaser(1.0), line)
    with pytest.raises(RecordingFormatError) as info:
        read_carmen(path)
    msg = str(info.value)
    assert str(path) in msg
    for f in fragments:
        assert f in msg, msg


def test_empty_missing_and_binary_logs(tmp_path):
    with pytest.raises(RecordingFormatError, match="no laser scans found"):
        read_carmen(write(tmp_path, "# nothing", "ODOM 0 0 0 0 0 0 1 h 1"))
    with pytest.raises(RecordingFormatError, match="does not exist"):
        read_carmen(tmp_path / "none.log")
    (tmp_path / "bin.log").write_bytes(b"\xff\xfe\x00FLASER")
    with pytest.raises(RecordingFormatError, match="not a text CARMEN log"):
        read_carmen(tmp_path / "bin.log")
    with pytest.raises(RecordingFormatError, match="no pose and the log has no ODOM"):
        read_carmen(write(tmp_path, "RAWLASER1 0 -1.57 3.14 0.0175 8.0 0.01 0 1 1.0 0 1.5 h 1.5"))


def test_read_recording_dispatches_by_kind(tmp_path):
    assert len(read_recording(write(tmp_path, flaser(1.0))).scans) == 1
    with pytest.raises(RecordingFormatError, match="recording does not exist"):
        read_recording(tmp_path / "nope.log")
    with pytest.raises(RecordingFormatError, match="not a ROS 2 bag"):
        read_recording(tmp_path)
