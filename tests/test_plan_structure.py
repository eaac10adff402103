"""A plan's structure read from a run (roll_exec.plan_structure), and the duration specs made
from it (roll_sim.interleaving): they load, and observed over a real run in the kitchen give one
episode per executed sub-plan with its duration."""

from __future__ import annotations

import pytest

from roll_exec import EventLog, Executor, MemorySink, PlanFailure, achieve, goal_plan, routine, sleep, tag
from roll_exec.plan_structure import (GOAL, ROUTINE, TAG, Block, PlanStructure, SubPlan, all_subplans,
                                      record_structure, structure_of_log)
from roll_exec.prolog import PrologEventStore
from roll_exec.specs import SpecError, load_spec
from roll_learn.acquisition import ExperienceStore, Observer
from roll_sim import KitchenWorld
from roll_sim.interleaving import abstract_name, atom, experience_specs, generated_specs, load_generated_specs, raw_name
from roll_sim.plans import TableSetting, run_steps
from roll_sim.robot import Robot


@routine
async def walk(metres: float) -> None:
    await sleep(metres)


@routine
async def grasp(thing: str) -> None:
    if thing == "glass":
        raise PlanFailure("slipped")
    await sleep(0.5)


@goal_plan("thing_fetched")
async def fetch_thing(thing: str) -> None:
    await walk(1.0)
    await grasp(thing)


async def helper(thing: str) -> None:
    """Not a task: the routines it calls belong to the block that called it."""
    await achieve("thing_fetched", thing)


async def chores(take_glass: bool) -> None:
    with tag("chores"):
        with tag("tidy"):
            await walk(2.0)
            await helper("cup")
        if take_glass:
            with tag("fragile"):
                try:
                    await grasp("glass")
                except PlanFailure:
                    await walk(0.5)
        with tag("rest"):
            await sleep(1.0)


def recorded(take_glass: bool) -> PlanStructure:
    (structure,) = record_structure(Executor(tick=0.05), chores(take_glass), ["chores"])
    return structure


def test_blocks_are_the_plans_tags_with_the_routines_and_goals_run_inside_them_through_helpers():
    structure = recorded(take_glass=True)
    assert structure == PlanStructure("chores", (
        Block("tidy", (SubPlan("walk", ROUTINE), SubPlan("thing_fetched", GOAL), SubPlan("grasp", ROUTINE))),
        Block("fragile", (SubPlan("grasp", ROUTINE), SubPlan("walk", ROUTINE))),
        Block("rest", ())))
    assert structure.subplans() == [SubPlan("tidy", TAG), SubPlan("fragile", TAG), SubPlan("rest", TAG),
                                    SubPlan("walk", ROUTINE), SubPlan("thing_fetched", GOAL),
                                    SubPlan("grasp", ROUTINE)]


def test_a_branch_not_taken_is_missing_from_a_run_and_merging_runs_gives_every_branch():
    without = recorded(take_glass=False)
    assert [block.name for block in without.blocks] == ["tidy", "rest"]
    both = without.merged(recorded(take_glass=True))
    assert [block.name for block in both.blocks] == ["tidy", "rest", "fragile"]
    with pytest.raises(ValueError, match="cannot merge"):
        both.merged(PlanStructure("other", ()))


def test_a_plan_that_did_not_run_is_named_with_the_tags_that_did():
    memory = MemorySink()
    executor = Executor(tick=0.05, events=EventLog([memory]))
    executor.run(chores(take_glass=False))
    executor.events.flush()
    with pytest.raises(LookupError, match="no block tagged 'dinner' ran; the tags that ran: chores, rest, tidy"):
        structure_of_log(memory.events, "dinner")


def test_generated_specs_name_each_subplan_once_and_quote_names_prolog_cannot_take_bare():
    subplans = all_subplans([recorded(True), PlanStructure("other", (Block("tidy", (SubPlan("walk", ROUTINE),)),))])
    assert [s.name for s in subplans] == ["tidy", "fragile", "rest", "walk", "thing_fetched", "grasp"]
    text = generated_specs(subplans, ["chores", "other"])
    assert text.count("raw_experience(") == text.count("learning_problem(") == 6
    assert "rpl(tagged(fragile))" in text and "rpl(routine_execution(grasp))" in text
    assert "rpl(goal_achievement(thing_fetched))" in text
    assert atom("Set cup") == "'Set cup'" and atom("it's") == "'it\\'s'" and atom("set_cup") == "set_cup"


def test_a_generated_spec_edited_wrongly_is_refused_with_its_file_and_line(tmp_path):
    text = generated_specs([SubPlan("tidy", TAG)]).replace("learning_system(mean, [])", "learning_system(mean, [depth(3)])")
    text = text.replace("rpl(tagged(tidy))", "rpl(tagged_block(tidy))")
    path = tmp_path / "broken.pl"
    path.write_text(text)
    with pytest.raises(SpecError) as refused:
        load_spec(path)
    line = 1 + next(i for i, content in enumerate(text.splitlines()) if "tagged_block" in content)
    assert any(m.line == line and "tagged_block" in m.message for m in refused.value.mistakes)


@pytest.fixture(scope="module")
def kitchen_run(tmp_path_factory):
    """Two pieces of the table setting in the kitchen, recorded into the Prolog store; the
    specs made from the run's structure are loaded and observe it afterwards."""
    folder = tmp_path_factory.mktemp("structure")
    run = "plan-structure-kitchen"
    world = KitchenWorld(seed=5)
    memory = MemorySink()
    executor = Executor(tick=world.time_step, step=world.step, events=EventLog([PrologEventStore(run), memory]))
    robot = Robot(world, executor)
    try:
        plan = run_steps("lay_the_table", TableSetting(robot, 5, ("cup", "fork")).steps())
        (structure,) = record_structure(executor, plan, ["lay_the_table"])
    finally:
        world.close()
    subplans = structure.subplans()
    path = folder / "subtasks.pl"
    path.write_text(generated_specs(subplans, ["lay_the_table"]))
    load_generated_specs(path, subplans)
    store = ExperienceStore(folder)
    observer = Observer(run, [raw_name(s) for s in subplans], store)
    observer.collect(complete=True)
    yield subplans, memory.events, store, observer
    store.close()


def test_the_structure_of_a_kitchen_run_has_the_steps_and_what_they_call(kitchen_run):
    subplans, _, _, _ = kitchen_run
    assert subplans[:2] == [SubPlan("set_cup", TAG), SubPlan("set_fork", TAG)]
    assert {SubPlan("entity_at_place", GOAL), SubPlan("go2pose", ROUTINE), SubPlan("pick_up", ROUTINE),
            SubPlan("grip", ROUTINE), SubPlan("put_down", ROUTINE), SubPlan("drop", ROUTINE)} <= set(subplans[2:])


def test_observed_with_the_generated_specs_every_executed_subplan_is_one_episode_with_its_duration(kitchen_run):
    subplans, events, store, observer = kitchen_run
    begins = {e[2]: e for e in events if e[0] == "task_begin"}
    ends = {e[2]: e for e in events if e[0] == "task_end"}
    for subplan in subplans:
        tasks = [task for task, e in begins.items() if e[5] == subplan.name and e[4] == subplan.kind]
        rows = {e.key[1]: e for e in store[abstract_name(subplan)].retrieve()}
        assert sorted(rows) == sorted(tasks) and tasks, subplan
        for task in tasks:
            duration = ends[task][1] - begins[task][1]
            assert rows[task].end["duration"] == pytest.approx(duration)
            assert rows[task].end["duration_sq"] == pytest.approx(duration * duration)
        assert observer.counts[raw_name(subplan)].kept == len(tasks)
    assert len(store[abstract_name("go2pose")].retrieve()) >= 4  # to and from each piece


def test_asking_for_the_specs_of_an_unknown_plan_names_the_plans_there_are():
    with pytest.raises(ValueError, match="no plan 'dinner'; the plans are prepare_pasta, lay_the_table"):
        experience_specs(["dinner"])
