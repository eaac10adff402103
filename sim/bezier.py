"""Cubic Bezier curves from a start pose to a goal pose, and the point a follower aims at.

A curve leaves the start along the start's heading and arrives along the goal's: its inner
control points lie on those headings, ``a`` and ``b`` times the distance between start and
goal away from them (Table 1's "parameters of Bezier curve"). Small parameters give a path
close to the straight line with sharp turns at its ends; large ones a wide sweep.

    >>> curve = BezierCurve.between(Pose(0.0, 0.0, 0.0), Pose(2.0, 0.0, 0.0), 0.3, 0.3)
    >>> [round(c, 3) for c in curve.point(0.5)]
    [1.0, 0.0]
    >>> path = curve.path()
    >>> round(path.length, 3), round(path.carrot(0.0, 0.5).x, 1)
    (2.0, 0.5)
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

from .geometry import Pose

__all__ = ["PARAMETER_BOUNDS", "BezierCurve", "SampledPath"]

PARAMETER_BOUNDS = (0.05, 0.8)
"""The smallest and the largest control-point parameter, as fractions of the distance."""

_SAMPLES = 200  # points along a curve; 2 cm apart on a 4 m curve


@dataclass(frozen=True)
class BezierCurve:
    """A cubic Bezier curve in the plane given by its four control points ``(x, y)``."""

    p0: tuple[float, float]
    p1: tuple[float, float]
    p2: tuple[float, float]
    p3: tuple[float, float]

    @classmethod
    def between(cls, start: Pose, goal: Pose, a: float, b: float) -> BezierCurve:
        """The curve from ``start`` to ``goal`` whose inner control points lie ``a`` and ``b``
        times the distance ahead of the start and behind the goal, along their headings."""
        d = math.hypot(goal.x - start.x, goal.y - start.y)
        return cls((start.x, start.y),
                   (start.x + a * d * math.cos(start.theta), start.y + a * d * math.sin(start.theta)),
                   (goal.x - b * d * math.cos(goal.theta), goal.y - b * d * math.sin(goal.theta)),
                   (goal.x, goal.y))

    def point(self, t: float) -> tuple[float, float]:
        """The point at curve parameter ``t`` in [0, 1]."""
        u = 1.0 - t
        w = (u * u * u, 3.0 * u * u * t, 3.0 * u * t * t, t * t * t)
        points = (self.p0, self.p1, self.p2, self.p3)
        return (sum(k * p[0] for k, p in zip(w, points, strict=True)),
                sum(k * p[1] for k, p in zip(w, points, strict=True)))

    def heading(self, t: float) -> float:
        """The direction of travel at ``t``: the derivative's, or, where it vanishes (coincident
        control points), that of the chord from the start to the goal."""
        u = 1.0 - t
        w = (-3.0 * u * u, 3.0 * u * u - 6.0 * u * t, 6.0 * u * t - 3.0 * t * t, 3.0 * t * t)
        points = (self.p0, self.p1, self.p2, self.p3)
        dx = sum(k * p[0] for k, p in zip(w, points, strict=True))
        dy = sum(k * p[1] for k, p in zip(w, points, strict=True))
        if math.hypot(dx, dy) < 1e-9:
            dx, dy = self.p3[0] - self.p0[0], self.p3[1] - self.p0[1]
        return math.atan2(dy, dx)

    def path(self, samples: int = _SAMPLES) -> SampledPath:
        """The curve as poses at ``samples`` + 1 evenly spaced parameters, headings along it."""
        ts = [k / samples for k in range(samples + 1)]
        return SampledPath([Pose(*self.point(t), self.heading(t)) for t in ts])


class SampledPath:
    """A path as a polyline of poses, with the arc length to each, for a follower that aims
    at the point some way ahead of its progress along it (a pure-pursuit carrot)."""

    def __init__(self, poses: list[Pose]) -> None:
        if len(poses) < 2:
            raise ValueError(f"a path needs at least two poses, got {len(poses)}")
        self.poses = poses
        self.lengths = [0.0]
        for p, q in zip(poses, poses[1:], strict=False):
            self.lengths.append(self.lengths[-1] + math.hypot(q.x - p.x, q.y - p.y))

    @property
    def length(self) -> float:
        return self.lengths[-1]

    @property
    def goal(self) -> Pose:
        return self.poses[-1]

    def progress(self, x: float, y: float, since: float, window: float) -> float:
        """The arc length of the path's point nearest to ``(x, y)`` among those from ``since``
        to ``since + window`` along it: progress never goes back, nor jumps to where the path
        passes close by again later."""
        first = bisect.bisect_left(self.lengths, since)
        last = bisect.bisect_right(self.lengths, since + window)
        nearest = min(range(max(0, first - 1), min(len(self.poses), last + 1)),
                      key=lambda i: (self.poses[i].x - x) ** 2 + (self.poses[i].y - y) ** 2)
        return max(since, self.lengths[nearest])

    def carrot(self, progress: float, lookahead: float) -> Pose:
        """The pose ``lookahead`` metres along the path beyond ``progress`` (between two of its
        poses, the heading of the one before); the goal at the end."""
        s = progress + lookahead
        if s >= self.length:
            return self.goal
        i = bisect.bisect_right(self.lengths, s) - 1  # s lies between pose i and pose i + 1
        p, q = self.poses[i], self.poses[i + 1]
        f = (s - self.lengths[i]) / max(self.lengths[i + 1] - self.lengths[i], 1e-12)
        return Pose(p.x + f * (q.x - p.x), p.y + f * (q.y - p.y), p.theta)
