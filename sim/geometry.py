"""Planar poses of the mobile base and the few helpers the controller and the plans need."""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["Pose", "angle_towards", "distance", "normalize_angle"]


def normalize_angle(angle: float) -> float:
    """The angle in radians wrapped into [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True, slots=True)
class Pose:
    """A planar pose in the world frame: position in metres, heading ``theta`` in radians
    (counter-clockwise from the x axis)."""

    x: float
    y: float
    theta: float

    def to_term(self) -> tuple[str, float, float, float]:
        """The pose as an event value, the compound term ``pose(X, Y, Theta)``."""
        return ("pose", float(self.x), float(self.y), float(self.theta))


def distance(a: Pose, b: Pose) -> float:
    """Euclidean distance between the positions of two poses, in metres."""
    return math.hypot(b.x - a.x, b.y - a.y)


def angle_towards(a: Pose, b: Pose) -> float:
    """Direction of the line from the position of ``a`` to that of ``b``, in radians."""
    return math.atan2(b.y - a.y, b.x - a.x)
