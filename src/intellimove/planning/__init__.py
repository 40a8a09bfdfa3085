"""Semantic planning: goals, modes, costs and metric paths on a semantic map."""

from .costs import DEFAULT_SPEEDS, CostModel
from .discovery import FurnishingRanker, RoomRanker, visiting_order
from .goals import Goal, GoalResolver, ResolvedGoal
from .planner import Plan, RankedRoom, SemanticPlanner

__all__ = [
    "DEFAULT_SPEEDS",
    "CostModel",
    "FurnishingRanker",
    "Goal",
    "GoalResolver",
    "Plan",
    "RankedRoom",
    "ResolvedGoal",
    "RoomRanker",
    "SemanticPlanner",
    "visiting_order",
]
