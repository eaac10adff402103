"""The simulated robot as plans see it: its pose fluent and its routines.

`go2pose` is a closed loop on the base's real simulated pose: every control period it reads
the pose, asks the controller for a velocity command and drives the wheels; physics does the
rest.
"""

from __future__ import annotations

from roll_exec import Executor, current_task, routine, sleep

from .control import Go2PoseController
from .geometry import Pose
from .world import KitchenWorld

CONTROL_PERIOD = 0.05
"""Seconds between two velocity commands (12 physics steps at 240 Hz)."""


class Robot:
    """The base in a kitchen world, sensed into the fluent `robot_pose` every control period."""

    def __init__(self, world: KitchenWorld, executor: Executor) -> None:
        self.world = world
        self.pose = executor.fluent("robot_pose", self._sensed_pose())
        executor.every(CONTROL_PERIOD, lambda: self.pose.set(self._sensed_pose()))

    def _sensed_pose(self) -> Pose:
        # Rounded to what a localisation would report, so a standing robot changes nothing.
        pose = self.world.robot_pose()
        return Pose(round(pose.x, 4), round(pose.y, 4), round(pose.theta, 4))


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
    """Grasps `entity` (the arm's motion is a timed action: the base has no arm model)."""
    current_task().set_local("grasped", entity)
    await sleep(1.0)


@routine
async def put_down(robot: Robot, entity: str, arm: str) -> None:
    await sleep(0.8)
