"""``roll_sim``: the pybullet kitchen world, its Husky base and the go-to-pose controller."""

from .control import Go2PoseController, Phase
from .geometry import Pose, angle_towards, distance, normalize_angle
from .world import PLACES, WHEELS, KitchenWorld

__all__ = [
    "PLACES",
    "WHEELS",
    "Go2PoseController",
    "KitchenWorld",
    "Phase",
    "Pose",
    "angle_towards",
    "distance",
    "normalize_angle",
]
