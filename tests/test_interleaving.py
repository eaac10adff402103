"""The transformation of the pasta plan and the table setting into one plan (roll_sim.interleaving):
which steps the schedule puts into which idle window, and the interleaved plan run by the
executor, on time and with a step that overruns its window."""

from __future__ import annotations

import pytest

from roll_exec import EventLog, Executor, MemorySink, current_executor, sleep
from roll_sim.interleaving import (NAVIGATION, Prediction, interleaved_plan, make_schedule, mean_durations,
                                   split_seeds)
from roll_sim.plans import Step, Stove, waiting_step

TICK = 0.05


def steps_of(*names: str, arms: int = 1) -> list[Step]:
    return [Step(name, lambda: sleep(1.0), arms=arms) for name in names]


def pasta_shape(stove: Stove | None = None, busy_arms: int = 0) -> list[Step]:
    """A pasta plan's shape: robot steps around two idle steps (the second keeps `busy_arms`)."""
    executor = Executor(tick=TICK)
    stove = stove or Stove(executor)
    cook = waiting_step("cook", stove.cooked)
    cook = Step(cook.name, cook.body, arms=busy_arms, waits_for=cook.waits_for)
    return [*steps_of("fetch"), waiting_step("boil", stove.boiling), *steps_of("add"), cook, *steps_of("serve")]


def test_steps_go_only_into_windows_they_are_predicted_to_fit_with_the_way_back():
    durations = {"boil": Prediction(60.0, 5.0), "cook": Prediction(30.0, 0.0), NAVIGATION: Prediction(5.0, 1.0),
                 "a": Prediction(20.0, 2.0), "b": Prediction(20.0, 2.0), "c": Prediction(10.0, 1.0),
                 "d": Prediction(24.0, 0.0), "e": Prediction(12.0, 1.0)}
    schedule = make_schedule(pasta_shape(), steps_of("a", "b", "c", "d", "e"), durations)
    boil, cook = schedule.windows
    # boil: 60 - 5 = 55 at the shortest, less 6 for the way back: 49; a (22) and b (22) fit, and
    # then nothing else (5 s left); cook: 30 - 6 = 24, c (11) fits, d (24) not after it, e (13) does
    assert (boil.idle_step, boil.steps) == ("boil", ("a", "b"))
    assert boil.predicted_s == 55.0 and boil.return_s == 6.0 and sum(boil.predicted_steps_s) + 6.0 <= 55.0
    assert (cook.idle_step, cook.steps) == ("cook", ("c", "e"))
    assert sum(cook.predicted_steps_s) + cook.return_s <= cook.predicted_s
    assert schedule.after == ("d",)


def test_a_step_needing_more_arms_than_a_window_leaves_free_or_without_a_prediction_waits_for_the_end():
    durations = {"boil": Prediction(100.0), "cook": Prediction(100.0), NAVIGATION: Prediction(5.0),
                 "two_handed": Prediction(20.0), "one_handed": Prediction(10.0)}
    table = [*steps_of("two_handed", arms=2), *steps_of("one_handed"), *steps_of("unknown")]
    schedule = make_schedule(pasta_shape(busy_arms=1), table, durations)
    assert [(w.idle_step, w.steps) for w in schedule.windows] == [("boil", ("two_handed", "one_handed"))]
    assert schedule.after == ("unknown",)
    # with the boil window too short for both, the cook window keeps an arm busy: no two-handed step there
    durations["boil"] = Prediction(16.0)
    schedule = make_schedule(pasta_shape(busy_arms=1), table, durations)
    assert [(w.idle_step, w.steps) for w in schedule.windows] == [("boil", ("one_handed",))]
    assert schedule.after == ("two_handed", "unknown")


def test_the_baseline_is_each_subtasks_mean_measured_duration_without_spread():
    measured = {"boil": [70.0, 90.0], "cook": [80.0, 80.0], NAVIGATION: [4.0, 6.0], "a": [10.0, 30.0], "b": [5.0],
                "never_measured": []}
    durations = mean_durations(measured)
    assert durations["boil"] == Prediction(80.0, 0.0) and durations["a"] == Prediction(20.0, 0.0)
    assert durations["b"] == Prediction(5.0, 0.0) and "never_measured" not in durations


def test_the_baseline_schedules_steps_into_a_generous_window():
    # boil 80 s less the way back (5 s) leaves 75 s: a (20 s) and b (5 s) fit by their means
    measured = {"boil": [70.0, 90.0], "cook": [8.0], NAVIGATION: [4.0, 6.0], "a": [10.0, 30.0], "b": [5.0]}
    schedule = make_schedule(pasta_shape(), steps_of("a", "b"), mean_durations(measured))
    assert [(w.idle_step, w.steps) for w in schedule.windows] == [("boil", ("a", "b"))]
    assert schedule.after == ()


def test_the_durations_are_learned_on_seeds_the_plans_are_not_compared_on():
    learning, evaluation = split_seeds(7, 3, 5)
    assert learning == [7, 8, 9] and len(evaluation) == 5
    assert not set(learning) & set(evaluation)


class Kitchen:
    """The interleaved plan of a pasta plan and a table setting whose steps only take time: an
    executor with no physics, the stove's real events, every task's span from the log."""

    def __init__(self, boil: float, cook: float, table_s: dict[str, float]) -> None:
        self.memory = MemorySink()
        self.executor = Executor(tick=TICK, events=EventLog([self.memory]))
        self.stove = Stove(self.executor, boil_time=boil, cooking_time=cook)
        self.pasta = [Step("fetch", lambda: sleep(5.0), arms=2), Step("put_on_stove", self.put_on_stove, arms=2),
                      waiting_step("boil", self.stove.boiling), Step("add", self.add),
                      waiting_step("cook", self.stove.cooked), Step("serve", lambda: sleep(5.0))]
        self.table = [Step(name, self.taking(seconds)) for name, seconds in table_s.items()]

    async def put_on_stove(self) -> None:
        await sleep(2.0)
        self.stove.heat()

    async def add(self) -> None:
        await sleep(2.0)
        self.stove.cook()

    @staticmethod
    def taking(seconds: float):
        return lambda: sleep(seconds)

    def way_back(self) -> Step:
        return Step("return_to_pasta", lambda: sleep(3.0), arms=0)

    def run(self, predicted: dict[str, Prediction]) -> None:
        schedule = make_schedule(self.pasta, self.table, predicted)
        self.schedule = schedule
        self.executor.run(interleaved_plan(schedule, self.pasta, self.table, self.way_back))
        self.executor.events.flush()

    def event_time(self, fluent: str) -> float:
        return next(e[1] for e in self.memory.events if e[0] == "fluent" and e[2] == fluent and e[3] is True)

    def span(self, name: str, nth: int = 0) -> tuple[float, float]:
        begin = [e for e in self.memory.events if e[0] == "task_begin" and e[5] == name][nth]
        (end,) = [e for e in self.memory.events if e[0] == "task_end" and e[2] == begin[2]]
        assert end[3] == "succeeded"
        return begin[1], end[1]


PREDICTED = {"boil": Prediction(30.0, 1.0), "cook": Prediction(20.0, 1.0), NAVIGATION: Prediction(3.0, 0.0),
             "set_cup": Prediction(10.0, 1.0), "set_fork": Prediction(10.0, 1.0), "set_bowl": Prediction(8.0, 1.0)}


def test_on_time_the_table_is_set_while_the_pasta_waits_and_the_pasta_never_waits_for_the_table():
    kitchen = Kitchen(boil=30.0, cook=20.0, table_s={"set_cup": 9.0, "set_fork": 10.0, "set_bowl": 7.0})
    kitchen.run(PREDICTED)
    assert [w.steps for w in kitchen.schedule.windows] == [("set_cup", "set_fork"), ("set_bowl",)]
    boiled, cooked = kitchen.event_time("water_boiling"), kitchen.event_time("pasta_cooked")
    assert kitchen.span("set_cup")[0] == pytest.approx(kitchen.span("boil")[0] - 22.0)  # the window opened
    assert kitchen.span("add")[0] == pytest.approx(boiled) and kitchen.span("serve")[0] == pytest.approx(cooked)
    # the whole as long as the pasta alone: 7 s of steps, the two waits, 2 s to add the pasta, 5 s to serve
    assert kitchen.executor.now == pytest.approx(7.0 + 30.0 + 2.0 + 20.0 + 5.0)


def test_a_step_that_overruns_its_window_delays_the_pasta_but_the_pasta_still_waits_for_its_event():
    # set_fork is predicted 10 s and takes 40: it runs past the boil, and the cooking waits for it
    kitchen = Kitchen(boil=30.0, cook=20.0, table_s={"set_cup": 9.0, "set_fork": 40.0, "set_bowl": 7.0})
    kitchen.run(PREDICTED)
    boiled = kitchen.event_time("water_boiling")
    fork_end = kitchen.span("set_fork")[1]
    back = kitchen.span("return_to_pasta")
    assert fork_end > boiled and back[0] == pytest.approx(fork_end)
    boil = kitchen.span("boil")
    assert boil[0] == pytest.approx(back[1]) and boil[1] == pytest.approx(boil[0])  # boiled already: no wait
    add = kitchen.span("add")
    assert add[0] == pytest.approx(max(back[1], boiled))
    # the cooking started late, so the second window is as long as always and the pasta waits for its event
    cooked = kitchen.event_time("pasta_cooked")
    assert cooked == pytest.approx(add[1] + 20.0)
    assert kitchen.span("serve")[0] == pytest.approx(cooked) and cooked > kitchen.span("set_bowl")[1]
    assert kitchen.span("cook")[1] == pytest.approx(cooked)


def test_the_stove_raises_its_event_on_the_tick_it_is_due_whatever_the_plan_does():
    memory = MemorySink()
    executor = Executor(tick=1 / 240, events=EventLog([memory]))
    stove = Stove(executor, boil_time=2.0, cooking_time=3.0)
    started = {}

    async def plan() -> None:
        await sleep(0.37)
        stove.heat()
        started["heat"] = current_executor().now
        await sleep(5.0)  # the plan sleeps past the boil: the event comes anyway

    executor.run(plan())
    executor.events.flush()
    changes = [(e[1], e[3]) for e in memory.events if e[0] == "fluent" and e[2] == "water_boiling"]
    assert changes[0][1] is False and changes[-1][1] is True
    assert changes[-1][0] - started["heat"] == pytest.approx(2.0, abs=1e-9)
    assert stove.cooked.value is False
