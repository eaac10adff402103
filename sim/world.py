"""The kitchen world: a pybullet physics server of its own with a floor, furniture, a few
objects on the table and a skid-steered Husky base driven by wheel velocity motors.

Each :class:`KitchenWorld` owns a ``BulletClient`` in DIRECT mode, so several worlds live in
one process without sharing state. Time advances only through :meth:`KitchenWorld.step`;
``now`` is the step count times the time step, and the same seed and the same commands give
the same poses bit for bit.

Two things about the physics that the controller has to live with: the Husky skids when it
turns (it turns about 1.6 times slower than its wheel speeds say, see
:data:`WHEEL_SEPARATION_MULTIPLIER`), and, its weight being on the rear axle, it turns about a
point 0.145 m behind its origin, not about the origin.

    >>> with KitchenWorld(seed=0, start="door") as world:
    ...     world.set_base_velocity(0.5, 0.0)
    ...     world.step(240)
    ...     round(world.robot_pose().y, 1)
    -2.1
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from types import MappingProxyType

import numpy as np
import pybullet
import pybullet_data
from pybullet_utils.bullet_client import BulletClient

from ._quiet import c_stdout_silenced
from .geometry import Pose

__all__ = ["KitchenWorld", "PLACES", "WHEELS"]

#: Wheel names in the order of :attr:`KitchenWorld.wheel_joints`; also accepted by
#: :meth:`KitchenWorld.jam_wheel` as indexes 0 to 3.
WHEELS: tuple[str, ...] = ("front_left", "front_right", "rear_left", "rear_right")

#: Named navigation poses. The base origin stands 1 m or more from any furniture or wall, so
#: the base (1.01 m by 0.57 m, turning about a point 0.145 m behind its origin) can turn on the
#: spot there and 0.3 m around; any two places are 1.6 to 4.6 m apart.
PLACES: Mapping[str, Pose] = MappingProxyType(
    {
        "counter": Pose(-1.5, 1.0, math.pi / 2),
        "cupboard": Pose(-1.7, -0.6, math.pi),
        "dishwasher": Pose(2.2, 1.0, math.pi / 2),
        "table_north": Pose(0.5, 1.25, -math.pi / 2),
        "table_south": Pose(0.5, -1.25, math.pi / 2),
        "door": Pose(2.2, -1.6, -math.pi / 2),
    }
)

WHEEL_RADIUS = 0.17775
"""Radius of the Husky's wheel collision cylinders, in metres."""

TRACK_WIDTH = 0.5708
"""Lateral distance between the left and the right wheels of the Husky, in metres."""

WHEEL_SEPARATION_MULTIPLIER = 1.6
"""A skid-steer base's wheels slip sideways when it turns, so it turns slower than a
differential drive with the same wheel speeds would: :meth:`KitchenWorld.set_base_velocity`
computes wheel speeds for a track this many times wider (measured on this world's Husky turning
at 0.5 to 1.5 rad/s: 1.4 to 1.9, depending on heading; Clearpath uses 1.75 on the real one)."""

_TABLE_CENTRE = (0.5, 0.0)
_TABLE_TOP_Z = 0.626  # upper face of table/table.urdf's collision box
_TABLE_HALF_EXTENTS = (0.75, 0.5)

# Static furniture and walls as boxes: name -> (centre xyz, half extents xyz, rgba). The room's
# inside is x in [-3.2, 3.2], y in [-2.6, 2.6]. The table is table/table.urdf, whose legs have
# no collision shapes and whose top is 0.575 m above the floor: the 0.39 m high base fits under.
_WALL = (0.9, 0.9, 0.9, 1.0)
_FURNITURE: dict[str, tuple[tuple[float, float, float], tuple[float, float, float],
                            tuple[float, float, float, float]]] = {
    "counter": ((-1.5, 2.3, 0.45), (1.0, 0.3, 0.45), (0.75, 0.7, 0.65, 1.0)),
    "dishwasher": ((2.3, 2.3, 0.425), (0.3, 0.3, 0.425), (0.8, 0.8, 0.85, 1.0)),
    "cupboard": ((-2.95, -0.6, 0.9), (0.25, 0.6, 0.9), (0.55, 0.4, 0.25, 1.0)),
    "wall_north": ((0.0, 2.65, 0.5), (3.3, 0.05, 0.5), _WALL),
    "wall_west": ((-3.25, 0.0, 0.5), (0.05, 2.7, 0.5), _WALL),
    "wall_east": ((3.25, 0.0, 0.5), (0.05, 2.7, 0.5), _WALL),
    # the south wall leaves a doorway from x = 1.7 to x = 2.7
    "wall_south_west": ((-0.8, -2.65, 0.5), (2.5, 0.05, 0.5), _WALL),
    "wall_south_east": ((3.0, -2.65, 0.5), (0.3, 0.05, 0.5), _WALL),
}

# Small objects put on the table: name -> (URDF, global scaling).
_OBJECTS: dict[str, tuple[str, float]] = {
    "tray": ("tray/traybox.urdf", 0.5),
    "mug": ("objects/mug.urdf", 1.0),
    "cube": ("cube_small.urdf", 1.0),
}

_WHEEL_FORCE = 50.0  # N m, the velocity motors' maximum torque
_JAM_FORCE = 1000.0  # N m, a seized wheel: held at zero velocity far beyond the drive's torque




class KitchenWorld:
    """A kitchen with a table, three objects on it and a Husky mobile base.

    ``seed`` fixes where the objects stand on the table; ``start`` is the name of a place in
    :data:`PLACES` or a :class:`Pose` where the base stands at time 0. The world is advanced
    only by :meth:`step`; close it with :meth:`close` (or use it as a context manager).
    """

    def __init__(
        self,
        seed: int,
        time_step: float = 1.0 / 240.0,
        *,
        start: str | Pose = "door",
    ) -> None:
        if not time_step > 0.0:
            raise ValueError(f"time_step must be positive, not {time_step!r}")
        self.seed = seed
        self.time_step = float(time_step)
        self.places: Mapping[str, Pose] = PLACES
        self._steps = 0
        self._jammed: set[int] = set()
        self._wheel_targets = [0.0, 0.0, 0.0, 0.0]
        self._command = (0.0, 0.0)

        with c_stdout_silenced():  # the connection prints "argv[0]=" on stdout
            self._bullet: BulletClient | None = BulletClient(connection_mode=pybullet.DIRECT)
        client = self._bullet
        client.setAdditionalSearchPath(pybullet_data.getDataPath())
        # Pyramid friction. With Bullet's default implicit friction cone (friction directions
        # fixed world axes for multibody contacts) a skid-steer base's turn rate depends on
        # its heading and takes seconds to build up: a quarter turn took 2.3 to 2.8 s, against
        # 1.2 to 1.35 s whatever the heading with the pyramid.
        client.setPhysicsEngineParameter(
            fixedTimeStep=self.time_step, enableConeFriction=0, deterministicOverlappingPairs=1)
        client.setGravity(0.0, 0.0, -9.81)

        self.floor = client.loadURDF("plane.urdf")
        self.table = client.loadURDF("table/table.urdf", [*_TABLE_CENTRE, 0.0], useFixedBase=True)
        self.furniture: dict[str, int] = {
            name: self._static_box(centre, half, rgba)
            for name, (centre, half, rgba) in _FURNITURE.items()
        }
        self.objects: dict[str, int] = self._place_objects(np.random.default_rng(seed))

        start_pose = self.places[start] if isinstance(start, str) else start
        with c_stdout_silenced():  # husky.urdf warns about links without inertia
            self.robot = client.loadURDF(
                "husky/husky.urdf",
                [start_pose.x, start_pose.y, 0.0],
                client.getQuaternionFromEuler([0.0, 0.0, start_pose.theta]),
            )
        joints = {
            client.getJointInfo(self.robot, j)[1].decode(): j
            for j in range(client.getNumJoints(self.robot))
        }
        self.wheel_joints: tuple[int, ...] = tuple(joints[f"{w}_wheel"] for w in WHEELS)
        self._apply_wheel_motors()

    # -- construction -----------------------------------------------------------------------

    def _static_box(self, centre: tuple[float, float, float],
                    half_extents: tuple[float, float, float],
                    rgba: tuple[float, float, float, float]) -> int:
        client = self._client
        shape = client.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half_extents)
        visual = client.createVisualShape(pybullet.GEOM_BOX, halfExtents=half_extents,
                                          rgbaColor=rgba)
        body: int = client.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=shape,
                                           baseVisualShapeIndex=visual, basePosition=centre)
        return body

    def _place_objects(self, rng: np.random.Generator) -> dict[str, int]:
        """Put each object at a random spot on the table top, at least 0.1 m from the edges and
        not overlapping the objects put before it (rejection sampling, so the seed decides)."""
        client = self._client
        placed: dict[str, int] = {}
        footprints: list[tuple[float, float, float]] = []  # x, y, radius
        for name, (urdf, scale) in _OBJECTS.items():
            body = client.loadURDF(urdf, [0.0, 0.0, 2.0], globalScaling=scale)
            lo, hi = client.getAABB(body, -1)
            radius = 0.5 * math.hypot(hi[0] - lo[0], hi[1] - lo[1])
            margin = 0.1 + radius
            for _ in range(1000):
                x = _TABLE_CENTRE[0] + rng.uniform(-_TABLE_HALF_EXTENTS[0] + margin,
                                                   _TABLE_HALF_EXTENTS[0] - margin)
                y = _TABLE_CENTRE[1] + rng.uniform(-_TABLE_HALF_EXTENTS[1] + margin,
                                                   _TABLE_HALF_EXTENTS[1] - margin)
                if all(math.hypot(x - fx, y - fy) > radius + fr for fx, fy, fr in footprints):
                    break
            else:  # pragma: no cover - the table is large enough for three objects
                raise RuntimeError(f"no free spot on the table for {name}")
            yaw = rng.uniform(-math.pi, math.pi)
            z = _TABLE_TOP_Z + (2.0 - lo[2]) + 0.001  # lowest point just above the table top
            client.resetBasePositionAndOrientation(
                body, [x, y, z], client.getQuaternionFromEuler([0.0, 0.0, yaw]))
            footprints.append((x, y, radius))
            placed[name] = body
        return placed

    # -- time -------------------------------------------------------------------------------

    @property
    def now(self) -> float:
        """Simulation time in seconds: the number of steps taken times the time step."""
        return self._steps * self.time_step

    @property
    def steps(self) -> int:
        """Number of physics steps taken since the world was built."""
        return self._steps

    def step(self, steps: int = 1) -> None:
        """Advance the physics by ``steps`` time steps (one by default)."""
        if steps < 0:
            raise ValueError(f"cannot step back in time ({steps} steps)")
        client = self._client
        for _ in range(steps):
            client.stepSimulation()
        self._steps += steps

    # -- the base ---------------------------------------------------------------------------

    def robot_pose(self) -> Pose:
        """The base's simulated planar pose: position of its footprint and its yaw."""
        (x, y, _), (qx, qy, qz, qw) = self._client.getBasePositionAndOrientation(self.robot)
        theta = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        return Pose(x, y, theta)

    @property
    def base_command(self) -> tuple[float, float]:
        """The last ``(v, w)`` given to :meth:`set_base_velocity`."""
        return self._command

    def set_base_velocity(self, v: float, w: float) -> None:
        """Drive the base at linear speed ``v`` (m/s, forward positive) and angular speed ``w``
        (rad/s, counter-clockwise positive) by setting the left and the right wheels' speeds
        (skid steer, see :data:`WHEEL_SEPARATION_MULTIPLIER`). The speeds hold until the next
        call; what the base does with them is up to the physics."""
        half_track = 0.5 * TRACK_WIDTH * WHEEL_SEPARATION_MULTIPLIER
        left = (v - w * half_track) / WHEEL_RADIUS
        right = (v + w * half_track) / WHEEL_RADIUS
        self._command = (float(v), float(w))
        self._wheel_targets = [left, right, left, right]
        self._apply_wheel_motors()

    def stop(self) -> None:
        """Command zero velocity (the motors then brake the wheels)."""
        self.set_base_velocity(0.0, 0.0)

    # -- faults -----------------------------------------------------------------------------

    def jam_wheel(self, wheel: str | int) -> None:
        """Seize one wheel: its joint is held at zero velocity with a torque far beyond the
        drive's, so the base must drag it. ``wheel`` is a name of :data:`WHEELS` (with or
        without the ``_wheel`` suffix) or an index into it."""
        if isinstance(wheel, str):
            name = wheel.removesuffix("_wheel")
            if name not in WHEELS:
                raise ValueError(f"unknown wheel {wheel!r}, expected one of {WHEELS}")
            index = WHEELS.index(name)
        else:
            if not 0 <= wheel < len(WHEELS):
                raise ValueError(f"wheel index {wheel!r} out of range 0..{len(WHEELS) - 1}")
            index = wheel
        self._jammed.add(index)
        self._apply_wheel_motors()

    def clear_faults(self) -> None:
        """Free all jammed wheels."""
        self._jammed.clear()
        self._apply_wheel_motors()

    @property
    def faults(self) -> frozenset[str]:
        """Names of the wheels jammed now."""
        return frozenset(WHEELS[i] for i in self._jammed)

    def _apply_wheel_motors(self) -> None:
        targets = [0.0 if i in self._jammed else t for i, t in enumerate(self._wheel_targets)]
        forces = [_JAM_FORCE if i in self._jammed else _WHEEL_FORCE for i in range(len(WHEELS))]
        self._client.setJointMotorControlArray(
            self.robot, list(self.wheel_joints), pybullet.VELOCITY_CONTROL,
            targetVelocities=targets, forces=forces)

    # -- objects ----------------------------------------------------------------------------

    def object_position(self, name: str) -> tuple[float, float, float]:
        """World position of the object ``name`` (a key of :attr:`objects`)."""
        position, _ = self._client.getBasePositionAndOrientation(self.objects[name])
        return (float(position[0]), float(position[1]), float(position[2]))

    # -- lifetime ---------------------------------------------------------------------------

    @property
    def client(self) -> BulletClient:
        """This world's pybullet client, for inspection (contacts, AABBs, rendering)."""
        return self._client

    @property
    def _client(self) -> BulletClient:
        if self._bullet is None:
            raise RuntimeError("the world is closed")
        return self._bullet

    def close(self) -> None:
        """Disconnect the physics server; the world cannot be used afterwards."""
        if self._bullet is not None:
            self._bullet.disconnect()
            self._bullet = None

    def __enter__(self) -> KitchenWorld:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()
