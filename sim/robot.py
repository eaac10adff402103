"""The simulated robot as plans see it: its fluents, what it perceives and its routines.

`go2pose` is a closed loop on the base's real simulated pose: every control period it reads
the pose, asks the controller for a velocity command and drives the wheels; physics does the
rest. The arm routines plan joint motions with the arms' inverse kinematics and send them to the
joints' motors a control period at a time; how long they take is what the physics makes of
them: how far each joint has to turn (further for the arm on the far side of the body, further
for an object farther away), and how long the arm takes to settle under its load.

Routines and what they contain (the task tree):

- ``pick_up(robot, entity, arm)``: ``grip`` it, lift it and bring it to the carrying pose
  (after a failed grip, tuck the arm and fail the same way);
- ``grip(robot, entity, arm)``: turn the shoulder towards the object, reach above it, lower
  the gripper onto it and close it (a fixed constraint); sets its local ``object_pose`` to the
  object's pose (a :class:`Pose`) when it begins;
- ``put_down(robot, entity, arm)``: ``drop`` it, then fold the arm and turn it to the front;
- ``drop(robot, entity, arm)``: choose a free spot within reach on a surface in front, bring
  the object above it, lower it and let go; sets its local ``destination`` (a :class:`Pose`).

A grip fails with :class:`ObjectOutOfReach` when the arm cannot reach the object from where the
base stands (after stretching towards it), a drop with :class:`NoPlaceToPutDown` when there is
no free spot within reach; pick_up fails with :class:`ArmBusy` when the arm holds something
already, drop with :class:`NotHolding` when it does not hold the object.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from roll_exec import Executor, PlanFailure, current_task, routine, sleep

from . import arms
from .arms import ARMS, CARRY_POINT, TUCKED
from .control import Go2PoseController
from .geometry import Pose
from .world import AREAS, SURFACES, KitchenWorld, object_height

__all__ = [
    "ARMS",
    "CONTROL_PERIOD",
    "ArmBusy",
    "ArmMotionFailure",
    "NoPlaceToPutDown",
    "NotHolding",
    "ObjectOutOfReach",
    "Robot",
    "drop",
    "go2pose",
    "grip",
    "other_arm",
    "pick_up",
    "put_down",
]

CONTROL_PERIOD = 0.05
"""Seconds between two commands to the wheels or the arms (12 physics steps at 240 Hz)."""

ARM_JOINTS_DEADBAND = 0.01
"""Radians a joint must move before the fluent `arm_joints` reports new angles (about a
centimetre at the gripper)."""

PERSON_NEAR = 1.0
"""The person is in the robot's path when they are this close to the base origin, metres."""

GRASP_TOLERANCE = 0.04
"""The gripper closes on an object only when its tool point is this close to the grasp point."""

_APPROACH_HEIGHT = 0.08  # the gripper comes down onto an object from this far above it
_LIFT_HEIGHT = 0.12
_CLOSING_TIME = 0.3  # s, to close or open the gripper
_RELEASE_CLEARANCE = 0.01  # the object is let go this far above the surface
_SETTLE_TOLERANCE = 0.006  # rad: a motion has ended when every joint is this close
_SETTLE_LIMIT = 1.0  # s: a motion stops settling after this long
_DROOP_GAIN = 0.5  # of the remaining error added to the command each period while settling
_SETTLED_SPEED = 0.05  # rad/s: the sag is corrected only on joints slower than this
_MIN_MOTION = 0.2  # s
_LINE_STEP = 0.05  # m between the points of a straight tool path
_SPOT_GRID = 0.04  # m between the candidate spots on a surface
_SPOT_MARGIN = 0.03  # m between the edges of neighbouring objects and of the surface
_SPOT_AHEAD = 0.8  # m ahead of the shoulder: where a put-down spot is preferred
_REACH_MARGIN = 0.12  # m the arm keeps short of its reach in can_grip and can_put_down: the base
# stops up to 0.1 m and 0.1 rad off the pose it was sent to


class ObjectOutOfReach(PlanFailure):
    """The arm cannot reach the object from where the base stands."""


class NoPlaceToPutDown(PlanFailure):
    """No free spot within the arm's reach on the surface in front of the robot."""


class ArmMotionFailure(PlanFailure):
    """A motion of the arm leads out of its reach (the base was pushed off where it stood)."""


class ArmBusy(PlanFailure):
    """The arm holds something already."""


class NotHolding(PlanFailure):
    """The arm does not hold the object it should put down."""


def other_arm(arm: str) -> str:
    """The left arm for the right one and the right arm for the left one."""
    return ARMS[1 - ARMS.index(arm)]


class Robot:
    """The base and its two arms in a kitchen world.

    Sensed every control period into fluents: `robot_pose` (a :class:`Pose`), `arm_joints`
    (the eight joint angles, left arm first, in the order of :data:`roll_sim.arms.ARM_JOINTS`),
    `person_in_kitchen` and `person_in_path` (the person within :data:`PERSON_NEAR` of the
    base). The pose is rounded as a localisation would report it; the joint angles are
    rounded to a milliradian and reported once a joint has moved :data:`ARM_JOINTS_DEADBAND`;
    so a robot standing still changes neither.
    """

    def __init__(self, world: KitchenWorld, executor: Executor) -> None:
        self.world = world
        self._reported_joints: list[float] | None = None
        self.pose = executor.fluent("robot_pose", self._sensed_pose())
        self.arm_joints = executor.fluent("arm_joints", self._sensed_arm_joints())
        self.person_in_kitchen = executor.fluent("person_in_kitchen", world.person_in_kitchen())
        self.person_in_path = executor.fluent("person_in_path", self._person_near())
        executor.every(CONTROL_PERIOD, self._sense)

    def _sense(self) -> None:
        self.pose.set(self._sensed_pose())
        self.arm_joints.set(self._sensed_arm_joints())
        self.person_in_kitchen.set(self.world.person_in_kitchen())
        self.person_in_path.set(self._person_near())

    def _sensed_pose(self) -> Pose:
        # Rounded to what a localisation would report, so a standing robot changes nothing.
        pose = self.world.robot_pose()
        return Pose(round(pose.x, 4), round(pose.y, 4), round(pose.theta, 4))

    def _sensed_arm_joints(self) -> list[float]:
        # Reported to a milliradian, and only once some joint has moved ARM_JOINTS_DEADBAND
        # from the values reported last: the arms sway by a few milliradians while the base
        # drives, which would otherwise change the fluent every control period.
        joints = [q for arm in ARMS for q in self.world.arm_joints(arm)]
        last = self._reported_joints
        if last is None or max(abs(q - r) for q, r in zip(joints, last, strict=True)) >= ARM_JOINTS_DEADBAND:
            self._reported_joints = joints
            return [round(q, 3) for q in joints]
        return self.arm_joints.value

    def _person_near(self) -> bool:
        x, y = self.world.person_position()
        pose = self.world.robot_pose()
        return math.hypot(x - pose.x, y - pose.y) < PERSON_NEAR

    # -- what the robot perceives -------------------------------------------------------------

    def object_pose(self, entity: str) -> Pose:
        """Where an object stands: its position on the floor plan and its heading."""
        x, y, _ = self.world.object_position(entity)
        return Pose(x, y, self.world.object_yaw(entity))

    def where(self, entity: str) -> str | None:
        """The surface an object stands on (a key of :data:`roll_sim.world.SURFACES`), or None."""
        return self.world.surface_under(entity)

    def holding(self, arm: str) -> str | None:
        """What an arm holds, or None."""
        return self.world.held(arm)

    def can_grip(self, entity: str, arm: str, standing: Pose | None = None) -> bool:
        """Whether ``arm`` could grip the object with the base standing at ``standing`` (where
        it stands now if None), with 12 cm to spare for where the base stops."""
        grasp = self._grasp_point(entity)
        return all(_reachable(arm, _in_frame(point, standing or self.world.robot_pose()), _REACH_MARGIN)
                   for point in (grasp, _above(grasp, _APPROACH_HEIGHT)))

    def can_put_down(self, entity: str, arm: str, standing: Pose | None = None) -> bool:
        """Whether there would be a free spot for the object within ``arm``'s reach, with 12 cm
        to spare, with the base standing at ``standing`` (where it stands now if None)."""
        spot = self._drop_spot(entity, arm, standing or self.world.robot_pose(), _REACH_MARGIN, first=True)
        return spot is not None

    # -- helpers of the routines ------------------------------------------------------------

    def _grasp_point(self, entity: str) -> tuple[float, float, float]:
        """The middle of the object's top: where the tool point grips it."""
        x, y, z = self.world.object_position(entity)
        return (x, y, z + 0.5 * object_height(entity))

    def _drop_spot(self, entity: str, arm: str, standing: Pose, margin: float = 0.0,
                   first: bool = False) -> tuple[str, float, float] | None:
        """A free spot ``(surface, x, y)`` for the object within reach of ``arm`` from
        ``standing``, the one closest to a point ahead of the shoulder (or, if ``first``, the
        first one found); None if there is none.

        Spots are in the areas where things are put (:data:`roll_sim.world.AREAS`). A spot is
        free when the object put there keeps :data:`_SPOT_MARGIN` from the surface's edges and
        from the objects on the surface; within reach when the arm reaches above it and down
        to where it lets go."""
        world = self.world
        radius, height = world.object_radius(entity), object_height(entity)
        shoulder = arms.GEOMETRY[arm]
        cos_t, sin_t = math.cos(standing.theta), math.sin(standing.theta)
        sx = standing.x + shoulder.mount_x * cos_t - shoulder.mount_y * sin_t
        sy = standing.y + shoulder.mount_x * sin_t + shoulder.mount_y * cos_t
        preferred = (sx + _SPOT_AHEAD * cos_t, sy + _SPOT_AHEAD * sin_t)
        best: tuple[float, str, float, float] | None = None
        for area in AREAS.values():
            surface = SURFACES[area.name]
            # the nearest point of the area must be within reach of the shoulder
            nx, ny = min(max(sx, area.x0), area.x1), min(max(sy, area.y0), area.y1)
            if math.hypot(nx - sx, ny - sy) > arms.REACH:
                continue
            others = [(*world.object_position(o)[:2], world.object_radius(o))
                      for o in world.objects_on(surface.name) if o != entity]
            inset = radius + _SPOT_MARGIN
            x0, x1 = max(area.x0, surface.x0 + inset), min(area.x1, surface.x1 - inset)
            y0, y1 = max(area.y0, surface.y0 + inset), min(area.y1, surface.y1 - inset)
            release_z = surface.top + height + _RELEASE_CLEARANCE
            for i in range(int((x1 - x0) / _SPOT_GRID) + 1):
                x = x0 + i * _SPOT_GRID
                for j in range(int((y1 - y0) / _SPOT_GRID) + 1):
                    y = y0 + j * _SPOT_GRID
                    cost = math.hypot(x - preferred[0], y - preferred[1])
                    if (best is not None and cost >= best[0]) or math.hypot(x - sx, y - sy) > arms.REACH:
                        continue
                    if any(math.hypot(x - ox, y - oy) < radius + r + _SPOT_MARGIN for ox, oy, r in others):
                        continue
                    if not all(_reachable(arm, _in_frame(point, standing), margin)
                               for point in ((x, y, release_z), (x, y, release_z + _APPROACH_HEIGHT))):
                        continue
                    best = (cost, surface.name, x, y)
                    if first:
                        return best[1:]
        return None if best is None else best[1:]


# -- routines ---------------------------------------------------------------------------------


@routine
async def go2pose(robot: Robot, goal: Pose) -> Pose:
    """Drives the base to `goal`; returns the pose reached."""
    controller = Go2PoseController()
    try:
        while True:
            v, w, done = controller.command(robot.world.robot_pose(), goal)
            if done:
                return robot.world.robot_pose()
            robot.world.set_base_velocity(v, w)
            await sleep(CONTROL_PERIOD)
    finally:
        robot.world.stop()


@routine
async def pick_up(robot: Robot, entity: str, arm: str) -> None:
    """Grips `entity` with `arm`, lifts it and brings it to the carrying pose in front of the
    base, above every surface of the kitchen."""
    held = robot.holding(arm)
    if held is not None:
        raise ArmBusy(f"the {arm} arm holds the {held}, it cannot pick up the {entity}")
    try:
        await grip(robot, entity, arm)
    except PlanFailure:
        await _tuck(robot, arm)  # fold the arm stretched out in vain
        raise
    current_task().set_local("grasped", entity)
    await _move_line(robot, arm, _lift_point(robot, arm))
    await _move_line(robot, arm, _carry_point(robot, arm))


@routine
async def grip(robot: Robot, entity: str, arm: str) -> None:
    """Reaches above `entity`, lowers the gripper onto it and closes it: the object is then
    held. Fails with ObjectOutOfReach, after stretching towards it, if the arm cannot reach it."""
    world = robot.world
    current_task().set_local("object_pose", robot.object_pose(entity))
    grasp = robot._grasp_point(entity)
    above = _above(grasp, _APPROACH_HEIGHT)
    reach_above = arms.inverse_kinematics(arm, world.to_base_frame(above))
    if reach_above is None or arms.inverse_kinematics(arm, world.to_base_frame(grasp)) is None:
        await _move_joints(robot, arm, arms.toward(arm, world.to_base_frame(grasp)))
        distance = math.dist(world.tool_position(arm), grasp)
        raise ObjectOutOfReach(f"the {entity} is out of reach of the {arm} arm: the gripper "
                               f"stopped {distance:.2f} m from it")
    # turn the shoulder towards the object, then reach out above it and come down onto it
    await _move_joints(robot, arm, (reach_above[0], *world.arm_joints(arm)[1:]))
    await _move_joints(robot, arm, reach_above)
    await _move_line(robot, arm, grasp)
    await sleep(_CLOSING_TIME)
    distance = math.dist(world.tool_position(arm), grasp)
    if distance > GRASP_TOLERANCE:
        raise ObjectOutOfReach(f"the {arm} gripper closed {distance:.3f} m from the {entity}")
    world.grasp(arm, entity)


@routine
async def put_down(robot: Robot, entity: str, arm: str) -> None:
    """Puts `entity`, held by `arm`, down on the surface in front of the robot and tucks the arm."""
    await drop(robot, entity, arm)
    await _tuck(robot, arm)


@routine
async def drop(robot: Robot, entity: str, arm: str) -> None:
    """Brings `entity` above a free spot within reach, lowers it onto the surface and lets
    go. Sets the local `destination` to the spot (a Pose: the object's heading as it is held)."""
    world = robot.world
    if robot.holding(arm) != entity:
        raise NotHolding(f"the {arm} arm holds {robot.holding(arm) or 'nothing'}, not the {entity}")
    spot = robot._drop_spot(entity, arm, world.robot_pose())
    if spot is None:
        raise NoPlaceToPutDown(f"no free spot for the {entity} within reach of the {arm} arm")
    surface, x, y = spot
    current_task().set_local("destination", Pose(x, y, world.object_yaw(entity)))
    # where the tool point has to be for the object to stand on the spot
    ox, oy, _ = world.object_position(entity)
    tx, ty, tz = world.tool_position(arm)
    release = (x - (ox - tx), y - (oy - ty),
               SURFACES[surface].top + tz - world.object_bottom(entity) + _RELEASE_CLEARANCE)
    height = min(tz, _highest(robot, arm, release))
    await _move_line(robot, arm, (release[0], release[1], max(height, release[2] + _APPROACH_HEIGHT / 2)))
    await _move_line(robot, arm, release)
    world.release(arm)
    await sleep(_CLOSING_TIME)
    await _move_line(robot, arm, _lift_point(robot, arm))


# -- arm motions --------------------------------------------------------------------------------


async def _move_joints(robot: Robot, arm: str, goal: Sequence[float]) -> None:
    """Moves an arm's joints to ``goal`` on a straight joint-space path."""
    await _move_path(robot, arm, [tuple(goal)])


async def _tuck(robot: Robot, arm: str) -> None:
    """Folds the arm, then turns the shoulder back to the front."""
    await _move_joints(robot, arm, (robot.world.arm_joints(arm)[0], *TUCKED[1:]))
    await _move_joints(robot, arm, TUCKED)


async def _move_line(robot: Robot, arm: str, point: Sequence[float]) -> None:
    """Moves an arm's tool point along a straight line to a world ``point``: through the
    joint angles of points every few centimetres along the line."""
    world = robot.world
    start = world.tool_position(arm)
    n = max(1, math.ceil(math.dist(start, point) / _LINE_STEP))
    path = [_ik_world(robot, arm, [a + (b - a) * k / n for a, b in zip(start, point, strict=True)])
            for k in range(1, n + 1)]
    await _move_path(robot, arm, path)


async def _move_path(robot: Robot, arm: str, path: Sequence[Sequence[float]]) -> None:
    """Moves an arm's joints through the joint angles of ``path``, from rest to rest: along the
    polyline from where the joints are, timed as a whole so that no joint turns faster than
    its top speed, then waits for the arm to settle. While it settles the command of the
    shoulder pitch and the elbow is shifted by what they still lack, as an integrating
    controller does: the motors' PD torques alone leave the arm sagging under its load."""
    world = robot.world
    points = [world.arm_joints(arm), *(tuple(p) for p in path)]
    spans = [max(abs(b - a) / v for a, b, v in zip(p, q, arms.JOINT_SPEEDS, strict=True))
             for p, q in zip(points, points[1:], strict=False)]
    total = sum(spans)
    duration = max(_MIN_MOTION, 1.5 * total)  # a smoothstep's top speed is 1.5 times its mean
    periods = math.ceil(duration / CONTROL_PERIOD - 1e-9)
    duration = periods * CONTROL_PERIOD

    def at(s: float) -> list[float]:
        """The joint angles a fraction ``s`` of the way along the path's timed length."""
        budget = s * total
        for i, span in enumerate(spans):
            if budget <= span or i == len(spans) - 1:
                f = 1.0 if span == 0.0 else min(1.0, budget / span)
                return [a + (b - a) * f for a, b in zip(points[i], points[i + 1], strict=True)]
            budget -= span
        return list(points[-1])  # pragma: no cover - the loop returns at the last span

    previous = list(points[0])
    for k in range(1, periods + 1):
        s = k / periods
        target = at(s * s * (3.0 - 2.0 * s))
        world.command_arm(arm, target, [(b - a) / CONTROL_PERIOD for a, b in zip(previous, target, strict=True)])
        previous = target
        await sleep(CONTROL_PERIOD)
    goal = points[-1]
    command = list(goal)
    world.command_arm(arm, command)
    for _ in range(round(_SETTLE_LIMIT / CONTROL_PERIOD)):
        joints = world.arm_joints(arm)
        error = [g - q for g, q in zip(goal, joints, strict=True)]
        if max(abs(e) for e in error) <= _SETTLE_TOLERANCE:
            break
        # against the sag under gravity: the pitch and the elbow, once they have slowed down
        if max(abs(world.arm_speeds(arm)[i]) for i in (1, 2)) < _SETTLED_SPEED:
            command[1:3] = [c + _DROOP_GAIN * e for c, e in zip(command[1:3], error[1:3], strict=True)]
            world.command_arm(arm, command)
        await sleep(CONTROL_PERIOD)


def _ik_world(robot: Robot, arm: str, point: Sequence[float]) -> tuple[float, float, float, float]:
    joints = arms.inverse_kinematics(arm, robot.world.to_base_frame(point))
    if joints is None:
        raise ArmMotionFailure(f"the {arm} arm cannot reach {tuple(round(c, 2) for c in point)}")
    return joints


def _lift_point(robot: Robot, arm: str) -> tuple[float, float, float]:
    """Where the tool point goes to lift what it holds off a surface: up to the carrying
    height, or :data:`_LIFT_HEIGHT` if that is higher, and, where the arm is stretched too far
    to go straight up, drawn back towards the carrying point as far as it needs."""
    tool = robot.world.tool_position(arm)
    carry = _carry_point(robot, arm)
    z = max(tool[2] + _LIFT_HEIGHT, min(carry[2], _highest(robot, arm, tool)))
    for k in range(11):
        f = k / 10
        point = (tool[0] + f * (carry[0] - tool[0]), tool[1] + f * (carry[1] - tool[1]), z)
        if arms.inverse_kinematics(arm, robot.world.to_base_frame(point)) is not None:
            return point
    return carry


def _carry_point(robot: Robot, arm: str) -> tuple[float, float, float]:
    """Where the arm carries what it holds: in front of the base, at the side of its shoulder."""
    forward, height = CARRY_POINT
    return robot.world.to_world_frame((forward, arms.GEOMETRY[arm].mount_y, height))


def _highest(robot: Robot, arm: str, point: Sequence[float]) -> float:
    """The highest the arm's tool point reaches above a world point's position, a little short
    of the arm's full stretch."""
    dx, dy, _ = arms.GEOMETRY[arm].to_shoulder(robot.world.to_base_frame(point))
    reach = arms.REACH - 0.02
    r = math.hypot(dx, dy)
    if r >= reach:
        return -math.inf
    return arms.GEOMETRY[arm].shoulder_z + math.sqrt(reach * reach - r * r) - arms.GRIPPER_LENGTH


def _above(point: Sequence[float], height: float) -> tuple[float, float, float]:
    return (point[0], point[1], point[2] + height)


def _in_frame(point: Sequence[float], standing: Pose) -> tuple[float, float, float]:
    """A world point in the frame of a base standing at ``standing`` (level, on the floor)."""
    dx, dy = point[0] - standing.x, point[1] - standing.y
    cos_t, sin_t = math.cos(standing.theta), math.sin(standing.theta)
    return (dx * cos_t + dy * sin_t, -dx * sin_t + dy * cos_t, point[2])


def _reachable(arm: str, point: Sequence[float], margin: float) -> bool:
    """Whether the arm reaches a base-frame point with ``margin`` metres to spare."""
    if margin <= 0.0:
        return arms.inverse_kinematics(arm, point) is not None
    return arms.inverse_kinematics(arm, point, reach=arms.REACH - margin) is not None
