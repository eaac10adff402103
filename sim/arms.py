"""The robot's two arms: their model (links and joints added to the Husky's URDF) and their
kinematics (forward, and the inverse the routines use to reach a point).

Each arm has four revolute joints, in this order: ``shoulder_yaw`` (about the vertical),
``shoulder_pitch``, ``elbow`` and ``wrist`` (about the arm's horizontal axis, positive
downwards); the ``gripper``, 0.1 m long, turns on the wrist. The arms are mounted on the front of
the base, the left one at ``y = +0.17``, the right one at ``y = -0.17`` in the base frame, each
on a column that turns with the shoulder's yaw, so the shoulders are 0.855 m above the floor,
about the height of the kitchen's surfaces (a shoulder lower down would reach but a few
centimetres onto the counter from where the base stands, a metre away from it); a
point of the workspace is reached with the elbow up and the gripper pointing straight down, so
the wrist joint follows from the other two and a held object keeps level.

Everything here is geometry; the physics is in :mod:`roll_sim.world`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

__all__ = [
    "ARMS",
    "ARM_JOINTS",
    "CARRY_POINT",
    "GRIPPER_LENGTH",
    "JOINT_SPEEDS",
    "LOWER_ARM",
    "REACH",
    "TUCKED",
    "UPPER_ARM",
    "ArmGeometry",
    "gravity_torques",
    "husky_with_arms_urdf",
    "inverse_kinematics",
    "joint_inertias",
    "pd_gains",
    "tool_point",
]

ARMS: tuple[str, ...] = ("left", "right")
"""The arms, in the order of the fluent ``arm_joints`` (four joints each)."""

ARM_JOINTS: tuple[str, ...] = ("shoulder_yaw", "shoulder_pitch", "elbow", "wrist")

UPPER_ARM = 0.6
"""Shoulder pitch joint to elbow, metres."""
LOWER_ARM = 0.6
"""Elbow to wrist, metres."""
GRIPPER_LENGTH = 0.1
"""Wrist to the tool point between the gripper's jaws, metres."""
REACH = UPPER_ARM + LOWER_ARM - 0.03
"""Farthest the wrist is sent from the shoulder: a little short of the arm stretched out."""

_MOUNT_X = 0.3  # base_link frame: the yaw joints stand on the front of the top plate
_MOUNT_Y = 0.17
_MOUNT_Z = 0.25  # base_link is 0.145 m above the floor: the yaw joints are 0.395 m up
# Ballast: base_link's centre of mass moved back from husky.urdf's x = -0.0875 so the whole
# robot's centre of mass, tucked arms included, is where the Husky's alone is (x = -0.053 m).
# The base then drives and turns as it did without arms (with the arms' 3.1 kg ahead of it, it
# turned from a drive a third slower, and the controller is tuned for the Husky's balance).
_BALLASTED_CENTRE_X = -0.1288
_SHOULDER_HEIGHT = 0.46  # yaw joint to pitch joint: a column, so the shoulders are 0.855 m up
_BASE_LINK_HEIGHT = 0.14493  # husky.urdf's chassis_joint: base_footprint to base_link

#: Joint limits (rad), in the order of :data:`ARM_JOINTS`.
JOINT_LIMITS: tuple[tuple[float, float], ...] = ((-2.2, 2.2), (-2.6, 1.6), (0.0, 2.95), (-0.6, 3.4))
#: Top speed of each joint along a planned motion (rad/s), in the order of :data:`ARM_JOINTS`.
JOINT_SPEEDS: tuple[float, ...] = (1.5, 1.8, 2.2, 3.0)
#: Maximal motor torques (N m).
JOINT_FORCES: tuple[float, ...] = (30.0, 60.0, 35.0, 12.0)
#: How the shoulders' and the elbow's motors respond: natural frequency (rad/s) and damping
#: ratio of each joint's PD loop. The gains follow from these and the inertia the joint moves
#: (:func:`pd_gains`), so a stretched arm holding a pot answers like a tucked empty one; an
#: explicit PD torque, computed every physics step, stays stable at 240 Hz because
#: ``2 * ratio * frequency / 240`` is well below one (but at 40 rad/s a mode in which the
#: pitch and the elbow swing against each other, lighter than either joint's inertia, no longer
#: settles). The wrist has a position motor of Bullet's (see :mod:`roll_sim.world`).
JOINT_FREQUENCIES: tuple[float, ...] = (18.0, 25.0, 25.0)
JOINT_DAMPING_RATIOS: tuple[float, ...] = (0.9, 0.9, 0.9)


#: Joint angles of a tucked arm: upper arm nearly upright, lower arm folded down beside it,
#: the gripper above the front of the base.
TUCKED: tuple[float, float, float, float] = (0.0, -1.35, 2.8, math.pi / 2 - 1.45)

CARRY_POINT = (0.62, 1.15)
"""Where a held object's tool point is carried: metres ahead of the base origin and above the
floor (above every surface of the kitchen, in front of the base)."""


@dataclass(frozen=True, slots=True)
class ArmGeometry:
    """Where an arm's shoulder is in the base frame (``base_footprint``, on the floor)."""

    name: str
    mount_x: float
    mount_y: float
    shoulder_z: float

    def to_shoulder(self, point: Sequence[float]) -> tuple[float, float, float]:
        """A base-frame point relative to the shoulder pitch joint, before the yaw."""
        return (point[0] - self.mount_x, point[1] - self.mount_y, point[2] - self.shoulder_z)


GEOMETRY: Mapping[str, ArmGeometry] = MappingProxyType({
    name: ArmGeometry(name, _MOUNT_X, side * _MOUNT_Y, _BASE_LINK_HEIGHT + _MOUNT_Z + _SHOULDER_HEIGHT)
    for name, side in (("left", 1.0), ("right", -1.0))
})


def inverse_kinematics(arm: str, point: Sequence[float],
                       reach: float = REACH) -> tuple[float, float, float, float] | None:
    """Joint angles that put the tool point of ``arm`` on ``point`` (base frame, metres), the
    gripper pointing down and the elbow up; None when the point is out of reach (the wrist
    farther than ``reach`` from the shoulder) or beyond the joint limits."""
    dx, dy, dz = GEOMETRY[arm].to_shoulder(point)
    yaw = math.atan2(dy, dx)
    r = math.hypot(dx, dy)
    z = dz + GRIPPER_LENGTH  # the wrist, above the tool point
    d = math.hypot(r, z)
    if d > reach or d < abs(UPPER_ARM - LOWER_ARM) + 0.1:
        return None
    # elbow up: the upper arm is raised above the line from the shoulder to the wrist
    beta = math.acos(max(-1.0, min(1.0, (UPPER_ARM**2 + d * d - LOWER_ARM**2) / (2 * UPPER_ARM * d))))
    up = math.atan2(z, r) + beta
    elbow_r, elbow_z = UPPER_ARM * math.cos(up), UPPER_ARM * math.sin(up)
    down = math.atan2(z - elbow_z, r - elbow_r)
    joints = (yaw, -up, up - down, math.pi / 2 + down)
    if not all(lo <= q <= hi for q, (lo, hi) in zip(joints, JOINT_LIMITS, strict=True)):
        return None
    return joints


def _point_masses(joints: Sequence[float], payload: float) -> tuple[tuple[float, float, float], ...]:
    """The arm's links and its payload as point masses: (kg, out, up) in the arm's vertical
    plane, from the shoulder pitch joint; and the elbow's position as the first entry."""
    _, pitch, elbow, _ = joints
    upper, lower, gripper = (_LINKS[name][0] for name in ("upper_arm", "lower_arm", "gripper"))
    elbow_at = (UPPER_ARM * math.cos(pitch), -UPPER_ARM * math.sin(pitch))
    wrist_at = (elbow_at[0] + LOWER_ARM * math.cos(pitch + elbow), elbow_at[1] - LOWER_ARM * math.sin(pitch + elbow))
    return (
        (0.0, *elbow_at),
        (upper, elbow_at[0] / 2, elbow_at[1] / 2),
        (lower, (elbow_at[0] + wrist_at[0]) / 2, (elbow_at[1] + wrist_at[1]) / 2),
        (gripper, wrist_at[0], wrist_at[1] - GRIPPER_LENGTH / 2),
        (payload, wrist_at[0], wrist_at[1] - GRIPPER_LENGTH - 0.05),
    )


def joint_inertias(joints: Sequence[float], payload: float = 0.0) -> tuple[float, float, float]:
    """Estimated inertia (kg m^2) about the shoulder yaw, the shoulder pitch and the elbow
    axes of an arm at ``joints`` holding ``payload`` kg at its tool point: the links as point
    masses at their centres plus their own inertia along their length."""
    (_, ex, ez), *masses = _point_masses(joints, payload)
    lower = _LINKS["lower_arm"][0]
    yaw = 0.005 + sum(m * x * x for m, x, _ in masses)
    pitch = (_LINKS["upper_arm"][0] * UPPER_ARM**2 + lower * LOWER_ARM**2) / 12 + sum(
        m * (x * x + z * z) for m, x, z in masses)
    elbow = lower * LOWER_ARM**2 / 12 + sum(m * ((x - ex) ** 2 + (z - ez) ** 2) for m, x, z in masses[1:])
    return (yaw, pitch, elbow)


def gravity_torques(joints: Sequence[float], payload: float = 0.0) -> tuple[float, float, float]:
    """The torques (N m) that hold the shoulder yaw, the shoulder pitch and the elbow of an arm
    at ``joints`` holding ``payload`` kg against gravity (estimated as joint_inertias is)."""
    (_, ex, _), *masses = _point_masses(joints, payload)
    pitch = -9.81 * sum(m * x for m, x, _ in masses)  # the joints turn downwards when positive
    elbow = -9.81 * sum(m * (x - ex) for m, x, _ in masses[1:])
    return (0.0, pitch, elbow)


def pd_gains(joints: Sequence[float], payload: float = 0.0) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Stiffness and damping (per rad, per rad/s) of the shoulders' and the elbow's PD
    torques for an arm at ``joints`` holding ``payload`` kg."""
    inertias = joint_inertias(joints, payload)
    stiffness = tuple(w * w * i for w, i in zip(JOINT_FREQUENCIES, inertias, strict=True))
    damping = tuple(2 * z * w * i for w, z, i in zip(JOINT_FREQUENCIES, JOINT_DAMPING_RATIOS, inertias, strict=True))
    return stiffness, damping


def toward(arm: str, point: Sequence[float]) -> tuple[float, float, float, float]:
    """The arm stretched out towards a point beyond its reach, as far as it goes."""
    dx, dy, dz = GEOMETRY[arm].to_shoulder(point)
    lo, hi = JOINT_LIMITS[0]
    yaw = max(lo, min(hi, math.atan2(dy, dx)))
    elevation = math.atan2(dz + GRIPPER_LENGTH, math.hypot(dx, dy))
    r = math.cos(elevation) * (REACH - 0.01)
    z = math.sin(elevation) * (REACH - 0.01) - GRIPPER_LENGTH
    g = GEOMETRY[arm]
    target = (g.mount_x + r * math.cos(yaw), g.mount_y + r * math.sin(yaw), g.shoulder_z + z)
    joints = inverse_kinematics(arm, target)
    return joints if joints is not None else TUCKED


def tool_point(arm: str, joints: Sequence[float]) -> tuple[float, float, float]:
    """Forward kinematics: the tool point (base frame) for an arm's four joint angles."""
    yaw, pitch, elbow, wrist = joints
    a1, a2, a3 = pitch, pitch + elbow, pitch + elbow + wrist  # downwards from the horizontal
    r = UPPER_ARM * math.cos(a1) + LOWER_ARM * math.cos(a2) + GRIPPER_LENGTH * math.cos(a3)
    z = -(UPPER_ARM * math.sin(a1) + LOWER_ARM * math.sin(a2) + GRIPPER_LENGTH * math.sin(a3))
    g = GEOMETRY[arm]
    return (g.mount_x + r * math.cos(yaw), g.mount_y + r * math.sin(yaw), g.shoulder_z + z)


# -- the model ------------------------------------------------------------------------------

# name -> (mass kg, box size xyz, box centre in the link frame, rgba). The masses and boxes
# (Bullet computes the inertia from the boxes) keep each joint's inertia large enough for
# explicit PD control at 240 Hz.
_LINKS: dict[str, tuple[float, tuple[float, float, float], tuple[float, float, float], str]] = {
    "shoulder": (0.6, (0.08, 0.08, _SHOULDER_HEIGHT), (0.0, 0.0, _SHOULDER_HEIGHT / 2), "0.3 0.3 0.35 1"),
    "upper_arm": (0.3, (UPPER_ARM, 0.05, 0.05), (UPPER_ARM / 2, 0.0, 0.0), "0.85 0.85 0.9 1"),
    "lower_arm": (0.25, (LOWER_ARM, 0.04, 0.04), (LOWER_ARM / 2, 0.0, 0.0), "0.85 0.85 0.9 1"),
    "gripper": (0.4, (GRIPPER_LENGTH, 0.12, 0.06), (GRIPPER_LENGTH / 2, 0.0, 0.0), "0.2 0.5 0.8 1"),
}

# (joint, parent, child, origin xyz in the parent's frame, axis); the first joint's parent is
# the Husky's base_link, at the arm's mount
_CHAIN: tuple[tuple[str, str, str, tuple[float, float, float], str], ...] = (
    ("shoulder_yaw", "", "shoulder", (0.0, 0.0, 0.0), "0 0 1"),
    ("shoulder_pitch", "shoulder", "upper_arm", (0.0, 0.0, _SHOULDER_HEIGHT), "0 1 0"),
    ("elbow", "upper_arm", "lower_arm", (UPPER_ARM, 0.0, 0.0), "0 1 0"),
    ("wrist", "lower_arm", "gripper", (LOWER_ARM, 0.0, 0.0), "0 1 0"),
)


def _link_xml(name: str, mass: float, size: tuple[float, float, float],
              centre: tuple[float, float, float], rgba: str) -> str:
    box = f'<box size="{size[0]} {size[1]} {size[2]}"/>'
    origin = f'<origin xyz="{centre[0]} {centre[1]} {centre[2]}" rpy="0 0 0"/>'
    # The collision box gives Bullet the link's inertia (it computes inertia from the collision
    # shapes); the world switches the arms' collisions off after loading.
    return (f'<link name="{name}"><inertial>{origin}<mass value="{mass}"/>'
            f'<inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>'
            f'<visual>{origin}<geometry>{box}</geometry><material name="{name}_colour">'
            f'<color rgba="{rgba}"/></material></visual>'
            f'<collision>{origin}<geometry>{box}</geometry></collision></link>')


def _arm_xml(arm: str) -> str:
    g = GEOMETRY[arm]
    parts = [_link_xml(f"{arm}_{name}", mass, size, centre, rgba)
             for name, (mass, size, centre, rgba) in _LINKS.items()]
    for (joint, parent, child, xyz, axis), (lo, hi), force in zip(_CHAIN, JOINT_LIMITS, JOINT_FORCES, strict=True):
        parent_link = f"{arm}_{parent}" if parent else "base_link"
        if not parent:
            xyz = (g.mount_x, g.mount_y, _MOUNT_Z)
        parts.append(f'<joint name="{arm}_{joint}" type="revolute"><parent link="{parent_link}"/>'
                     f'<child link="{arm}_{child}"/><origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="0 0 0"/>'
                     f'<axis xyz="{axis}"/><limit lower="{lo}" upper="{hi}" effort="{force}" velocity="3.0"/>'
                     f'</joint>')
    return "\n".join(parts)


def husky_with_arms_urdf(husky_urdf: Path) -> str:
    """The text of ``husky_urdf`` (pybullet_data's Husky) with the two arms added and ballast
    that keeps the robot's centre of mass where the Husky's is, its mesh paths made absolute
    so the text loads from anywhere."""
    text = husky_urdf.read_text()
    meshes = (husky_urdf.parent / "meshes").as_posix()
    text = text.replace('filename="meshes/', f'filename="{meshes}/')
    text = text.replace('<origin xyz="-0.08748 -0.00085 0.09947"/>',
                        f'<origin xyz="{_BALLASTED_CENTRE_X} -0.00085 0.09947"/>')
    arms = "\n".join(_arm_xml(arm) for arm in ARMS)
    closing = text.rindex("</robot>")
    return text[:closing] + arms + "\n" + text[closing:]
