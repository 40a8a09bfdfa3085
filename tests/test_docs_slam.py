"""docs/slam.md's parameter tables list every SLAM and grid parameter with its default."""

import dataclasses
from pathlib import Path

import pytest

from intellimove.slam.loop_closure import LoopClosureConfig
from intellimove.slam.occupancy import OccupancyConfig
from intellimove.slam.slam import SlamConfig

DOC = Path(__file__).resolve().parents[1] / "docs" / "slam.md"


@pytest.mark.parametrize("config", [SlamConfig(), LoopClosureConfig(), OccupancyConfig()])
def test_parameter_tables_match_the_code(config):
    rows = {line.split("|")[1].strip(): line.split("|")[2].strip()
            for line in DOC.read_text().splitlines() if line.startswith("| `")}
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if dataclasses.is_dataclass(value):
            continue
        key = f"`{f.name}`"
        assert key in rows, f"{f.name} is not documented in {DOC.name}"
        shown = f"{value:.4g}" if isinstance(value, float) else repr(value) if isinstance(value, str) else str(value)
        assert rows[key] == shown, (f.name, rows[key], shown)
