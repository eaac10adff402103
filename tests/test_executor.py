"""The executor: task tree, locals, fluents, par/pursue, failure and abort outcomes, events."""

from __future__ import annotations

import pytest

from roll_exec import (
    EventLog,
    Executor,
    MemorySink,
    PlanFailure,
    TimeoutFailure,
    achieve,
    changed,
    current_executor,
    current_task,
    goal_plan,
    par,
    pursue,
    routine,
    sleep,
    tag,
    wait_for,
    with_timeout,
)


class WheelBlocked(PlanFailure):
    pass


def make_executor(tick: float = 0.1) -> tuple[Executor, MemorySink]:
    sink = MemorySink()
    return Executor(tick=tick, events=EventLog([sink])), sink


def ends(sink: MemorySink) -> dict[int, object]:
    return {e[2]: e[3] for e in sink.events if e[0] == "task_end"}


def begins(sink: MemorySink) -> dict[int, tuple]:
    return {e[2]: e for e in sink.events if e[0] == "task_begin"}


@routine
async def move(distance: float, speed: float = 1.0) -> float:
    await sleep(distance / speed)
    return distance


@routine
async def blocked_move(after: float) -> None:
    await sleep(after)
    raise WheelBlocked("front left wheel stopped")


def test_routine_is_a_task_with_parent_args_and_times() -> None:
    executor, sink = make_executor()

    async def plan() -> float:
        return await move(0.5, speed=0.5)

    assert executor.run(plan()) == 0.5
    root, child = begins(sink)[1], begins(sink)[2]
    assert root[3:6] == (None, "plan", "main")
    assert child[1:] == (0.0, 2, 1, "routine", "move", [("distance", 0.5), ("speed", 0.5)])
    end = next(e for e in sink.events if e[0] == "task_end" and e[2] == 2)
    assert end[1] == pytest.approx(1.0) and end[3] == "succeeded"


def test_parameters_are_locals_and_local_changes_are_events() -> None:
    executor, sink = make_executor()
    seen = {}

    @routine
    async def go2pose(goal: tuple) -> None:
        task = current_task()
        seen["goal"] = task.locals["goal"]
        await sleep(0.2)
        task.set_local("path", [(0.0, 0.0), (1.0, 2.0)])

    executor.run(go2pose(("pose", 1.0, 2.0, 0.5)))
    assert seen["goal"] == ("pose", 1.0, 2.0, 0.5)
    local = [e for e in sink.events if e[0] == "local"]
    assert local == [("local", pytest.approx(0.2), 2, "path", [[0.0, 0.0], [1.0, 2.0]])]


def test_objects_that_events_cannot_carry_are_left_out_of_the_logged_arguments() -> None:
    executor, sink = make_executor()

    @routine
    async def grasp(robot: object, arm: str) -> None:
        await sleep(0.1)

    executor.run(grasp(object(), "left"))
    assert begins(sink)[2][6] == [("arm", "left")]


def test_failure_ends_task_as_failed_with_class_and_message_and_reaches_the_caller() -> None:
    executor, sink = make_executor()

    async def plan() -> str:
        try:
            await blocked_move(0.3)
        except WheelBlocked as failure:
            return str(failure)
        return "no failure"

    assert executor.run(plan()) == "front left wheel stopped"
    assert ends(sink)[2] == ("failed", "WheelBlocked", "front left wheel stopped")
    assert ends(sink)[1] == "succeeded"


def test_unhandled_failure_fails_every_task_up_the_tree() -> None:
    executor, sink = make_executor()

    @routine
    async def outer() -> None:
        await blocked_move(0.1)

    with pytest.raises(WheelBlocked):
        executor.run(outer())
    assert [ends(sink)[i][0] for i in (3, 2, 1)] == ["failed"] * 3


def test_par_runs_branches_concurrently_and_returns_all_results() -> None:
    executor, _ = make_executor()

    async def plan() -> list:
        return await par(move(0.3), move(0.5), move(0.1))

    assert executor.run(plan()) == [0.3, 0.5, 0.1]
    assert executor.now == pytest.approx(0.5)


def test_a_failing_par_branch_aborts_the_others_at_that_moment() -> None:
    executor, sink = make_executor()

    async def plan() -> None:
        await par(move(5.0), blocked_move(0.4))

    with pytest.raises(WheelBlocked):
        executor.run(plan())
    move_end = next(e for e in sink.events if e[0] == "task_end" and e[2] == 2)
    assert move_end[3] == "aborted" and move_end[1] == pytest.approx(0.4)


def test_pursue_returns_the_first_branch_and_aborts_the_rest() -> None:
    executor, sink = make_executor()

    async def plan() -> float:
        return await pursue(move(2.0), move(0.7), move(3.0))

    assert executor.run(plan()) == 0.7
    assert ends(sink)[2] == "aborted" and ends(sink)[3] == "succeeded" and ends(sink)[4] == "aborted"
    assert executor.now == pytest.approx(0.7)


def test_a_branch_failing_as_it_is_aborted_fails_pursue() -> None:
    """An error raised while a branch is aborted, by its cleanup, must not be dropped."""
    executor, _ = make_executor()

    async def observer() -> None:
        try:
            await sleep(3600.0)
        finally:
            raise WheelBlocked("the cleanup failed")

    async def plan() -> None:
        await pursue(observer(), move(0.5))

    with pytest.raises(WheelBlocked, match="the cleanup failed"):
        executor.run(plan())


def test_abort_reaches_nested_tasks_and_nested_par() -> None:
    executor, sink = make_executor()

    @routine
    async def errand() -> None:
        with tag("carry"):
            await par(move(4.0), move(5.0))

    async def plan() -> None:
        await pursue(errand(), sleep(1.0))

    executor.run(plan())
    outcomes = {begins(sink)[i][5]: ends(sink)[i] for i in ends(sink) if i != 1}
    assert outcomes == {"errand": "aborted", "carry": "aborted", "move": "aborted"}
    assert all(e[1] == pytest.approx(1.0) for e in sink.events if e[0] == "task_end" and e[2] != 1)


def test_with_timeout_aborts_the_plan_and_fails_with_a_timeout() -> None:
    executor, sink = make_executor()

    async def plan() -> None:
        await with_timeout(1.5, move(10.0))

    with pytest.raises(TimeoutFailure, match="1.50 s"):
        executor.run(plan())
    assert ends(sink)[2] == "aborted" and executor.now == pytest.approx(1.5)


def test_fluents_wake_waiting_plans_and_their_changes_are_events() -> None:
    executor, sink = make_executor()
    door = executor.fluent("door_open", False)
    log = []

    async def opener() -> None:
        await sleep(0.5)
        door.set(True)
        await sleep(0.5)
        door.set(False)

    async def watcher() -> None:
        log.append(("open", await wait_for(door), executor.now))
        log.append(("changed", await changed(door), executor.now))

    async def plan() -> None:
        await par(opener(), watcher())

    executor.run(plan())
    assert log == [("open", True, pytest.approx(0.5)), ("changed", False, pytest.approx(1.0))]
    fluent_events = [e for e in sink.events if e[0] == "fluent"]
    assert [(e[2], e[3]) for e in fluent_events] == [("door_open", False), ("door_open", True),
                                                      ("door_open", False)]


def test_setting_a_fluent_to_its_value_is_no_change() -> None:
    executor, sink = make_executor()
    speed = executor.fluent("speed", 1.0)
    speed.set(1.0)
    speed.set(2.0)
    executor.events.flush()
    assert [e[3] for e in sink.events if e[0] == "fluent"] == [1.0, 2.0]


def test_periodic_sensing_updates_a_fluent() -> None:
    executor, _ = make_executor()
    clock = executor.fluent("clock", 0.0)
    executor.every(0.5, lambda: clock.set(round(executor.now, 6)))

    async def plan() -> float:
        return await wait_for(clock, lambda t: t >= 2.0)

    assert executor.run(plan()) == 2.0


def test_goals_run_their_plans_as_goal_tasks() -> None:
    executor, sink = make_executor()

    @goal_plan("cup_at_place")
    async def carry(entity: str, place: str) -> str:
        await move(0.2)
        return f"{entity} at {place}"

    async def plan() -> str:
        return await achieve("cup_at_place", "cup", "table")

    assert executor.run(plan()) == "cup at table"
    goal = begins(sink)[2]
    assert goal[4:] == ("goal", "cup_at_place", [("entity", "cup"), ("place", "table")])
    assert begins(sink)[3][3] == 2


def test_tag_marks_a_block_as_a_task() -> None:
    executor, sink = make_executor()

    async def plan() -> None:
        with tag("first_step"):
            await move(0.1)
        await move(0.1)

    executor.run(plan())
    tagged, inside, after = begins(sink)[2], begins(sink)[3], begins(sink)[4]
    assert tagged[4:6] == ("tag", "first_step")
    assert inside[3] == tagged[2] and after[3] == 1


def test_a_plan_waiting_for_nothing_is_a_deadlock_not_a_hang() -> None:
    executor, _ = make_executor()
    never = executor.fluent("never", False)

    async def plan() -> None:
        await wait_for(never)

    with pytest.raises(RuntimeError, match="deadlock"):
        executor.run(plan())


def test_the_same_plan_gives_the_same_event_log() -> None:
    def run_once() -> list:
        executor, sink = make_executor(tick=1 / 240)
        pose = executor.fluent("robot_pose", ("pose", 0.0, 0.0, 0.0))

        @routine
        async def drive(goal: float) -> None:
            for step in range(5):
                pose.set(("pose", goal * step, 0.0, 0.0))
                await sleep(0.05)

        async def plan() -> None:
            await par(drive(1.0), pursue(drive(2.0), sleep(0.1)))

        executor.run(plan())
        return sink.events

    first, second = run_once(), run_once()
    assert first == second and len(first) > 10


def test_current_executor_outside_a_plan_is_an_error() -> None:
    with pytest.raises(RuntimeError, match="not inside a plan"):
        current_executor()
