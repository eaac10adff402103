"""Plans of the kitchen robot: setting the table, preparing pasta, and navigating with a time
limit.

The pasta plan and the table setting of :func:`lay_the_table` are made of steps
(:class:`Step`), each a tagged block; a step either needs the robot or only waits for an event
of the kitchen (the :class:`Stove`'s water boiling, its pasta cooked), so a plan knows where
its idle time is. :func:`set_the_table`, the rounds of setting and clearing of the demo and
Table 1, is one plan without steps.

The plans know nothing about learning. A navigation is given a time limit: the time model of
go2pose predicts how long it should take, once one is learned; until then a fixed limit applies.

Where the robot stands to handle an object is drawn near the place it handles it at (so the
situations vary from errand to errand), among poses from which an arm can reach it. The arm is
the one on the side the object is on, or, now and then, one drawn at random, so both arms are
seen gripping from varied situations; a grip out of reach is tried again with the other arm.
"""

from __future__ import annotations

import math
import random
from collections.abc import Awaitable, Callable
from dataclasses import dataclass

from roll_exec import Executor, Fluent, PlanFailure, achieve, current_executor, goal_plan, tag, wait_for, with_timeout

from .geometry import Pose
from .robot import ARMS, NoPlaceToPutDown, ObjectOutOfReach, Robot, go2pose, other_arm, pick_up, put_down
from .world import PLACES, SURFACES

FIXED_TIMEOUT = 60.0
"""Seconds a navigation may take while no time model is learned."""

TIMEOUT_FACTOR = 1.5
TIMEOUT_MARGIN = 1.0
"""A navigation may take TIMEOUT_FACTOR times its predicted time plus TIMEOUT_MARGIN seconds."""

PICK_PLACES = ("counter", "cupboard", "dishwasher")
SET_PLACES = ("table_north", "table_south")
TABLEWARE = ("plate", "cup", "fork", "knife", "bowl")

RANDOM_ARM = 0.25
"""How often the arm is drawn at random rather than chosen by the side the object is on."""

STANDING_TRIES = 20
"""How many standing poses near a place are drawn to find one from which the robot can act."""

BOIL_TIME = 80.0
"""Seconds the pot of water takes to come to the boil once it is on the stove, on average: a
small pot on an induction hob. The stove draws each day's time around it (see :class:`Stove`)."""

BOIL_TIME_VARIATION = 8.0
"""How far a day's boiling time lies from :data:`BOIL_TIME` at most, seconds (how full the pot
is, how cold the tap water)."""

COOKING_TIME = 80.0
"""Seconds the pasta cooks once it is in the boiling water (fresh pasta)."""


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


def stand_near(place: str, rng: random.Random, *fits: Callable[[Pose], bool]) -> Pose:
    """A pose near a place from which the robot can do what it came for: of
    :data:`STANDING_TRIES` poses drawn by :func:`near`, the first that passes the first test,
    else the first that passes the second, and so on; the place itself if none passes any."""
    poses = [near(place, rng) for _ in range(STANDING_TRIES)]  # the same draws whatever fits
    for fit in fits:
        for pose in poses:
            if fit(pose):
                return pose
    return PLACES[place]


def place_of(robot: Robot, entity: str) -> str | None:
    """Where the robot goes to take an object: the place in front of the surface it stands on
    (the side of the table nearer to it); None if it stands on none."""
    surface = robot.where(entity)
    if surface is None:
        return None
    if surface == "table":
        table = SURFACES["table"]
        return "table_north" if robot.object_pose(entity).y > 0.5 * (table.y0 + table.y1) else "table_south"
    return surface


def side_arm(robot: Robot, entity: str, standing: Pose) -> str:
    """The arm on the side of the object as seen from ``standing``."""
    seen = robot.object_pose(entity)
    lateral = -math.sin(standing.theta) * (seen.x - standing.x) + math.cos(standing.theta) * (seen.y - standing.y)
    return "left" if lateral > 0.0 else "right"


def choose_arm(robot: Robot, entity: str, standing: Pose, rng: random.Random) -> str:
    """The arm on the side of the object as seen from ``standing``; with probability
    :data:`RANDOM_ARM` one drawn at random instead."""
    by_side = side_arm(robot, entity, standing)
    return rng.choice(ARMS) if rng.random() < RANDOM_ARM else by_side


def grippable(robot: Robot, entity: str) -> Callable[[Pose], bool]:
    """Whether some arm can grip the object from a standing pose."""
    return lambda pose: any(robot.can_grip(entity, arm, pose) for arm in ARMS)


def room_for(robot: Robot, entity: str, arms: tuple[str, ...] = ARMS) -> Callable[[Pose], bool]:
    """Whether each of ``arms`` could put the object down from a standing pose."""
    return lambda pose: all(robot.can_put_down(entity, arm, pose) for arm in arms)


def put_down_pose(robot: Robot, entity: str, arm: str, places: list[str], rng: random.Random) -> Pose:
    """Where to stand to put an object down at the first of ``places`` that has room for it
    (within reach of both arms if it can be, of ``arm`` at least); near the first place if
    none has."""
    for place in places:
        pose = stand_near(place, rng, room_for(robot, entity), room_for(robot, entity, (arm,)))
        if room_for(robot, entity, (arm,))(pose):
            return pose
    return near(places[0], rng)


async def pick_up_with_either(robot: Robot, entity: str, arm: str) -> str:
    """Picks the object up with ``arm``; when it is out of that arm's reach, with the other arm
    if that one is free. Returns the arm that holds it."""
    try:
        await pick_up(robot, entity, arm)
        return arm
    except ObjectOutOfReach:
        if robot.holding(other_arm(arm)) is not None:
            raise
    await pick_up(robot, entity, other_arm(arm))
    return other_arm(arm)


@goal_plan("entity_at_place")
async def bring(robot: Robot, entity: str, source: Pose, destination: Pose, arm: str) -> None:
    await navigate(robot, source)
    arm = await pick_up_with_either(robot, entity, arm)
    await navigate(robot, destination)
    await put_down(robot, entity, arm)


async def set_the_table(robot: Robot, seed: int, rounds: int = 1) -> None:
    """Sets the table and clears it again in turn, `rounds` times: each round brings every
    piece of tableware that is not on the table to the table, and every piece that is to one of
    the places where tableware is kept (one drawn at random among those with room for it). A
    piece that stands on no surface is left alone."""
    rng = random.Random(seed)
    for _ in range(rounds):
        for entity in TABLEWARE:
            where = place_of(robot, entity)
            if where is None:
                continue
            source = stand_near(where, rng, grippable(robot, entity))
            arm = choose_arm(robot, entity, source, rng)
            targets = rng.sample(PICK_PLACES, len(PICK_PLACES)) if where in SET_PLACES else [rng.choice(SET_PLACES)]
            destination = put_down_pose(robot, entity, arm, targets, rng)
            await achieve("entity_at_place", robot, entity, source, destination, arm)


async def put_down_here_or_near(robot: Robot, entity: str, arm: str, places: list[str], rng: random.Random) -> None:
    """Puts an object down; if there is no room within reach, moves to the first of
    ``places`` that has room (see put_down_pose) and puts it down there."""
    try:
        await put_down(robot, entity, arm)
    except NoPlaceToPutDown:
        await navigate(robot, put_down_pose(robot, entity, arm, places, rng))
        await put_down(robot, entity, arm)


async def fetch(robot: Robot, entity: str, rng: random.Random, destination: str,
                elsewhere: tuple[str, ...] = ()) -> str:
    """Brings one object from where it is to the surface in front of ``destination`` (or, if
    there is no room there, of the first of ``elsewhere`` with room), not as a goal: the steps
    of a larger plan. Returns the arm that carried it."""
    where = place_of(robot, entity)
    if where is None:
        raise PlanFailure(f"the {entity} stands on no surface")
    standing = stand_near(where, rng, grippable(robot, entity))
    await navigate(robot, standing)
    arm = await pick_up_with_either(robot, entity, choose_arm(robot, entity, standing, rng))
    await navigate(robot, put_down_pose(robot, entity, arm, [destination, *elsewhere], rng))
    await put_down_here_or_near(robot, entity, arm, [destination, *elsewhere], rng)
    return arm


# -- plans made of steps ------------------------------------------------------------------------


class Stove:
    """The hob by the counter, a process of the kitchen rather than of the robot: once the pot
    is on it (:meth:`heat`) the water comes to the boil after ``boil_time`` seconds, and once
    the pasta is in (:meth:`cook`) it is cooked after ``cooking_time``. Each is a fluent that
    turns true at that instant, ``water_boiling`` and ``pasta_cooked``: the events the pasta
    plan waits on. The stove checks its clock at the start of every tick, so an event comes on
    the tick it is due, whatever the plan does meanwhile."""

    def __init__(self, executor: Executor, boil_time: float = BOIL_TIME, cooking_time: float = COOKING_TIME) -> None:
        self.executor = executor
        self.boil_time = boil_time
        self.cooking_time = cooking_time
        self.boiling = executor.fluent("water_boiling", False)
        self.cooked = executor.fluent("pasta_cooked", False)
        self.boiling.set(False)
        self.cooked.set(False)

    @classmethod
    def of_day(cls, executor: Executor, seed: int) -> Stove:
        """The stove of the day ``seed``: its boiling time drawn within
        :data:`BOIL_TIME_VARIATION` of :data:`BOIL_TIME`, its cooking time :data:`COOKING_TIME`."""
        variation = random.Random(f"boil-{seed}").uniform(-BOIL_TIME_VARIATION, BOIL_TIME_VARIATION)
        return cls(executor, BOIL_TIME + variation, COOKING_TIME)

    def heat(self) -> None:
        """The pot is on the stove: the water will boil ``boil_time`` seconds from now."""
        self._after(self.boil_time, self.boiling)

    def cook(self) -> None:
        """The pasta is in the boiling water: it will be cooked ``cooking_time`` seconds from now."""
        self._after(self.cooking_time, self.cooked)

    def _after(self, seconds: float, fluent: Fluent) -> None:
        executor = self.executor
        due = executor.now + seconds - 0.5 * executor.tick  # the tick on which it is due, not one later

        def check() -> None:
            if executor.now >= due:
                fluent.set(True)
                stop()

        stop = executor.every(executor.tick, check)


def always() -> bool:
    return True


@dataclass(frozen=True)
class Step:
    """One step of a plan made of steps: a tagged block named ``name`` whose body is ``body()``.

    A step either needs the robot (it drives or uses ``arms`` of its arms, starting wherever
    the robot is, navigation included) or only waits: an *idle* step's body waits for the
    fluent ``waits_for`` to be true, and while it waits the robot is free. ``when`` says, as
    the step comes up, whether it is to run at all (a branch of the plan: fetching the pasta on
    its own only if it could not be taken along)."""

    name: str
    body: Callable[[], Awaitable[object]]
    arms: int = 1
    waits_for: Fluent | None = None
    when: Callable[[], bool] = always

    @property
    def idle(self) -> bool:
        return self.waits_for is not None


def waiting_step(name: str, fluent: Fluent) -> Step:
    """An idle step: it waits for ``fluent`` to be true and needs neither the base nor an arm."""
    return Step(name, lambda: wait_for(fluent), arms=0, waits_for=fluent)


async def run_step(step: Step) -> None:
    """Runs a step as its tagged block."""
    with tag(step.name):
        await step.body()


async def run_steps(name: str, steps: list[Step]) -> None:
    """Runs the steps in order inside the tag ``name``, each one whose ``when`` holds."""
    with tag(name):
        for step in steps:
            if step.when():
                await run_step(step)


class PastaPlan:
    """The steps of preparing pasta (the paper's section 4.3): fetch the pot and the pasta from
    the cupboard, one in each hand; put the pot on the stove (the water starts heating) and the
    pasta by it; wait for the water to boil (idle); tip the pasta in (it starts cooking) and
    put the packet back; wait for the pasta to cook (idle); lay a plate on the table; serve the
    pot next to it.

    It copes with failures on the way: a grip out of reach is tried with the other arm; if
    the pasta cannot be taken along with the pot, it is fetched on its own once the pot is on
    the stove; with no room to put something down within reach, the robot moves and tries
    again (the pasta, if the counter is full, goes on the table)."""

    def __init__(self, robot: Robot, seed: int, stove: Stove) -> None:
        self.robot = robot
        self.rng = random.Random(seed)
        # adding the pasta draws from a generator of its own, so the other steps draw what
        # they drew before the plan had that step
        self.adding_rng = random.Random(f"add_pasta-{seed}")
        self.stove = stove
        self.pot_arm = ARMS[0]
        self.pasta_arm: str | None = None

    def steps(self) -> list[Step]:
        return [Step("fetch_pot_and_pasta", self.fetch_pot_and_pasta, arms=2),
                Step("put_pot_on_stove", self.put_pot_on_stove, arms=2),
                Step("fetch_pasta", self.fetch_pasta, when=lambda: self.pasta_arm is None),
                waiting_step("boil_water", self.stove.boiling),
                Step("add_pasta", self.add_pasta),
                waiting_step("cook", self.stove.cooked),
                Step("lay_plate", self.lay_plate),
                Step("serve", self.serve)]

    async def fetch_pot_and_pasta(self) -> None:
        robot, rng = self.robot, self.rng
        both = grippable(robot, "pot"), grippable(robot, "pasta")
        standing = stand_near("cupboard", rng, lambda pose: all(fit(pose) for fit in both), both[0])
        await navigate(robot, standing)
        self.pot_arm = await pick_up_with_either(robot, "pot", choose_arm(robot, "pot", standing, rng))
        self.pasta_arm = other_arm(self.pot_arm)
        try:
            await pick_up(robot, "pasta", self.pasta_arm)
        except ObjectOutOfReach:
            self.pasta_arm = None  # the free hand cannot reach it: fetch it on its own later

    async def put_pot_on_stove(self) -> None:
        robot, rng, pot_arm, pasta_arm = self.robot, self.rng, self.pot_arm, self.pasta_arm
        room = [room_for(robot, "pot", (pot_arm,))]
        if pasta_arm is not None:
            room.insert(0, lambda pose: all(fit(pose) for fit in (
                room_for(robot, "pot", (pot_arm,)), room_for(robot, "pasta", (pasta_arm,)))))
        await navigate(robot, stand_near("counter", rng, *room))
        await put_down_here_or_near(robot, "pot", pot_arm, ["counter"], rng)
        self.stove.heat()
        if pasta_arm is not None:  # by the pot, or, if the counter is full, on the table
            await put_down_here_or_near(robot, "pasta", pasta_arm, ["counter", *SET_PLACES], rng)

    async def fetch_pasta(self) -> None:
        await fetch(self.robot, "pasta", self.rng, "counter", SET_PLACES)

    async def add_pasta(self) -> None:
        """Takes the pasta, tips it into the boiling water and puts the packet back: the
        pasta cooks from the moment the packet is down."""
        robot, rng = self.robot, self.adding_rng
        where = place_of(robot, "pasta") or "counter"
        standing = stand_near(where, rng, grippable(robot, "pasta"))
        await navigate(robot, standing)
        arm = await pick_up_with_either(robot, "pasta", choose_arm(robot, "pasta", standing, rng))
        await put_down_here_or_near(robot, "pasta", arm, [where, "counter", *SET_PLACES], rng)
        self.stove.cook()

    async def lay_plate(self) -> None:
        if self.robot.where("plate") != "table":
            await fetch(self.robot, "plate", self.rng, self.rng.choice(SET_PLACES))

    async def serve(self) -> None:
        await fetch(self.robot, "pot", self.rng, place_of(self.robot, "plate") or self.rng.choice(SET_PLACES))


async def prepare_pasta(robot: Robot, seed: int, stove: Stove | None = None) -> None:
    """Prepares pasta: the steps of :class:`PastaPlan`, each a tagged block inside the tag
    ``prepare_pasta``, on the stove of the day ``seed`` unless one is given."""
    stove = stove or Stove.of_day(current_executor(), seed)
    await run_steps("prepare_pasta", PastaPlan(robot, seed, stove).steps())


TABLE_PIECES = ("cup", "fork", "knife", "bowl")
"""What :class:`TableSetting` puts on the table: the plate comes with the pasta."""


class TableSetting:
    """Setting the table as steps of their own, one a piece of :data:`TABLE_PIECES`: the step
    ``set_<piece>`` brings it, as the goal ``entity_at_place``, from where it is kept to one
    side of the table, starting wherever the robot is. A piece already on the table, or on no
    surface, is left alone. Unlike :func:`set_the_table` it never clears the table."""

    def __init__(self, robot: Robot, seed: int, pieces: tuple[str, ...] = TABLE_PIECES) -> None:
        self.robot = robot
        self.rng = random.Random(seed)
        self.pieces = pieces

    def steps(self) -> list[Step]:
        return [Step(f"set_{piece}", self._setter(piece)) for piece in self.pieces]

    def _setter(self, piece: str) -> Callable[[], Awaitable[None]]:
        return lambda: self.set_piece(piece)

    async def set_piece(self, entity: str) -> None:
        robot, rng = self.robot, self.rng
        where = place_of(robot, entity)
        if where is None or where in SET_PLACES:
            return
        source = stand_near(where, rng, grippable(robot, entity))
        arm = choose_arm(robot, entity, source, rng)
        destination = put_down_pose(robot, entity, arm, [rng.choice(SET_PLACES)], rng)
        await achieve("entity_at_place", robot, entity, source, destination, arm)


async def lay_the_table(robot: Robot, seed: int, pieces: tuple[str, ...] = TABLE_PIECES) -> None:
    """Sets the table: the steps of :class:`TableSetting` inside the tag ``lay_the_table``."""
    await run_steps("lay_the_table", TableSetting(robot, seed, pieces).steps())
