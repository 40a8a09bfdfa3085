"""What the service keeps of each robot: its last pose, the goal it is executing, its plan."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from ..core.errors import MapValueError


@dataclass(frozen=True)
class PlanOptions:
    """How a plan is asked for, beside its start and goal.

    ``avoid`` / ``forbid`` name rooms or categories (a floor's map only); ``closed`` names door
    ids to treat as closed (a floor) or lifts and stairways out of use (a building); ``cost`` is
    ``"distance"`` (metres) or ``"time"`` (seconds from per-category speeds); ``stairs`` lets a
    building plan take stairs."""

    avoid: tuple[str, ...] = ()
    forbid: tuple[str, ...] = ()
    closed: tuple[int | str, ...] = ()
    cost: str = "distance"
    stairs: bool = False

    def __post_init__(self) -> None:
        if self.cost not in ("distance", "time"):
            raise MapValueError(f"cost: expected 'distance' or 'time', got {self.cost!r}")


@dataclass(frozen=True)
class Pose:
    """A robot's pose in the map frame of ``floor`` (metres, radians; ``floor`` None on a floor's map)."""

    x: float
    y: float
    yaw: float = 0.0
    floor: str | None = None

    def __post_init__(self) -> None:
        for name in ("x", "y", "yaw"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise MapValueError(f"pose.{name}: expected a finite number, got {v!r}")

    def to_json(self) -> dict[str, Any]:
        return {"x": self.x, "y": self.y, "yaw": self.yaw, "floor": self.floor}


@dataclass
class Robot:
    """A robot the service follows: ``plan`` is the JSON of its current plan to ``goal`` from
    its pose when the plan was made (``None`` without a goal); ``error`` why there is none."""

    id: str
    pose: Pose
    goal: str | None = None
    options: PlanOptions = field(default_factory=PlanOptions)
    plan: dict[str, Any] | None = None
    error: str | None = None
    updated: float = 0.0

    def to_json(self) -> dict[str, Any]:
        return {"id": self.id, "pose": self.pose.to_json(), "goal": self.goal, "plan": self.plan,
                "error": self.error, "updated": self.updated}


def plan_signature(plan: dict[str, Any] | None) -> tuple:
    """What makes two plans of one robot the same route: the target, the floors and semantic
    path of each leg (or of the plan), and where it ends (to 0.25 m)."""
    if plan is None:
        return ()
    legs = plan.get("legs")
    paths = tuple((leg["floor"], tuple(leg["semantic_path"])) for leg in legs) if legs is not None \
        else ((None, tuple(plan["semantic_path"])),)
    end = (legs[-1]["waypoints"] if legs is not None else plan["waypoints"])[-1]
    return plan.get("target"), plan.get("goal_floor"), paths, (round(end[0] * 4), round(end[1] * 4))
