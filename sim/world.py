"""The kitchen world: a pybullet physics server of its own with a floor, furniture, a few
objects on the table, tableware to carry, a Husky base with two arms and a person who comes and
goes.

Each :class:`KitchenWorld` owns a ``BulletClient`` in DIRECT mode, so several worlds live in
one process without sharing state. Time advances only through :meth:`KitchenWorld.step`;
``now`` is the step count times the time step, and the same seed and the same commands give
the same poses bit for bit.

Two things about the physics that the controller has to live with: the Husky skids when it
turns (it turns about 1.6 times slower than its wheel speeds say, see
:data:`WHEEL_SEPARATION_MULTIPLIER`), and, its weight being on the rear axle, it turns about a
point 0.145 m behind its origin, not about the origin.

The arms (:mod:`roll_sim.arms`) are links of the robot's own multibody, their joints driven by
motors towards position targets (:meth:`KitchenWorld.command_arm`): PD torques with gravity
compensation, computed every step, at the shoulders and elbows, Bullet's position motors at the
wrists. Their links have no collisions, so a reaching arm passes through the furniture rather
than catching on it. An object is grasped by a fixed constraint between the gripper and the
object, made where the object is when the gripper reaches it, so grasping moves nothing; while
held the object does not collide with the robot. The person is kinematic and without a
collision shape (:mod:`roll_sim.person`).

    >>> with KitchenWorld(seed=0, start="door") as world:
    ...     world.set_base_velocity(0.5, 0.0)
    ...     world.step(240)
    ...     round(world.robot_pose().y, 1)
    -2.1
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ._quiet import c_output_silenced, c_stdout_silenced

with c_output_silenced(2):  # pybullet prints its build time on stderr when first imported
    import pybullet
import pybullet_data
from pybullet_utils.bullet_client import BulletClient

from . import arms
from .geometry import Pose
from .person import PersonScript

__all__ = ["AREAS", "KitchenWorld", "PLACES", "SURFACES", "Surface", "TABLEWARE", "WHEELS",
           "footprint_radius", "object_height"]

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


@dataclass(frozen=True, slots=True)
class Surface:
    """The flat top of a piece of furniture: a rectangle ``x0 <= x <= x1``, ``y0 <= y <= y1``
    at height ``top`` (metres)."""

    name: str
    x0: float
    x1: float
    y0: float
    y1: float
    top: float

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        """Whether ``(x, y)`` lies on the surface at least ``margin`` inside its edges."""
        return (self.x0 + margin <= x <= self.x1 - margin) and (self.y0 + margin <= y <= self.y1 - margin)


#: The surfaces things stand on. The table is table/table.urdf's top; the others are the tops
#: of the furniture boxes below (the cupboard is a low one, as high as the counter). The robot
#: handles what stands on the counter, the cupboard and the dishwasher from the place of that
#: name, what stands on the table from table_north or table_south.
SURFACES: Mapping[str, Surface] = MappingProxyType({
    "counter": Surface("counter", -2.5, -0.5, 2.0, 2.6, 0.9),
    "dishwasher": Surface("dishwasher", 1.85, 2.75, 2.0, 2.6, 0.85),
    "cupboard": Surface("cupboard", -3.2, -2.7, -1.2, 0.0, 0.9),
    "table": Surface("table", -0.25, 1.25, -0.5, 0.5, 0.626),
})

#: Where on the surfaces things are put, and where they stand at the start: the middle of an
#: object stays in these rectangles (and the whole of it on the surface). At the places where
#: things are kept, a strip along the front edge in front of the place, which the arms reach
#: from where the base stands; on the table, anywhere.
AREAS: Mapping[str, Surface] = MappingProxyType({
    "counter": Surface("counter", -2.1, -0.9, 2.0, 2.25, 0.9),
    "dishwasher": Surface("dishwasher", 1.85, 2.75, 2.0, 2.25, 0.85),
    "cupboard": Surface("cupboard", -2.95, -2.7, -1.15, -0.05, 0.9),
    "table": SURFACES["table"],
})

# Static furniture and walls as boxes: name -> (centre xyz, half extents xyz, rgba). The room's
# inside is x in [-3.2, 3.2], y in [-2.6, 2.6]. The table is table/table.urdf, whose legs have
# no collision shapes and whose top is 0.575 m above the floor: the 0.39 m high base fits under.
_WALL = (0.9, 0.9, 0.9, 1.0)
_FURNITURE: dict[str, tuple[tuple[float, float, float], tuple[float, float, float],
                            tuple[float, float, float, float]]] = {
    "counter": ((-1.5, 2.3, 0.45), (1.0, 0.3, 0.45), (0.75, 0.7, 0.65, 1.0)),
    "dishwasher": ((2.3, 2.3, 0.425), (0.45, 0.3, 0.425), (0.8, 0.8, 0.85, 1.0)),
    "cupboard": ((-2.95, -0.6, 0.45), (0.25, 0.6, 0.45), (0.55, 0.4, 0.25, 1.0)),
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

#: Things the robot carries: name -> (shape, size, mass kg, rgba). A cylinder's size is
#: (radius, height), a box's its full extents (x, y, z). The pot and the pasta start in the
#: cupboard, the others at a pick place the seed chooses.
TABLEWARE: Mapping[str, tuple[str, tuple[float, ...], float, tuple[float, float, float, float]]] = (
    MappingProxyType({
        "plate": ("cylinder", (0.1, 0.02), 0.35, (0.95, 0.95, 0.92, 1.0)),
        "cup": ("cylinder", (0.04, 0.09), 0.2, (0.8, 0.2, 0.2, 1.0)),
        "fork": ("box", (0.18, 0.03, 0.012), 0.05, (0.6, 0.6, 0.65, 1.0)),
        "knife": ("box", (0.2, 0.03, 0.012), 0.06, (0.6, 0.6, 0.65, 1.0)),
        "bowl": ("cylinder", (0.07, 0.06), 0.25, (0.5, 0.7, 0.9, 1.0)),
        "pot": ("cylinder", (0.1, 0.14), 0.8, (0.25, 0.25, 0.28, 1.0)),
        "pasta": ("box", (0.2, 0.07, 0.05), 0.5, (0.95, 0.8, 0.3, 1.0)),
    }))
_KEPT_IN_CUPBOARD = ("pot", "pasta")
_PICK_SURFACES = ("counter", "cupboard", "dishwasher")

_MAX_TORQUE = arms.JOINT_FORCES[:3] * 2
_WRIST_GAINS = (0.3, 1.0)  # position and velocity gains of the wrists' position motors
_GRASP_FORCE = 300.0  # N, the most the fixed constraint of a grasp exerts

_WHEEL_FORCE = 50.0  # N m, the velocity motors' maximum torque
_JAM_FORCE = 1000.0  # N m, a seized wheel: held at zero velocity far beyond the drive's torque


def footprint_radius(name: str) -> float:
    """Radius of the circle a piece of tableware covers on a surface, metres."""
    shape, size, _, _ = TABLEWARE[name]
    return size[0] if shape == "cylinder" else 0.5 * math.hypot(size[0], size[1])


def object_height(name: str) -> float:
    """Height of a piece of tableware standing upright, metres."""
    shape, size, _, _ = TABLEWARE[name]
    return size[1] if shape == "cylinder" else size[2]


class KitchenWorld:
    """A kitchen with a table, three objects on it, tableware at the pick places, a Husky
    mobile base with two arms and a person who comes and goes.

    ``seed`` fixes where the objects stand and what the person does; ``start`` is the name of
    a place in :data:`PLACES` or a :class:`Pose` where the base stands at time 0. The world is
    advanced only by :meth:`step`; close it with :meth:`close` (or use it as a context manager).

    Bodies: :attr:`robot` (the base with the arms), :attr:`table`, :attr:`furniture`,
    :attr:`objects` (on the table), :attr:`tableware` (what the robot carries: see
    :data:`TABLEWARE`) and :attr:`person`. Objects at rest sleep (Bullet skips them until
    something touches them), which nearly doubles the steps per second.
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
        self.surfaces: Mapping[str, Surface] = SURFACES
        self._steps = 0
        self._jammed: set[int] = set()
        self._wheel_targets = [0.0, 0.0, 0.0, 0.0]
        self._command = (0.0, 0.0)
        self._grasps: dict[str, tuple[str, int]] = {}  # arm -> (object, constraint)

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
        rng = np.random.default_rng(seed)
        self.objects: dict[str, int] = self._place_objects(rng)
        self.tableware: dict[str, int] = self._place_tableware(rng)

        start_pose = self.places[start] if isinstance(start, str) else start
        self.robot = self._load_robot(start_pose)
        joints = {
            client.getJointInfo(self.robot, j)[1].decode(): j
            for j in range(client.getNumJoints(self.robot))
        }
        links = {
            client.getJointInfo(self.robot, j)[12].decode(): j
            for j in range(client.getNumJoints(self.robot))
        }
        self.wheel_joints: tuple[int, ...] = tuple(joints[f"{w}_wheel"] for w in WHEELS)
        self.arm_joint_indexes: dict[str, tuple[int, ...]] = {
            arm: tuple(joints[f"{arm}_{j}"] for j in arms.ARM_JOINTS) for arm in arms.ARMS}
        self.gripper_links: dict[str, int] = {arm: links[f"{arm}_gripper"] for arm in arms.ARMS}
        self._base_links = [-1]
        for name, link in links.items():  # the arms reach through things: no collisions
            if name.startswith(arms.ARMS):
                client.setCollisionFilterGroupMask(self.robot, link, 0, 0)
            else:
                self._base_links.append(link)
        # The arms' motors. The shoulders' and elbows': PD torques computed here before every
        # physics step from the joint targets of command_arm, applied as joint torques
        # (Bullet's POSITION_CONTROL motors are solver constraints, and six more of them halve
        # the steps per second; its PD_CONTROL takes 2 ms a command). The wrists', which move
        # little inertia (a held object swings on an explicit PD torque): Bullet's position
        # motors. Off with the velocity motors Bullet gives every joint.
        self._pd_joints = [j for arm in arms.ARMS for j in self.arm_joint_indexes[arm][:3]]
        self._arm_targets: dict[str, tuple[float, ...]] = {}
        self._arm_rates: dict[str, tuple[float, ...]] = {}
        self._pd_setpoint: list[float] = [0.0] * 6
        self._pd_setrate: list[float] = [0.0] * 6
        self._pd_stiffness: list[float] = [0.0] * 6
        self._pd_damping: list[float] = [0.0] * 6
        self._pd_gravity: list[float] = [0.0] * 6
        client.setJointMotorControlArray(self.robot, self._pd_joints, pybullet.VELOCITY_CONTROL,
                                         targetVelocities=[0.0] * 6, forces=[0.0] * 6)
        for arm in arms.ARMS:
            for joint, angle in zip(self.arm_joint_indexes[arm], arms.TUCKED, strict=True):
                client.resetJointState(self.robot, joint, angle)
            self.command_arm(arm, arms.TUCKED)
        self._apply_wheel_motors()

        self.person_script = PersonScript(seed)
        self.person = client.createMultiBody(
            baseMass=0.0, baseCollisionShapeIndex=-1,
            baseVisualShapeIndex=client.createVisualShape(
                pybullet.GEOM_CYLINDER, radius=0.2, length=1.7, rgbaColor=(0.3, 0.5, 0.3, 1.0)),
            basePosition=[*self.person_script.position(0.0), 0.85])
        self._person_shown_at = 0.0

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
            client.changeDynamics(body, -1, activationState=pybullet.ACTIVATION_STATE_ENABLE_SLEEPING)
            footprints.append((x, y, radius))
            placed[name] = body
        return placed

    def _place_tableware(self, rng: np.random.Generator) -> dict[str, int]:
        """Put each piece of tableware on a pick place's surface (the pot and the pasta in the
        cupboard, the others where the seed says), near the place where the robot stands to
        reach it (see :meth:`_free_spot`)."""
        client = self._client
        placed: dict[str, int] = {}
        footprints: list[tuple[float, float, float]] = []  # x, y, radius
        # the things kept in the cupboard first, then the others: a surface chosen at random,
        # or, if it has no room left, the next one that has
        order = sorted(TABLEWARE, key=lambda n: n not in _KEPT_IN_CUPBOARD)
        chosen = {name: "cupboard" if name in _KEPT_IN_CUPBOARD else _PICK_SURFACES[rng.integers(3)]
                  for name in TABLEWARE}
        for name in order:
            shape, size, mass, rgba = TABLEWARE[name]
            radius, height = footprint_radius(name), object_height(name)
            first = _PICK_SURFACES.index(chosen[name])
            for surface in (_PICK_SURFACES[(first + k) % 3] for k in range(3)):
                spot = self._free_spot(rng, surface, radius, footprints)
                if spot is not None:
                    break
            else:  # pragma: no cover - the three surfaces have room for all seven
                raise RuntimeError(f"no free spot for the {name}")
            x, y = spot
            place = PLACES[surface]
            yaw = place.theta + math.pi / 2 + rng.uniform(-0.3, 0.3)
            if shape == "cylinder":
                collision = client.createCollisionShape(pybullet.GEOM_CYLINDER, radius=size[0], height=size[1])
                visual = client.createVisualShape(pybullet.GEOM_CYLINDER, radius=size[0], length=size[1],
                                                  rgbaColor=rgba)
            else:
                half = [0.5 * e for e in size]
                collision = client.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
                visual = client.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=rgba)
            body = client.createMultiBody(
                baseMass=mass, baseCollisionShapeIndex=collision, baseVisualShapeIndex=visual,
                basePosition=[x, y, SURFACES[surface].top + 0.5 * height + 0.001],
                baseOrientation=client.getQuaternionFromEuler([0.0, 0.0, yaw]))
            client.changeDynamics(body, -1, lateralFriction=0.9, spinningFriction=0.001, rollingFriction=0.0001,
                                  activationState=pybullet.ACTIVATION_STATE_ENABLE_SLEEPING)
            footprints.append((x, y, radius))
            placed[name] = body
        return {name: placed[name] for name in TABLEWARE}

    @staticmethod
    def _free_spot(rng: np.random.Generator, surface: str, radius: float,
                   footprints: list[tuple[float, float, float]]) -> tuple[float, float] | None:
        """A random spot in a surface's area (:data:`AREAS`) for an object of ``radius``, not
        touching ``footprints``; None after 200 tries."""
        area, whole = AREAS[surface], SURFACES[surface]
        for _ in range(200):
            x, y = rng.uniform(area.x0, area.x1), rng.uniform(area.y0, area.y1)
            if whole.contains(x, y, radius + 0.02) and all(
                    math.hypot(x - fx, y - fy) > radius + fr + 0.02 for fx, fy, fr in footprints):
                return (x, y)
        return None

    def _load_robot(self, pose: Pose) -> int:
        """The Husky with the arms added to its URDF, standing at ``pose``."""
        husky = Path(pybullet_data.getDataPath()) / "husky" / "husky.urdf"
        with tempfile.TemporaryDirectory(prefix="roll_sim_") as folder:
            urdf = Path(folder) / "husky_with_arms.urdf"
            urdf.write_text(arms.husky_with_arms_urdf(husky))
            with c_stdout_silenced():  # husky.urdf warns about links without inertia
                robot: int = self._client.loadURDF(
                    str(urdf), [pose.x, pose.y, 0.0],
                    self._client.getQuaternionFromEuler([0.0, 0.0, pose.theta]))
        return robot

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
        """Advance the physics by ``steps`` time steps (one by default). Before each step the
        arms' motor torques are computed from the joints' targets (see :meth:`command_arm`)."""
        if steps < 0:
            raise ValueError(f"cannot step back in time ({steps} steps)")
        client = self._client
        robot, joints = self.robot, self._pd_joints
        setpoint, setrate = self._pd_setpoint, self._pd_setrate
        kp, kd, hold, limit = self._pd_stiffness, self._pd_damping, self._pd_gravity, _MAX_TORQUE
        for _ in range(steps):
            torques = []
            for i, (q, dq, _, _) in enumerate(client.getJointStates(robot, joints)):
                torque = kp[i] * (setpoint[i] - q) + kd[i] * (setrate[i] - dq) + hold[i]
                torques.append(limit[i] if torque > limit[i] else -limit[i] if torque < -limit[i] else torque)
            client.setJointMotorControlArray(robot, joints, pybullet.TORQUE_CONTROL, forces=torques)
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

    # -- the arms --------------------------------------------------------------------------

    def arm_joints(self, arm: str) -> tuple[float, ...]:
        """The measured angles of an arm's four joints (see :data:`roll_sim.arms.ARM_JOINTS`)."""
        states = self._client.getJointStates(self.robot, list(self.arm_joint_indexes[arm]))
        return tuple(float(state[0]) for state in states)

    def arm_speeds(self, arm: str) -> tuple[float, ...]:
        """The measured speeds of an arm's four joints, rad/s."""
        states = self._client.getJointStates(self.robot, list(self.arm_joint_indexes[arm]))
        return tuple(float(state[1]) for state in states)

    def arm_targets(self, arm: str) -> tuple[float, ...]:
        """The joint angles the arm's motors were last told to hold."""
        return self._arm_targets[arm]

    def command_arm(self, arm: str, positions: Sequence[float],
                    velocities: Sequence[float] | None = None) -> None:
        """Drive an arm's joints towards ``positions`` (rad) with their position-controlled
        motors, moving at ``velocities`` (rad/s, zero if not given) on the way: the motors
        hold the target until the next command, as far as their torques allow."""
        if arm not in self.arm_joint_indexes:
            raise ValueError(f"unknown arm {arm!r}, expected one of {arms.ARMS}")
        targets = tuple(float(q) for q in positions)
        rates = (0.0,) * 4 if velocities is None else tuple(float(v) for v in velocities)
        self._arm_targets[arm], self._arm_rates[arm] = targets, rates
        first = 3 * arms.ARMS.index(arm)
        self._pd_setpoint[first:first + 3] = targets[:3]
        self._pd_setrate[first:first + 3] = rates[:3]
        self._schedule_gains(arm)
        self._client.setJointMotorControl2(
            self.robot, self.arm_joint_indexes[arm][3], pybullet.POSITION_CONTROL, targetPosition=targets[3],
            targetVelocity=rates[3], force=arms.JOINT_FORCES[3], positionGain=_WRIST_GAINS[0],
            velocityGain=_WRIST_GAINS[1])

    def _schedule_gains(self, arm: str) -> None:
        """The PD gains and the torques against gravity for the arm's target pose and what it
        holds (roll_sim.arms.pd_gains, roll_sim.arms.gravity_torques)."""
        held = self.held(arm)
        payload = TABLEWARE[held][2] if held is not None else 0.0
        stiffness, damping = arms.pd_gains(self._arm_targets[arm], payload)
        first = 3 * arms.ARMS.index(arm)
        self._pd_stiffness[first:first + 3] = stiffness
        self._pd_damping[first:first + 3] = damping
        self._pd_gravity[first:first + 3] = arms.gravity_torques(self._arm_targets[arm], payload)

    def tool_position(self, arm: str) -> tuple[float, float, float]:
        """World position of the point between the jaws of an arm's gripper."""
        state = self._client.getLinkState(self.robot, self.gripper_links[arm], computeForwardKinematics=1)
        tip, _ = self._client.multiplyTransforms(state[4], state[5], [arms.GRIPPER_LENGTH, 0.0, 0.0],
                                                 [0.0, 0.0, 0.0, 1.0])
        return (float(tip[0]), float(tip[1]), float(tip[2]))

    def to_base_frame(self, point: Sequence[float]) -> tuple[float, float, float]:
        """A world point in the base frame (the Husky's footprint: x ahead, y left, z up)."""
        position, orientation = self._client.getBasePositionAndOrientation(self.robot)
        inverse = self._client.invertTransform(position, orientation)
        local, _ = self._client.multiplyTransforms(*inverse, list(point), [0.0, 0.0, 0.0, 1.0])
        return (float(local[0]), float(local[1]), float(local[2]))

    def to_world_frame(self, point: Sequence[float]) -> tuple[float, float, float]:
        """A base-frame point in the world frame."""
        position, orientation = self._client.getBasePositionAndOrientation(self.robot)
        world, _ = self._client.multiplyTransforms(position, orientation, list(point), [0.0, 0.0, 0.0, 1.0])
        return (float(world[0]), float(world[1]), float(world[2]))

    # -- grasping --------------------------------------------------------------------------

    def grasp(self, arm: str, name: str) -> None:
        """Hold the piece of tableware ``name`` in an arm's gripper: a fixed constraint between
        the gripper and the object as they are now, and no collisions between the object and
        the robot while it is held."""
        if arm in self._grasps:
            raise RuntimeError(f"the {arm} gripper already holds the {self._grasps[arm][0]}")
        if name in self.held_objects():
            raise RuntimeError(f"the {name} is already held")
        client, body = self._client, self.tableware[name]
        # a constraint's frames are given in the links' centre-of-mass frames
        state = client.getLinkState(self.robot, self.gripper_links[arm], computeForwardKinematics=1)
        position, orientation = client.getBasePositionAndOrientation(body)
        inverse = client.invertTransform(state[0], state[1])
        local_position, local_orientation = client.multiplyTransforms(*inverse, position, orientation)
        client.changeDynamics(body, -1, activationState=pybullet.ACTIVATION_STATE_WAKE_UP)
        constraint = client.createConstraint(
            self.robot, self.gripper_links[arm], body, -1, pybullet.JOINT_FIXED, [0.0, 0.0, 0.0],
            parentFramePosition=local_position, childFramePosition=[0.0, 0.0, 0.0],
            parentFrameOrientation=local_orientation, childFrameOrientation=[0.0, 0.0, 0.0, 1.0])
        client.changeConstraint(constraint, maxForce=_GRASP_FORCE)
        self._robot_collisions(body, enabled=False)
        self._grasps[arm] = (name, constraint)
        self._schedule_gains(arm)

    def release(self, arm: str) -> str | None:
        """Open an arm's gripper: the object it held (returned) is free again."""
        if arm not in self._grasps:
            return None
        name, constraint = self._grasps.pop(arm)
        self._client.removeConstraint(constraint)
        self._schedule_gains(arm)
        self._robot_collisions(self.tableware[name], enabled=True)
        self._client.changeDynamics(self.tableware[name], -1, activationState=pybullet.ACTIVATION_STATE_WAKE_UP)
        return name

    def held(self, arm: str) -> str | None:
        """The object an arm holds, or None."""
        grasp = self._grasps.get(arm)
        return grasp[0] if grasp is not None else None

    def held_objects(self) -> frozenset[str]:
        """The objects the grippers hold."""
        return frozenset(name for name, _ in self._grasps.values())

    def _robot_collisions(self, body: int, *, enabled: bool) -> None:
        """Switch collisions between an object and the robot's base and wheels off or on (the
        arms collide with nothing anyway: a pair switched on would override that)."""
        for link in self._base_links:
            self._client.setCollisionFilterPair(self.robot, body, link, -1, int(enabled))

    # -- objects ----------------------------------------------------------------------------

    def object_position(self, name: str) -> tuple[float, float, float]:
        """World position of the object ``name`` (a key of :attr:`objects` or :attr:`tableware`)."""
        position, _ = self._client.getBasePositionAndOrientation(self._body(name))
        return (float(position[0]), float(position[1]), float(position[2]))

    def object_yaw(self, name: str) -> float:
        """Heading of the object ``name`` about the vertical, radians."""
        _, (qx, qy, qz, qw) = self._client.getBasePositionAndOrientation(self._body(name))
        return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))

    def object_radius(self, name: str) -> float:
        """Radius of the circle an object covers on a surface, metres."""
        if name in self.tableware:
            return footprint_radius(name)
        lo, hi = self._client.getAABB(self.objects[name], -1)
        return 0.5 * math.hypot(hi[0] - lo[0], hi[1] - lo[1])

    def object_bottom(self, name: str) -> float:
        """Height of an object's lowest point above the floor, metres."""
        lo, _ = self._client.getAABB(self._body(name), -1)
        return float(lo[2])

    def surface_under(self, name: str) -> str | None:
        """The surface an object stands on (its centre above it, its bottom within 3 cm of its
        top), or None: in a gripper, on the floor, fallen over the edge."""
        x, y, _ = self.object_position(name)
        bottom = self.object_bottom(name)
        for surface in SURFACES.values():
            if surface.contains(x, y) and abs(bottom - surface.top) < 0.03:
                return surface.name
        return None

    def objects_on(self, surface: str) -> list[str]:
        """Names of the objects standing on a surface."""
        return [name for name in (*self.objects, *self.tableware) if self.surface_under(name) == surface]

    def _body(self, name: str) -> int:
        if name in self.tableware:
            return self.tableware[name]
        if name in self.objects:
            return self.objects[name]
        known = sorted([*self.objects, *self.tableware])
        raise KeyError(f"no object {name!r} in the kitchen; there are {known}")

    # -- the person --------------------------------------------------------------------------

    def person_position(self) -> tuple[float, float]:
        """Where the person is now, on the floor (their body is moved there, for viewing)."""
        x, y = self.person_script.position(self.now)
        if self._person_shown_at != self.now:
            self._client.resetBasePositionAndOrientation(self.person, [x, y, 0.85], [0.0, 0.0, 0.0, 1.0])
            self._person_shown_at = self.now
        return (x, y)

    def person_in_kitchen(self) -> bool:
        """Whether the person is inside the kitchen's walls now."""
        return self.person_script.in_kitchen(self.now)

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
