"""The request bodies of the HTTP API as pydantic models (they give the OpenAPI schema).

Every model is strict: unknown fields, wrong types, NaN and infinities, over-long strings and
lists are refused (422, one line naming the field) before the map service sees the request.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..live.service import MAX_NAME

Text = Annotated[str, Field(min_length=1, max_length=MAX_NAME)]
XY = Annotated[list[float], Field(min_length=2, max_length=2, description="[x, y] in metres, map frame")]
Names = Annotated[list[Text], Field(max_length=256)]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)


class StartBody(Strict):
    """Where a plan starts: a map-frame point, or anything a goal can name."""

    xy: XY | None = None
    name: Text | None = None

    @model_validator(mode="after")
    def _one(self) -> StartBody:
        if (self.xy is None) == (self.name is None):
            raise ValueError('give exactly one of "xy": [x, y] and "name": "..."')
        return self


class PlanBody(Strict):
    """A plan request: ``goal`` from ``start``; ``floor`` is the start's floor on a building."""

    goal: Text
    start: StartBody
    floor: Text | None = None
    avoid: Names = []
    forbid: Names = []
    closed: Annotated[list[int | Text], Field(max_length=256)] = Field(
        default=[], description="door ids (a floor) or lifts and stairways out of use (a building)")
    cost: Literal["distance", "time"] = "distance"
    stairs: bool = False


class RankBody(Strict):
    object: Text
    floor: Text | None = None
    rooms: Names | None = Field(None, description="room categories to rank (default: the map's rooms)")


class DoorBody(Strict):
    state: Literal["open", "closed"]
    floor: Text | None = None


class ObjectBody(Strict):
    """A new object: map frame, metres and radians."""

    label: Text
    x: float
    y: float
    yaw: float = 0.0
    id: Text | None = None
    size: Annotated[list[float], Field(min_length=3, max_length=3)] | None = None
    room: int | None = None
    floor: Text | None = None


class MoveBody(Strict):
    """An object's new place: map frame, metres and radians (``yaw`` kept when absent)."""

    x: float
    y: float
    yaw: float | None = None
    room: int | None = None
    floor: Text | None = None


class RoomBody(Strict):
    name: Text | None = None
    category: Text | None = None
    floor: Text | None = None

    @model_validator(mode="after")
    def _some(self) -> RoomBody:
        if self.name is None and self.category is None:
            raise ValueError('give "name", "category" or both')
        return self


class PoseBody(Strict):
    x: float
    y: float
    yaw: float = 0.0


class RobotBody(Strict):
    """A robot's report: its pose (map frame of ``floor``), and the goal it executes (none: stop
    following one); the plan options as for a plan."""

    pose: PoseBody
    floor: Text | None = None
    goal: Text | None = None
    avoid: Names = []
    forbid: Names = []
    closed: Annotated[list[int | Text], Field(max_length=256)] = []
    cost: Literal["distance", "time"] = "distance"
    stairs: bool = False
