"""Tests of the robot's routines and plans in the simulated kitchen: the arm fluent, gripping and
putting down under physics, how long a grip takes with either arm, the person's fluents, the
plan that prepares pasta and its task tree, and that a run is the same for the same seed."""

from __future__ import annotations

import math

import pytest

from roll_exec import EventLog, Executor, MemorySink, achieve, sleep
from roll_sim import SURFACES, KitchenWorld, Pose
from roll_sim.plans import COOKING_TIME, prepare_pasta
from roll_sim.robot import ARMS, ObjectOutOfReach, Robot, grip, pick_up
from roll_sim.world import object_height


class Run:
    """A world with an executor logging into memory and the robot in it."""

    def __init__(self, seed: int, start: str | Pose = "door") -> None:
        self.world = KitchenWorld(seed=seed, start=start)
        self.memory = MemorySink()
        self.executor = Executor(tick=self.world.time_step, step=self.world.step, events=EventLog([self.memory]))
        self.robot = Robot(self.world, self.executor)

    def __call__(self, plan):
        return self.executor.run(plan)

    @property
    def events(self) -> list[tuple]:
        self.executor.events.flush()
        return self.memory.events

    def tasks(self, name: str | None = None) -> list[dict]:
        """Every task (of that name) with its begin and end."""
        ends = {e[2]: e for e in self.events if e[0] == "task_end"}
        return [{"id": e[2], "parent": e[3], "kind": e[4], "name": e[5], "args": dict(e[6]), "begin": e[1],
                 "end": ends[e[2]][1], "outcome": ends[e[2]][3]}
                for e in self.events if e[0] == "task_begin" and (name is None or e[5] == name)]

    def locals(self, task_id: int, name: str) -> list:
        return [e[4] for e in self.events if e[0] == "local" and e[2] == task_id and e[3] == name]

    def fluent_changes(self, name: str) -> list[tuple[float, object]]:
        return [(e[1], e[3]) for e in self.events if e[0] == "fluent" and e[2] == name]

    def close(self) -> None:
        self.world.close()


def facing(seed: int, entity: str, lateral: float, back: float) -> Pose:
    """A pose facing north (towards the counter and the dishwasher) ``back`` metres south of
    an object, with the object ``lateral`` metres to its left."""
    probe = KitchenWorld(seed=seed)
    try:
        x, y, _ = probe.object_position(entity)
    finally:
        probe.close()
    return Pose(x + lateral, y - back, math.pi / 2)


def descendants(tasks: list[dict], root: int) -> list[dict]:
    children: dict[int, list[dict]] = {}
    for task in tasks:
        children.setdefault(task["parent"], []).append(task)
    found, todo = [], [root]
    while todo:
        for child in children.get(todo.pop(), []):
            found.append(child)
            todo.append(child["id"])
    return found


# -- fluents ------------------------------------------------------------------------------------


def test_standing_still_leaves_arm_joints_alone_and_moving_an_arm_changes_it():
    run = Run(seed=9)
    try:
        start = run.fluent_changes("arm_joints")
        assert len(start) == 1 and len(start[0][1]) == 8
        run(sleep(5.0))  # the person is still outside: nothing moves
        assert [len(run.fluent_changes(f)) for f in ("arm_joints", "person_in_kitchen", "person_in_path")] == [1, 1, 1]
        assert len(run.fluent_changes("robot_pose")) <= 3  # a standing Husky creeps 0.1 mm in 2.5 s

        async def reach() -> None:
            await grip(run.robot, "fork", "left")  # out of reach from the door, but it tries

        with pytest.raises(ObjectOutOfReach):
            run(reach())
        changes = run.fluent_changes("arm_joints")
        assert len(changes) > 10
        assert all(isinstance(q, float) and round(q, 3) == q for _, values in changes for q in values)
    finally:
        run.close()


def test_person_fluents_follow_the_person_in_and_out_of_the_kitchen():
    run = Run(seed=9)  # the person comes in at 10 s, passes the robot at the door, leaves at 27 s
    try:
        run(sleep(30.0))
        inside = run.fluent_changes("person_in_kitchen")
        near = run.fluent_changes("person_in_path")
        assert [v for _, v in inside] == [False, True, False]
        assert 9.5 < inside[1][0] < 10.5 and 26.5 < inside[2][0] < 27.5
        assert [v for _, v in near][:2] == [False, True] and near[-1][1] is False
        assert inside[1][0] <= near[1][0] < inside[2][0]
    finally:
        run.close()


# -- gripping and putting down -------------------------------------------------------------------


def test_bring_grips_with_a_constraint_and_puts_the_object_on_the_table():
    seed = 0
    run = Run(seed, start=facing(seed, "fork", 0.2, 1.0))
    try:
        world = run.world
        x, y, _ = world.object_position("fork")
        source = run.robot.pose.value
        destination = Pose(0.5, 1.2, -math.pi / 2)
        run(achieve("entity_at_place", run.robot, "fork", source, destination, "left"))

        goal, = run.tasks("entity_at_place")
        assert goal["kind"] == "goal" and goal["outcome"] == "succeeded" and goal["args"]["arm"] == "left"
        (pick,), (put,) = run.tasks("pick_up"), run.tasks("put_down")
        (gripped,), (dropped,) = run.tasks("grip"), run.tasks("drop")
        assert pick["parent"] == put["parent"] == goal["id"]
        assert gripped["parent"] == pick["id"] and dropped["parent"] == put["id"]
        assert pick["end"] <= put["begin"]
        # the pose of the object as the grip began, as a pose term
        (pose,) = run.locals(gripped["id"], "object_pose")
        assert pose[0] == "pose" and pose[1:3] == pytest.approx((x, y), abs=0.005)
        (spot,) = run.locals(dropped["id"], "destination")

        # the fork stands on the table where drop put it, and nothing holds it
        world.step(120)
        assert world.held("left") is None and world.held_objects() == frozenset()
        assert world.surface_under("fork") == "table"
        fx, fy, fz = world.object_position("fork")
        assert (fx, fy) == pytest.approx(spot[1:3], abs=0.03)
        assert fz == pytest.approx(SURFACES["table"].top + object_height("fork") / 2, abs=0.01)
    finally:
        run.close()


def test_an_object_out_of_reach_fails_the_grip_and_the_arm_is_tucked_again():
    run = Run(seed=0, start=facing(0, "fork", 0.0, 1.6))  # too far back

    async def attempt() -> None:
        await pick_up(run.robot, "fork", "right")

    try:
        with pytest.raises(ObjectOutOfReach, match="out of reach of the right arm"):
            run(attempt())
        (gripped,) = run.tasks("grip")
        assert gripped["outcome"][:2] == ("failed", "ObjectOutOfReach")
        assert run.tasks("pick_up")[0]["outcome"][:2] == ("failed", "ObjectOutOfReach")
        assert run.world.held("right") is None and run.world.surface_under("fork") == "counter"
        assert run.world.arm_joints("right") == pytest.approx(run.world.arm_joints("left"), abs=0.02)  # tucked
    finally:
        run.close()


def grip_time(seed: int, entity: str, arm: str, lateral: float, back: float) -> float:
    run = Run(seed, start=facing(seed, entity, lateral, back))
    try:
        run(grip(run.robot, entity, arm))
        (task,) = run.tasks("grip")
        assert run.world.held(arm) == entity
        return task["end"] - task["begin"]
    finally:
        run.close()


def test_a_grip_takes_longer_with_the_arm_reaching_across_the_body():
    # the fork 0.3 m to the robot's left: the right arm has to turn across the body
    near, far = (grip_time(0, "fork", arm, 0.3, 0.95) for arm in ARMS)
    assert far > near + 0.3
    # and farther away takes longer with the same arm
    assert grip_time(0, "fork", "left", 0.3, 1.15) > near


# -- preparing pasta -----------------------------------------------------------------------------

PASTA_SEED = 3  # a grip of the pot is out of reach of the arm tried first


@pytest.fixture(scope="module")
def pasta():
    run = Run(PASTA_SEED)
    run(prepare_pasta(run.robot, seed=PASTA_SEED))
    yield run
    run.close()


def test_prepare_pasta_is_a_tagged_task_with_navigations_grips_and_drops(pasta):
    tasks = pasta.tasks()
    (plan,) = [t for t in tasks if t["name"] == "prepare_pasta"]
    assert plan["kind"] == "tag" and plan["outcome"] == "succeeded"
    inside = descendants(tasks, plan["id"])
    names = [t["name"] for t in inside]
    assert names.count("go2pose") >= 5
    assert names.count("grip") >= 4 and names.count("drop") >= 4
    assert names.count("pick_up") == names.count("grip") and names.count("put_down") == names.count("drop")
    assert {"fetch_pot_and_pasta", "put_pot_on_stove", "cook", "lay_plate", "serve"} <= set(names)
    assert all(plan["begin"] <= t["begin"] <= t["end"] <= plan["end"] for t in inside)
    assert {t["args"]["entity"] for t in inside if t["name"] == "grip"} == {"pot", "pasta", "plate"}
    assert {t["args"]["arm"] for t in inside if t["name"] == "grip"} == set(ARMS)
    (cook,) = [t for t in inside if t["name"] == "cook"]
    assert cook["end"] - cook["begin"] == pytest.approx(COOKING_TIME)
    # served: the pot and the plate on the table, the pasta by the stove or on the table
    world = pasta.world
    assert world.surface_under("pot") == world.surface_under("plate") == "table"
    assert world.surface_under("pasta") in ("counter", "table")
    assert world.held_objects() == frozenset()


def test_prepare_pasta_grips_with_the_other_arm_when_the_first_is_out_of_reach(pasta):
    grips = [t for t in pasta.tasks("grip")]
    failed = [t for t in grips if t["outcome"] != "succeeded"]
    assert failed, "this seed was chosen for a grip out of reach"
    for miss in failed:
        assert miss["outcome"][:2] == ("failed", "ObjectOutOfReach")
        retry = next(t for t in grips if t["begin"] > miss["end"])
        assert retry["args"]["entity"] == miss["args"]["entity"]
        assert retry["args"]["arm"] != miss["args"]["arm"] and retry["outcome"] == "succeeded"


def test_the_same_seed_gives_the_same_events(pasta):
    again = Run(PASTA_SEED)
    try:
        again(prepare_pasta(again.robot, seed=PASTA_SEED))
        assert again.events == pasta.events  # exactly: poses, joint angles, times
        assert again.world.object_position("pot") == pasta.world.object_position("pot")
    finally:
        again.close()
    with KitchenWorld(seed=PASTA_SEED + 1) as other:
        assert other.object_position("pot") != pasta.world.object_position("pot")
