"""Semantic planning: goals, modes, costs and metric paths on a semantic map."""

from ..graph.costs import DEFAULT_SPEEDS, CostModel
from .discovery import visiting_order
from .goals import Goal, GoalResolver, ResolvedGoal
from .planner import Plan, RankedRoom, SemanticPlanner

__all__ = [
    "DEFAULT_SPEEDS",
    "CostModel",
    "Goal",
    "GoalResolver",
    "Plan",
    "RankedRoom",
    "ResolvedGoal",
    "SemanticPlanner",
    "visiting_order",
]
