"""Plans of the kitchen robot: setting the table, and navigating with a time limit.

The plans know nothing about learning. A navigation is given a time limit: the time model of
go2pose predicts how long it should take, once one is learned; until then a fixed limit applies.
"""

from __future__ import annotations

import math
import random

from roll_exec import achieve, current_executor, goal_plan, with_timeout

from .geometry import Pose
from .robot import Robot, go2pose, pick_up, put_down
from .world import PLACES

FIXED_TIMEOUT = 60.0
"""Seconds a navigation may take while no time model is learned."""

TIMEOUT_FACTOR = 1.5
TIMEOUT_MARGIN = 1.0
"""A navigation may take TIMEOUT_FACTOR times its predicted time plus TIMEOUT_MARGIN seconds."""

PICK_PLACES = ("counter", "cupboard", "dishwasher")
SET_PLACES = ("table_north", "table_south")
TABLEWARE = ("plate", "cup", "fork", "knife", "bowl")


def navigation_timeout(goal: Pose) -> float:
    """How long a navigation to `goal` may take: from the learned time model where there is one."""
    model = current_executor().models.get("go2pose", "time")
    if model is None:
        return FIXED_TIMEOUT
    return TIMEOUT_FACTOR * model(goal=goal) + TIMEOUT_MARGIN


async def navigate(robot: Robot, goal: Pose, timeout: float | None = None) -> Pose:
    """go2pose, aborted with a TimeoutFailure when it runs well past its expected time."""
    limit = navigation_timeout(goal) if timeout is None else timeout
    return await with_timeout(limit, go2pose(robot, goal))


def near(place: str, rng: random.Random) -> Pose:
    """A pose near a named place: where exactly the robot stands varies from errand to errand."""
    base = PLACES[place]
    return Pose(base.x + rng.uniform(-0.3, 0.3), base.y + rng.uniform(-0.3, 0.3),
                math.remainder(base.theta + rng.uniform(-0.6, 0.6), 2 * math.pi))


@goal_plan("entity_at_place")
async def bring(robot: Robot, entity: str, source: Pose, destination: Pose, arm: str) -> None:
    await navigate(robot, source)
    await pick_up(robot, entity, arm)
    await navigate(robot, destination)
    await put_down(robot, entity, arm)


async def set_the_table(robot: Robot, seed: int, rounds: int = 1) -> None:
    """Brings tableware from where it is kept to the table, `rounds` times."""
    rng = random.Random(seed)
    for _ in range(rounds):
        for entity in TABLEWARE:
            source = near(rng.choice(PICK_PLACES), rng)
            destination = near(rng.choice(SET_PLACES), rng)
            arm = rng.choice(("left", "right"))
            await achieve("entity_at_place", robot, entity, source, destination, arm)
