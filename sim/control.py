"""A closed-loop go-to-pose controller for a skid-steer base.

It knows nothing of physics or of the executor: given the measured pose and the goal it returns
the velocity command, so it can be tested on its own and driven by any loop at a fixed period.

A skid-steer base does not turn about its centre: its wheels slip, and it turns about a point
near the axle that carries more weight (on the Husky 0.145 m behind the base origin, which
moves by 0.2 m in a quarter turn). The controller therefore steers that *pivot* rather than the
base origin: it turns on the spot towards where the pivot must end, drives the pivot there and
turns on the spot to the goal orientation, which leaves the pivot, and so the origin, in place.
"""

from __future__ import annotations

import math
from enum import Enum

from .geometry import Pose, normalize_angle

__all__ = ["STOP_ANGLE", "STOP_POSITION", "Go2PoseController", "Phase"]

STOP_POSITION, STOP_ANGLE = 0.1, 0.1
"""Where a navigation routine stops: within this many metres of the goal position and radians
of its heading. go2pose and the learned navigation (roll_sim.learned_navigation) both stop
here, so that neither is compared on a looser stop than the other."""


class Phase(Enum):
    """What the controller is doing."""

    TURN_TO_POINT = "turn_to_point"
    """Turning on the spot to face (or, close by, to back towards) the goal position."""
    DRIVE = "drive"
    """Driving towards the goal position, correcting the heading."""
    TURN_TO_GOAL = "turn_to_goal"
    """Turning on the spot to the goal orientation."""
    DONE = "done"
    """Within both tolerances."""


class Go2PoseController:
    """Turn towards the goal point, drive there correcting the heading, then turn to the goal
    orientation; done when the base is within ``position_tolerance`` (m) of the goal position
    and within ``angle_tolerance`` (rad) of its orientation.

    Commands are limited to ``max_linear`` (m/s) and ``max_angular`` (rad/s); speeds rise by at
    most ``linear_acceleration`` (m/s^2) and ``angular_acceleration`` (rad/s^2) a second, given
    that :meth:`command` is called every ``period`` seconds, and fall along braking profiles of
    the same rates so the base stops on the goal. ``pivot_offset`` is how far behind the base
    origin the base turns about (0 for a base that turns about its origin).

    The controller keeps its phase between calls. A goal that differs from the previous one
    starts it afresh, as does :meth:`reset`. If the base ends a turn outside the position
    tolerance it approaches again, backing up when the goal is close behind it.
    """

    def __init__(
        self,
        *,
        max_linear: float = 1.0,
        max_angular: float = 1.5,
        linear_acceleration: float = 1.0,
        angular_acceleration: float = 3.0,
        position_tolerance: float = STOP_POSITION,
        angle_tolerance: float = STOP_ANGLE,
        pivot_offset: float = 0.145,
        period: float = 0.05,
        heading_gain: float = 2.0,
        turn_gain: float = 2.5,
        min_angular: float = 0.3,
        drive_heading_limit: float = 0.25,
        steer_radius: float = 0.3,
        reverse_radius: float = 0.5,
    ) -> None:
        self.max_linear = max_linear
        self.max_angular = max_angular
        self.linear_acceleration = linear_acceleration
        self.angular_acceleration = angular_acceleration
        self.position_tolerance = position_tolerance
        self.angle_tolerance = angle_tolerance
        self.pivot_offset = pivot_offset
        self.period = period
        self.heading_gain = heading_gain
        self.turn_gain = turn_gain
        self.min_angular = min_angular
        self.drive_heading_limit = drive_heading_limit
        self.steer_radius = steer_radius
        self.reverse_radius = reverse_radius
        self.phase = Phase.TURN_TO_POINT
        self._goal: Pose | None = None
        self._reverse: bool | None = None
        self._last = (0.0, 0.0)

    def reset(self) -> None:
        """Forget the goal and the last command; the next :meth:`command` starts afresh."""
        self._approach()
        self._goal = None
        self._last = (0.0, 0.0)

    def _approach(self) -> None:
        """Start an approach of the goal position; whether forwards or backwards is decided by
        the first command of the approach."""
        self.phase = Phase.TURN_TO_POINT
        self._reverse = None

    def command(self, pose: Pose, goal: Pose) -> tuple[float, float, bool]:
        """The velocity command ``(v, w, done)`` for a base at ``pose`` bound for ``goal``.

        ``done`` is true, with ``v`` and ``w`` zero, once the base is within both tolerances.
        """
        if goal != self._goal:
            self.reset()
            self._goal = goal
        orientation_error = normalize_angle(goal.theta - pose.theta)
        if (math.hypot(goal.x - pose.x, goal.y - pose.y) <= self.position_tolerance
                and abs(orientation_error) <= self.angle_tolerance):
            self.phase = Phase.DONE
            self._last = (0.0, 0.0)
            return 0.0, 0.0, True

        # the pivot now, and where it has to be for the origin to be on the goal
        px = pose.x - self.pivot_offset * math.cos(pose.theta)
        py = pose.y - self.pivot_offset * math.sin(pose.theta)
        gx = goal.x - self.pivot_offset * math.cos(goal.theta)
        gy = goal.y - self.pivot_offset * math.sin(goal.theta)
        ex, ey = gx - px, gy - py
        gap = math.hypot(ex, ey)
        arrived = 0.5 * self.position_tolerance

        aligned = abs(orientation_error) <= self.angle_tolerance
        if self.phase is Phase.DONE or (self.phase is Phase.TURN_TO_GOAL and aligned):
            self._approach()  # pushed out after arriving, or aligned yet out of position
        if self.phase is Phase.TURN_TO_POINT:
            if gap <= arrived:
                self.phase = Phase.TURN_TO_GOAL
            elif self._reverse is None:  # decided once an approach, so it cannot flicker
                bearing = math.atan2(ey, ex)
                self._reverse = (gap <= self.reverse_radius
                                 and abs(normalize_angle(bearing - pose.theta)) > math.pi / 2)
        if self.phase in (Phase.TURN_TO_POINT, Phase.DRIVE):
            heading = pose.theta + (math.pi if self._reverse else 0.0)
            heading_error = normalize_angle(math.atan2(ey, ex) - heading)
            if self.phase is Phase.TURN_TO_POINT and abs(heading_error) <= self.drive_heading_limit:
                self.phase = Phase.DRIVE
            if self.phase is Phase.DRIVE:
                along = ex * math.cos(heading) + ey * math.sin(heading)
                if along <= arrived:  # reached, or passed abreast of, the goal position
                    self.phase = Phase.TURN_TO_GOAL
                elif abs(heading_error) > math.pi / 2:
                    self._approach()
                else:
                    return self._drive(along, gap, heading_error)
            if self.phase is Phase.TURN_TO_POINT:
                return self._limit(0.0, self._turn(heading_error))
        self.phase = Phase.TURN_TO_GOAL
        return self._limit(0.0, self._turn(orientation_error))

    def _drive(self, along: float, gap: float, heading_error: float) -> tuple[float, float, bool]:
        """Forward (or, reversing, backward) speed that can brake to a stop on the goal, slowed
        off the heading; heading correction that fades out close to the goal, where the bearing
        to it swings."""
        to_go = along - 0.5 * self.position_tolerance
        speed = min(self.max_linear, math.sqrt(2.0 * self.linear_acceleration * to_go))
        speed *= math.cos(heading_error)
        w = self.heading_gain * heading_error * min(1.0, gap / self.steer_radius)
        w = max(-self.max_angular, min(self.max_angular, w))
        return self._limit(-speed if self._reverse else speed, w)

    def _turn(self, error: float) -> float:
        """Angular speed for turning on the spot through ``error``: proportional, capped by the
        braking profile and by ``max_angular``, at least ``min_angular`` so it cannot stall."""
        speed = min(self.turn_gain * abs(error),
                    math.sqrt(2.0 * self.angular_acceleration * abs(error)),
                    self.max_angular)
        return math.copysign(max(speed, self.min_angular), error)

    def _limit(self, v: float, w: float) -> tuple[float, float, bool]:
        """Limit how fast the speeds rise; they may always fall at once (the motors brake)."""
        last_v, last_w = self._last
        v = _rise_limited(v, last_v, self.linear_acceleration * self.period)
        w = _rise_limited(w, last_w, self.angular_acceleration * self.period)
        self._last = (v, w)
        return v, w, False


def _rise_limited(target: float, last: float, step: float) -> float:
    """``target``, or ``last`` moved towards it by ``step`` where that would be a speed-up."""
    if target * last < 0.0:  # reversing: brake to zero first
        return 0.0
    if abs(target) > abs(last) + step:
        return math.copysign(abs(last) + step, target)
    return target
