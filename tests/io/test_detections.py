import json
import math

import pytest

from intellimove.core.detections import Detection, Frame, Sensor
from intellimove.core.errors import DetectionFormatError
from intellimove.io.detections import POSITION_MODES, read_detections, write_detections

SENSOR = {"x": 1.0, "y": 2.0, "yaw": math.pi / 2, "fov": 1.5708, "range": 4.0}


def write(tmp_path, *records, raw: str | None = None):
    path = tmp_path / "d.jsonl"
    text = raw if raw is not None else "".join(json.dumps(r) + "\n" for r in records)
    path.write_text(text)
    return path


def rec(**kw):
    out = {"time": 0.5, "frame": 1, "sensor": SENSOR, "label": "chair", "confidence": 0.8,
           "position": {"frame": "map", "x": 3.0, "y": 4.0}}
    out.update(kw)
    return {k: v for k, v in out.items() if v is not None}


def test_all_position_forms_land_on_the_same_map_point(tmp_path):
    # sensor at (1, 2) facing +y: a point 2 m ahead and 1 m to the left is map (0, 4)
    path = write(tmp_path,
                 {"format": "intellimove-detections", "version": 1, "source": "test"},
                 rec(position={"frame": "map", "x": 0.0, "y": 4.0}),
                 rec(position={"frame": "sensor", "x": 2.0, "y": 1.0}, covariance=[[0.04, 0.0], [0.0, 0.01]]),
                 rec(position={"frame": "sensor", "range": math.sqrt(5.0), "bearing": math.atan2(1.0, 2.0)},
                     covariance=[[0.01, 0.0], [0.0, 0.0004]], size=[0.5, 0.5, 0.9]))
    log = read_detections(path)
    assert log.header["source"] == "test" and log.lines == 4 and log.n_detections == 3 and not log.skipped
    (frame,) = log.frames
    assert frame.index == 1 and frame.time == 0.5 and frame.sensor == Sensor(1.0, 2.0, math.pi / 2, 1.5708, 4.0)
    for d in frame.detections:
        assert (d.x, d.y) == pytest.approx((0.0, 4.0)) and d.label == "chair" and d.confidence == 0.8
    a, b, c = frame.detections
    assert a.cov is None and [d.line for d in frame.detections] == [2, 3, 4]
    # sensor x (forward) is map +y: the 0.04 variance lands on map y
    assert b.cov == pytest.approx((0.01, 0.0, 0.04))
    # range along the ray, bearing across it, scaled by the range
    r, h = math.sqrt(5.0), math.pi / 2 + math.atan2(1.0, 2.0)
    ux, uy = math.cos(h), math.sin(h)
    vx, vy = -math.sin(h), math.cos(h)
    across = 0.0004 * r * r
    assert c.cov == pytest.approx((0.01 * ux * ux + across * vx * vx, 0.01 * ux * uy + across * vx * vy,
                                   0.01 * uy * uy + across * vy * vy))
    assert c.size == (0.5, 0.5, 0.9)


def test_frames_without_detections_count_and_frames_are_grouped(tmp_path):
    path = write(tmp_path, rec(frame=1), rec(frame=1, label="desk"), {"time": 1.0, "frame": 2, "sensor": SENSOR},
                 rec(time=1.5, frame=3))
    frames = read_detections(path).frames
    assert [(f.index, len(f.detections)) for f in frames] == [(1, 2), (2, 0), (3, 1)]
    # no frame numbers: frames are told apart by time
    path = write(tmp_path, rec(frame=None), rec(frame=None), rec(time=0.75, frame=None))
    assert [(f.index, len(f.detections)) for f in read_detections(path).frames] == [(0, 2), (1, 1)]


@pytest.mark.parametrize(("line", "fragment"), [
    ("{not json", "(line): expected one JSON object, got invalid JSON"),
    ("[1, 2]", "(line): expected one JSON object, got [1, 2]"),
    (json.dumps(rec(time="soon")), 'time: expected a finite number, got "soon"'),
    ('{"time": NaN, "frame": 2, "sensor": {}}', "time: expected a finite number, got NaN"),
    (json.dumps(rec(sensor={**SENSOR, "fov": 0})), "sensor.fov: expected a number > 0.0, got 0"),
    (json.dumps(rec(sensor={k: v for k, v in SENSOR.items() if k != "range"})), "sensor.range: expected a finite"),
    (json.dumps(rec(position={"frame": "camera_link", "x": 1, "y": 2})),
     'position.frame: expected "map" or "sensor", got "camera_link"'),
    (json.dumps(rec(position={"frame": "map", "range": 1, "bearing": 0})), 'expected "sensor" for range and bearing'),
    (json.dumps(rec(position={"frame": "sensor", "x": 1})), "position.y: expected a finite number, got nothing"),
    (json.dumps(rec(position={"frame": "sensor", "x": 1, "y": 2, "range": 3})), "either x and y or range and"),
    (json.dumps(rec(position=None)), "position: expected an object"),
    (json.dumps(rec(label="")), "label: expected a non-empty string"),
    (json.dumps(rec(label=None)), "label: expected a label (the line gives a position)"),
    (json.dumps(rec(confidence=1.5)), "confidence: expected a number <= 1"),
    (json.dumps(rec(covariance=[[1, 2], [2, 1]])), "covariance: expected a positive definite matrix"),
    (json.dumps(rec(covariance=[[1, 0], [0.5, 1]])), "covariance: expected a symmetric matrix"),
    (json.dumps(rec(size=[1, 2])), "size: expected [length, width, height]"),
    (json.dumps(rec(colour="red")), "colour: expected one of the known fields"),
    (json.dumps(rec(frame="7")), 'frame: expected an integer frame number'),
    (json.dumps(rec(time=10 ** 400)), "time: expected a finite number, got 1000"),
    (json.dumps(rec(size=[10 ** 400, 1, 1])), "size: expected [length, width, height]"),
    (json.dumps(rec(covariance=[[10 ** 400, 0], [0, 1]])), "covariance: expected a 2x2 list of finite numbers"),
])
def test_malformed_lines_are_reported_with_file_line_and_field(tmp_path, line, fragment):
    path = write(tmp_path, raw=json.dumps(rec(frame=1)) + "\n\n" + line + "\n" + json.dumps(rec(frame=9)) + "\n")
    with pytest.raises(DetectionFormatError) as err:
        read_detections(path)
    assert str(err.value).startswith(f"{path}:3: ") and fragment in str(err.value), str(err.value)
    log = read_detections(path, skip_invalid=True)
    assert [e.line for e in log.skipped] == [3] and fragment in log.skipped[0].message
    assert [f.index for f in log.frames] == [1, 9]


@pytest.mark.parametrize(("records", "fragment"), [
    ([rec(frame=2), rec(frame=1)], "frame numbers that increase from frame to frame (last was 2)"),
    ([rec(frame=1, time=2.0), rec(frame=2, time=1.0)], "times that never decrease"),
    ([rec(frame=1), rec(frame=1, time=0.75)], "time: expected 0.5 like line 1 of the same frame"),
    ([rec(frame=1), rec(frame=1, sensor={**SENSOR, "x": 9.0})], "sensor: expected the sensor of line 1"),
    ([rec(), {"format": "intellimove-detections", "version": 1}], "format: expected the header to be the first"),
    ([rec(frame=None), rec(frame=4)], "frame: expected no frame number"),
    ([rec(frame=3), rec(frame=None)], "frame: expected an integer frame number"),
])
def test_inconsistent_frames_are_reported(tmp_path, records, fragment):
    path = write(tmp_path, *records)
    with pytest.raises(DetectionFormatError, match=":2: ") as err:
        read_detections(path)
    assert fragment in str(err.value), str(err.value)


def test_header_version(tmp_path):
    path = write(tmp_path, {"format": "intellimove-detections", "version": 2})
    with pytest.raises(DetectionFormatError, match=r":1: version: expected 1 \(this IntelliMove reads version 1\)"):
        read_detections(path)


def test_missing_and_binary_files(tmp_path):
    with pytest.raises(DetectionFormatError, match="does not exist"):
        read_detections(tmp_path / "nope.jsonl")
    path = tmp_path / "b.jsonl"
    path.write_bytes(json.dumps(rec()).encode() + b"\n\xff\xfe\n")
    with pytest.raises(DetectionFormatError, match=r":2: not UTF-8 text"):
        read_detections(path)
    assert [e.line for e in read_detections(path, skip_invalid=True).skipped] == [2]


@pytest.mark.parametrize("mode", POSITION_MODES)
def test_write_then_read_gives_the_same_frames(tmp_path, mode):
    s = Sensor(2.0, -1.0, 0.7, 1.2, 5.0, 0.2)
    frames = [Frame(0, 0.0, s, (Detection("chair", 3.0, 0.5, (0.02, 0.005, 0.01), 0.9, (0.5, 0.5, 0.9)),
                                Detection("sofa", 1.0, 1.0))),
              Frame(1, 0.25, s), Frame(5, 1.0, Sensor(2.0, -1.0, -3.0, 6.283185, 5.0), (Detection("desk", 2.5, -2.0),))]
    n = write_detections(tmp_path / "out.jsonl", frames, position=mode, header={"note": "x"})
    log = read_detections(tmp_path / "out.jsonl")
    assert n == 5 and log.header["note"] == "x"
    assert [(f.index, f.time, len(f.detections)) for f in log.frames] == [(0, 0.0, 2), (1, 0.25, 0), (5, 1.0, 1)]
    for a, b in zip(frames, log.frames, strict=True):
        for da, db in zip(a.detections, b.detections, strict=True):
            assert (db.label, db.x, db.y, db.confidence, db.size) == (da.label, pytest.approx(da.x, abs=2e-6),
                                                                       pytest.approx(da.y, abs=2e-6), da.confidence,
                                                                       da.size)
            if da.cov is None:
                assert db.cov is None
            else:
                assert db.cov == pytest.approx(da.cov, rel=1e-4, abs=1e-9)


def test_write_is_atomic_and_checks_its_folder(tmp_path):
    with pytest.raises(DetectionFormatError, match="does not exist"):
        write_detections(tmp_path / "no" / "x.jsonl", [])
    assert list(tmp_path.iterdir()) == []
