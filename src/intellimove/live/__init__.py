"""Maps held live beside a robot: :class:`MapService` (versions, a durable journal, events,
robots' plans) -- what ``intellimove serve`` puts behind HTTP (:mod:`intellimove.service`)."""

from .robots import PlanOptions, Pose, Robot
from .service import COMPACT_EVERY, MapService, ServiceUnavailable, open_services

__all__ = ["COMPACT_EVERY", "MapService", "PlanOptions", "Pose", "Robot", "ServiceUnavailable", "open_services"]
