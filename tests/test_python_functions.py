"""Abstraction functions written in Python, and what a failing one does to an episode."""

from __future__ import annotations

import pytest

from roll_exec import EventLog, Executor, pursue, routine, sleep
from roll_exec.prolog import PrologEventStore
from roll_exec.specs import load_spec
from roll_learn import EXPERIENCE_CLASSES, ConfigError, MemoryExperience
from roll_learn.acquisition import ExperienceStore, Observer, acquire_experiences
from roll_learn.functions import abstraction_function


@abstraction_function
def turn_needed(start, goal):
    """Absolute heading change between two poses; refuses to work on a goal at x = 0."""
    if goal[1] == 0.0:
        raise ValueError("a goal on the y axis is not supported")
    return abs(goal[3] - start[3])


SPEC = """\
raw_experience(pyfun_move_exp,
    anonymous_automaton([ rpl(routine_execution(pyfun_move)),
                          begin([ start = fluent(robot_pose), goal = local(this, goal) ]) ]),
    []).

abstract_experience(pyfun_turn_exp,
    parent_experience(pyfun_move_exp),
    anonymous_automaton([ begin([ turn = turn_needed(var(start, begin), var(goal, begin)) ]) ]),
    [ experience_class(memory_experience, []) ]).
"""


@routine
async def pyfun_move(goal: tuple) -> None:
    await sleep(0.5)


def test_a_python_function_computes_features_and_its_failure_fails_only_that_episode(tmp_path) -> None:
    spec = tmp_path / "pyfun.pl"
    spec.write_text(SPEC)
    load_spec(spec)
    executor = Executor(tick=0.1, events=EventLog([PrologEventStore("pyfun")]))
    executor.fluent("robot_pose", ("pose", 0.0, 0.0, 0.5))
    observer = Observer("pyfun", ["pyfun_move_exp"], ExperienceStore(tmp_path))

    async def plan() -> None:
        for goal in [("pose", 1.0, 0.0, 2.0), ("pose", 0.0, 1.0, 0.0), ("pose", 2.0, 2.0, -1.0)]:
            await pyfun_move(goal)

    executor.run(pursue(acquire_experiences(observer, period=0.2), plan()))
    turns = [e.begin["turn"] for e in observer.store["pyfun_turn_exp"].retrieve()]
    assert turns == [pytest.approx(1.5), pytest.approx(1.5)]
    ((experience, task, reason),) = observer.counts["pyfun_move_exp"].failures
    assert (experience, task) == ("pyfun_turn_exp", 3)
    assert "a goal on the y axis is not supported" in reason


def test_a_storage_that_cannot_be_opened_is_refused_before_the_plan_runs(tmp_path) -> None:
    spec = tmp_path / "unopenable.pl"
    unopenable = "experience_class(database_experience, [database('no/such/dir.sqlite')])"
    spec.write_text(SPEC.replace("pyfun_", "unopenable_").replace("experience_class(memory_experience, [])", unopenable))
    load_spec(spec)
    with pytest.raises(ConfigError) as refused:
        Observer("unopenable", ["unopenable_move_exp"], ExperienceStore(tmp_path))
    assert str(refused.value) == (f"{spec}:6: the experience class of unopenable_turn_exp: cannot open experience database "
                                  f"{tmp_path}/no/such/dir.sqlite: directory {tmp_path}/no/such does not exist")


def test_a_users_own_experience_class_is_named_in_a_spec_like_the_built_in_ones(tmp_path) -> None:
    kept = []

    class Notebook(MemoryExperience):
        """Keeps experiences in memory and notes how many each store brought."""

        def store(self, experiences):
            experiences = list(experiences)
            kept.append(len(experiences))
            super().store(experiences)

    EXPERIENCE_CLASSES["notebook_experience"] = lambda options, name, base_dir: Notebook()
    try:
        spec = tmp_path / "notebook.pl"
        spec.write_text(SPEC.replace("pyfun_", "notebook_").replace("memory_experience", "notebook_experience"))
        load_spec(spec)
        executor = Executor(tick=0.1, events=EventLog([PrologEventStore("notebook")]))
        executor.fluent("robot_pose", ("pose", 0.0, 0.0, 0.5))
        observer = Observer("notebook", ["notebook_move_exp"], ExperienceStore(tmp_path))

        @routine
        async def notebook_move(goal: tuple) -> None:
            await sleep(0.5)

        async def plan() -> None:
            await notebook_move(("pose", 1.0, 0.0, 2.0))
            await notebook_move(("pose", 2.0, 1.0, 1.0))

        executor.run(pursue(acquire_experiences(observer, period=10.0), plan()))
        assert isinstance(observer.store["notebook_turn_exp"], Notebook)
        assert sum(kept) == 2 and len(observer.store["notebook_turn_exp"]) == 2
    finally:
        del EXPERIENCE_CLASSES["notebook_experience"]
