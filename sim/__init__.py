"""``roll_sim``: the pybullet kitchen world, its Husky base with two arms, the go-to-pose
controller and the person who comes and goes."""

from .arms import ARM_JOINTS, ARMS
from .control import Go2PoseController, Phase
from .geometry import Pose, angle_towards, distance, normalize_angle
from .person import PersonScript
from .world import AREAS, PLACES, SURFACES, TABLEWARE, WHEELS, KitchenWorld, Surface

__all__ = [
    "ARMS",
    "ARM_JOINTS",
    "AREAS",
    "PLACES",
    "SURFACES",
    "TABLEWARE",
    "WHEELS",
    "Go2PoseController",
    "KitchenWorld",
    "PersonScript",
    "Phase",
    "Pose",
    "Surface",
    "angle_towards",
    "distance",
    "normalize_angle",
]
