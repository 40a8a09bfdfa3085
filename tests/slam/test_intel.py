"""Real data: the first part of the Intel Research Lab log (skipped when the shared data is absent)."""

import dataclasses

import numpy as np
import pytest

from conftest import SHARED_DATA
from intellimove.core.recording import Recording, Trajectory
from intellimove.core.se2 import between
from intellimove.evaluation.odometry import OdometryNoise, noisy_odometry
from intellimove.evaluation.slam import score_relations
from intellimove.io.carmen import read_carmen
from intellimove.io.relations import read_relations
from intellimove.pipeline import map_recording
from intellimove.slam.pose_graph import gtsam_available

INTEL = SHARED_DATA / "slam" / "intel.gfs.log"
RELATIONS = SHARED_DATA / "slam" / "intel.relations"
OFFSET = 976052857.337284

pytestmark = [
    pytest.mark.skipif(not INTEL.is_file() or not RELATIONS.is_file(), reason=f"Intel log not found at {INTEL}"),
    pytest.mark.skipif(not gtsam_available(), reason="GTSAM not installed (pip install 'intellimove[slam]')"),
]


def test_intel_slice_with_noisy_odometry():
    full = read_carmen(INTEL)
    assert len(full.scans) == 910
    n = 160
    stored = full.scan_odometry()[:n]
    odo = noisy_odometry(stored, OdometryNoise.level(0.05, 3.0), seed=0)
    scans = tuple(dataclasses.replace(s, odometry=tuple(o)) for s, o in zip(full.scans[:n], odo, strict=True))
    result = map_recording(Recording(scans, (), (), str(INTEL)))
    poses = result.trajectory.poses
    # the relations inside the slice: better than the stored GMapping poses
    rel = read_relations(RELATIONS)
    ours = score_relations(result.trajectory, rel, time_offset=OFFSET).distinct()
    gmapping = score_relations(Trajectory(full.timestamps[:n], stored), rel, time_offset=OFFSET).distinct()
    assert len(ours) >= 5
    assert ours.translational_mean < min(gmapping.translational_mean, 0.04)
    # consecutive motion agrees with GMapping's to a few centimetres; the noisy odometry does not
    step_ours = between(poses[:-1], poses[1:])
    step_gm = between(stored[:-1], stored[1:])
    step_odo = between(odo[:-1], odo[1:])
    assert np.median(np.hypot(*(step_ours - step_gm)[:, :2].T)) < 0.03
    assert np.median(np.hypot(*(step_odo - step_gm)[:, :2].T)) > 0.03
    assert result.grid.occupied.sum() > 2000
