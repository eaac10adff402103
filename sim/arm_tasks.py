"""Pick-and-place tasks with the arm chosen by a function given to them (Table 1, arm_choice).

Each task brings a piece of tableware from where it is to the table (or back to where it is
kept, when it is on the table), as `set_the_table` does; what differs is only how the arm is
chosen, so the same seeds give the same tasks whichever chooser runs them. The pick-and-place
itself is the routine `pick_and_place`, whose arguments include the object's pose as seen
before gripping: the experience of specs/arm_time.pl, and the input its time model is called
with when an arm is to be chosen.
"""

from __future__ import annotations

import random
from collections.abc import Callable
from dataclasses import dataclass, field

from roll_exec import PlanFailure, current_executor, routine

from .geometry import Pose
from .plans import (PICK_PLACES, SET_PLACES, TABLEWARE, grippable, navigate, pick_up_with_either, place_of,
                    put_down_here_or_near, put_down_pose, side_arm, stand_near)
from .robot import ARMS, Robot

ArmChooser = Callable[[Robot, str, Pose, Pose], str]
"""Which arm to grip an object with, from the robot, the object, where the robot stands and
where it will put the object down."""

DECISION_ROUTINE = "pick_and_place"


def always(arm: str) -> ArmChooser:
    return lambda robot, entity, standing, destination: arm


def learned_arm(robot: Robot, entity: str, standing: Pose, destination: Pose) -> str:
    """The arm of the decision function registered for pick_and_place (use_decision_rule)."""
    return current_executor().models.decide(DECISION_ROUTINE, "arm", standing=standing,
                                            seen=robot.object_pose(entity), destination=destination)


def exploring(rng: random.Random) -> ArmChooser:
    """Either arm at random: experiences of both arms from the same kinds of situation."""
    return lambda robot, entity, standing, destination: rng.choice(ARMS)


@routine
async def pick_and_place(robot: Robot, entity: str, seen: Pose, arm: str, destination: Pose,
                         places: list[str]) -> None:
    """Picks up the object the robot stands by, drives to `destination` and puts it down
    (moving to the first of `places` with room if there is none within reach)."""
    arm = await pick_up_with_either(robot, entity, arm)
    await navigate(robot, destination)
    await put_down_here_or_near(robot, entity, arm, places, random.Random(0))


@dataclass
class TaskTimes:
    """The simulated seconds of each pick-and-place that ended, and how many failed."""

    seconds: list[float] = field(default_factory=list)
    failures: int = 0

    @property
    def total(self) -> float:
        return float(sum(self.seconds))


async def carry_tableware(robot: Robot, seed: int, rounds: int, choose: ArmChooser,
                          times: TaskTimes) -> None:
    """Rounds of setting the table and clearing it, a pick-and-place for each piece, the arm
    from `choose`. A failed pick-and-place is counted and the next piece goes on; what the
    arms still hold is put down where the robot stands, or failing that left held."""
    rng = random.Random(seed)
    for _ in range(rounds):
        for entity in TABLEWARE:
            where = place_of(robot, entity)
            if where is None or any(robot.holding(arm) is not None for arm in ARMS):
                continue
            source = stand_near(where, rng, grippable(robot, entity))
            targets = rng.sample(PICK_PLACES, len(PICK_PLACES)) if where in SET_PLACES else [rng.choice(SET_PLACES)]
            await navigate(robot, source)
            # where to put it down is drawn before the arm is chosen (with room for both arms
            # where there is), so that every chooser meets the same task
            destination = put_down_pose(robot, entity, side_arm(robot, entity, source), targets, rng)
            arm = choose(robot, entity, robot.pose.value, destination)
            start = current_executor().now
            try:
                await pick_and_place(robot, entity, robot.object_pose(entity), arm, destination, targets)
            except PlanFailure:
                times.failures += 1
                await _put_down_what_is_held(robot, targets)
                continue
            times.seconds.append(current_executor().now - start)


async def _put_down_what_is_held(robot: Robot, places: list[str]) -> None:
    for arm in ARMS:
        entity = robot.holding(arm)
        if entity is not None:
            try:
                await put_down_here_or_near(robot, entity, arm, places, random.Random(0))
            except PlanFailure:
                pass  # the next pieces are skipped while an arm is busy


def heuristic_arm(robot: Robot, entity: str, standing: Pose, destination: Pose) -> str:
    """Today's hand-written choice without its random draws: the arm on the object's side."""
    return side_arm(robot, entity, standing)
