"""Table 1, interleaving: subtask durations from generated experiences turn the pasta plan and
the table-setting plan, run one after the other, into one interleaved plan (paper, section 7).

    python -m roll_sim.interleaving --out out/interleaving [--seed N] [--runs N]
    python -m roll_sim.interleaving --print-specs [--seed N] [--plans prepare_pasta lay_the_table]

1. Specs from the plans' structure. Both plans run once in the kitchen, their structure is read
   from the run's task tree (roll_exec.plan_structure: each plan's tagged blocks and the
   routines and goals they call), and for every sub-plan three spec terms are written: a raw
   experience of its duration, its abstraction (the duration and its square, stored in SQLite)
   and a learning problem of the prediction-model class, ``model(SubPlan, duration)``, with the
   ``mean`` learning system. The text is an ordinary spec file: printed, saved, loaded.
2. Learning. The sequential runs (pasta, then table setting) and runs of the table setting
   alone, one of each a seed, are observed with those specs; each problem learns the mean
   duration and the mean square, and its output conversion gives the mean and the spread.
3. The transformation. The pasta plan declares its idle steps (waiting for the water to boil,
   for the pasta to cook; roll_sim.plans.Step). From the predicted durations, table-setting
   steps are put into an idle window where the step, and the way back to where the window
   opened, are predicted to fit (mean plus a spread, against the window's mean less a spread),
   and only as many arms as the window leaves free; the rest run after the pasta. The
   interleaved plan is a plan like any other: after a window's steps it waits on the stove's
   event, so a step that overruns delays the pasta's next step but never starts it early.
4. The figures, on evaluation seeds none of the learning runs used: sequential, interleaved,
   the pasta plan alone, the table setting alone, and interleaved from a baseline schedule,
   each the mean over those seeds with its 95 % interval; a timeline of both plans' steps,
   sequential against interleaved, in ``timeline.png``. The baseline is given each subtask's
   mean measured duration, the same scheduler and no spread: it differs from the learned
   durations only in not knowing how much a duration varies, so it packs windows fuller and
   may win or lose by it.

The pasta plan alone is the pasta part of the sequential run: it runs first, from the same
start in the same world, and a run is determined by its seed, so it is the run of the pasta
plan alone to the event.
"""

from __future__ import annotations

import argparse
import logging
import re
import shutil
import signal
import sys
import time
from collections.abc import Callable, Coroutine, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from roll_exec import EventLog, Executor, current_executor, pursue, tag
from roll_exec.plan_structure import GOAL, ROUTINE, TAG, PlanStructure, SubPlan, all_subplans, record_structure
from roll_exec.prolog import PrologEventStore, PrologUnavailable, query_once
from roll_exec.specs import SpecError, load_spec
from roll_learn import RollError
from roll_learn.acquisition import ExperienceStore, Observer, acquire_experiences
from roll_learn.errors import NotEnoughExperiences, UninformativeExperiences
from roll_learn.problems import LearningResult, learn, register

from .arms import ARMS
from .plans import PastaPlan, Step, Stove, TableSetting, navigate, run_step, run_steps
from .robot import Robot
from .spread import interval
from .world import KitchenWorld

log = logging.getLogger(__name__)

PASTA, TABLE = "prepare_pasta", "lay_the_table"
PLANS = (PASTA, TABLE)
INTERLEAVED = "pasta_and_table"
RETURN_STEP = "return_to_pasta"
NAVIGATION = "go2pose"
"""The routine whose predicted duration is kept free, in a window, for the way back."""

KIND = "duration"
DATABASE = "subtasks.sqlite"
SPEC_FILE = "subtasks.pl"
OBSERVE_EVERY = 5.0
"""Simulated seconds between two collections of the live observer: durations need no haste."""
MARGIN = 1.0
"""Spreads added to a step's predicted duration, and taken off a window's, for a fit."""


# -- specs from the plans' structure --------------------------------------------------------

ANCHORS = {TAG: "tagged", ROUTINE: "routine_execution", GOAL: "goal_achievement"}
_PLAIN_ATOM = re.compile(r"[a-z][a-zA-Z0-9_]*")


def atom(name: str) -> str:
    """A name as a Prolog atom: as it is when it may stand bare, else quoted."""
    if _PLAIN_ATOM.fullmatch(name):
        return name
    return "'" + name.replace("\\", "\\\\").replace("'", "\\'") + "'"


def raw_name(subplan: SubPlan | str) -> str:
    return f"{subplan if isinstance(subplan, str) else subplan.name}_duration_exp"


def abstract_name(subplan: SubPlan | str) -> str:
    return f"{subplan if isinstance(subplan, str) else subplan.name}_duration_abstract_exp"


def problem_id(subplan: SubPlan | str) -> str:
    return f"{subplan if isinstance(subplan, str) else subplan.name}_{KIND}_model"


def subplan_specs(subplan: SubPlan, database: str = DATABASE) -> str:
    """The three spec terms of one sub-plan's duration: raw experience, abstraction, learning problem."""
    name, raw, abstract = atom(subplan.name), atom(raw_name(subplan)), atom(abstract_name(subplan))
    anchor = f"{ANCHORS[subplan.kind]}({name})"
    return f"""\
% {subplan.name}: a {'tagged block' if subplan.kind == TAG else subplan.kind}
raw_experience({raw},
    anonymous_automaton(
        [ rpl({anchor}),
          begin([ t = time, robot_pose = fluent(robot_pose) ]),
          end([ t = time, outcome = status ]) ]),
    [ experience_handling([ event(abort) -> discard ]) ]).

abstract_experience({abstract},
    parent_experience({raw}),
    with_binding([ duration = var(t, end) - var(t, begin) ],
        anonymous_automaton(
            [ begin([ start_x = x(var(robot_pose, begin)), start_y = y(var(robot_pose, begin)) ]),
              end([ duration = duration, duration_sq = duration * duration ]) ])),
    [ experience_class(database_experience, [database({atom(database)})]) ]).

learning_problem(function(model({name}, {KIND})),
    use_experience(parent_experience({abstract}),
        anonymous_automaton(
            [ begin([ start_x = var(start_x, begin), start_y = var(start_y, begin) ]),
              end([ duration = var(duration, end), duration_sq = var(duration_sq, end) ]) ]),
        [ experience_class(memory_experience, []) ]),
    learning_system(mean, []),
    input_conversion(generate(in_experience({raw}))),
    output_conversion([ mean_s = duration, spread_s = sqrt(max(0, duration_sq - duration * duration)) ])).
"""


def generated_specs(subplans: Sequence[SubPlan], plans: Sequence[str] = PLANS, database: str = DATABASE) -> str:
    """A spec file's text: for every sub-plan its duration's raw experience, abstraction and
    learning problem (mean duration and spread, by the mean learning system)."""
    header = (f"% The durations of the sub-plans of {', '.join(plans)}, made from the plans' structure\n"
              f"% (their tagged blocks and the routines and goals these call). Each sub-plan has a raw\n"
              f"% experience of its duration, its abstraction and a learning problem: the mean\n"
              f"% duration and its spread, model(SubPlan, {KIND}).\n\n")
    return header + "\n".join(subplan_specs(subplan, database) for subplan in subplans)


_loaded_specs: dict[str, str] = {}  # experience name -> the spec file it was loaded from


def load_generated_specs(path: Path, subplans: Sequence[SubPlan]) -> list[str]:
    """Loads a generated spec file; a file generated before for the same sub-plans, from
    another path, is unloaded first (a name may be defined in one file only)."""
    earlier = {_loaded_specs[raw_name(s)] for s in subplans if raw_name(s) in _loaded_specs}
    for file in earlier - {str(path.resolve())}:
        query_once("roll_spec:unload_spec_file(F)", {"F": file})
    names = load_spec(path)
    _loaded_specs.update({raw_name(s): str(path.resolve()) for s in subplans})
    return names


# -- sessions and plans ---------------------------------------------------------------------

@dataclass
class Session:
    """A fresh kitchen of a seed, its executor logging to the Prolog store, the robot in it."""

    run: str
    seed: int
    world: KitchenWorld
    executor: Executor
    robot: Robot

    def close(self) -> None:
        try:
            self.executor.events.close()
        finally:
            self.world.close()


def open_session(run: str, seed: int) -> Session:
    world = KitchenWorld(seed=seed)
    executor = Executor(tick=world.time_step, step=world.step, events=EventLog([PrologEventStore(run)]))
    return Session(run, seed, world, executor, Robot(world, executor))


@dataclass
class Times:
    """Simulated seconds of a run: the whole of it and, in a sequential run, the pasta part."""

    total_s: float = 0.0
    pasta_s: float | None = None


async def sequential(robot: Robot, seed: int, times: Times) -> None:
    """The pasta plan, then the table setting: the two plans one after the other."""
    stove = Stove.of_day(current_executor(), seed)
    await run_steps(PASTA, PastaPlan(robot, seed, stove).steps())
    times.pasta_s = current_executor().now
    await run_steps(TABLE, TableSetting(robot, seed).steps())


async def table_alone(robot: Robot, seed: int, times: Times) -> None:
    await run_steps(TABLE, TableSetting(robot, seed).steps())


def experience_specs(plans: Sequence[str] = PLANS, seed: int = 7) -> str:
    """The generated specs of the plans (names of :data:`PLANS`), for printing: the plans run
    once, one after the other, in the kitchen of ``seed``, and their structure is read from
    the run."""
    unknown = [plan for plan in plans if plan not in PLANS]
    if unknown:
        raise ValueError(f"no plan {unknown[0]!r}; the plans are {', '.join(PLANS)}")
    world = KitchenWorld(seed=seed)
    executor = Executor(tick=world.time_step, step=world.step)
    robot = Robot(world, executor)

    async def both() -> None:
        if PASTA in plans:
            await run_steps(PASTA, PastaPlan(robot, seed, Stove.of_day(current_executor(), seed)).steps())
        if TABLE in plans:
            await run_steps(TABLE, TableSetting(robot, seed).steps())

    try:
        structures = record_structure(executor, both(), list(plans))
    finally:
        world.close()
    return generated_specs(all_subplans(structures), plans)


# -- predicted durations and the schedule -----------------------------------------------------

@dataclass(frozen=True)
class Prediction:
    """A subtask's predicted duration: its mean and its spread (a standard deviation), seconds."""

    mean_s: float
    spread_s: float = 0.0

    def long(self, margin: float = MARGIN) -> float:
        """As long as it is likely to take: the mean plus ``margin`` spreads."""
        return self.mean_s + margin * self.spread_s

    def short(self, margin: float = MARGIN) -> float:
        """As short as it is likely to be: the mean less ``margin`` spreads."""
        return max(0.0, self.mean_s - margin * self.spread_s)


Durations = Mapping[str, Prediction]


def mean_durations(measured: Mapping[str, Sequence[float]]) -> dict[str, Prediction]:
    """The baseline: each subtask a constant, the mean of its measured durations, with no
    spread (a subtask never measured gets none, and fits no window)."""
    return {name: Prediction(sum(values) / len(values)) for name, values in measured.items() if values}


def split_seeds(seed: int, learning: int, evaluation: int) -> tuple[list[int], list[int]]:
    """The seeds durations are learned from, and after them those the plans are compared on:
    no seed is in both, so every figure is out of sample."""
    return [seed + k for k in range(learning)], [seed + learning + k for k in range(evaluation)]


def predicted_durations(executor: Executor, names: Sequence[str]) -> dict[str, Prediction]:
    """The durations the models registered in ``executor`` predict now, for each subtask that has one."""
    durations = {}
    for name in names:
        model = executor.models.get(name, KIND)
        if model is not None:
            predicted = model()
            durations[name] = Prediction(float(predicted["mean_s"]), float(predicted["spread_s"]))
    return durations


@dataclass(frozen=True)
class Window:
    """An idle step of the pasta plan and the table-setting steps scheduled while it waits."""

    idle_step: str
    predicted_s: float  # the window as short as it is likely to be
    return_s: float  # kept free for the way back
    steps: tuple[str, ...]
    predicted_steps_s: tuple[float, ...]


@dataclass(frozen=True)
class Schedule:
    """Which table-setting steps run in which idle window of the pasta plan, and which after it."""

    windows: tuple[Window, ...]
    after: tuple[str, ...]

    def window(self, idle_step: str) -> Window | None:
        return next((w for w in self.windows if w.idle_step == idle_step), None)

    def in_windows(self) -> list[str]:
        return [name for window in self.windows for name in window.steps]


def make_schedule(pasta: Sequence[Step], table: Sequence[Step], durations: Durations,
                  margin: float = MARGIN, navigation: str = NAVIGATION) -> Schedule:
    """Puts table-setting steps, in their order, into the pasta plan's idle windows where they
    are predicted to fit.

    A window is as long as its idle step is likely to be at the shortest (the mean less
    ``margin`` spreads); a step as long as it is likely to be at the longest (the mean plus
    ``margin`` spreads). A window that gets a step also keeps free the predicted duration of
    a navigation, for the way back to where the pasta plan left the robot, so the pasta's next
    step starts where it would have. A step fits when it and the way back fit in what is left
    of the window and it needs no more arms than the window leaves free (an idle step's
    ``arms`` are those it keeps busy). A step without a prediction fits nowhere. Each window is
    filled first-fit from the steps still to run; the rest run after the pasta plan."""
    waiting = list(table)
    windows = []
    back = durations.get(navigation)
    for idle in (step for step in pasta if step.idle):
        window = durations.get(idle.name)
        if window is None or back is None:
            continue
        room = window.short(margin) - back.long(margin)
        chosen: list[Step] = []
        for step in list(waiting):
            predicted = durations.get(step.name)
            if predicted is None or step.arms > len(ARMS) - idle.arms:
                continue
            if predicted.long(margin) <= room:
                chosen.append(step)
                waiting.remove(step)
                room -= predicted.long(margin)
        if chosen:
            windows.append(Window(idle.name, window.short(margin), back.long(margin), tuple(s.name for s in chosen),
                                  tuple(durations[s.name].long(margin) for s in chosen)))
    return Schedule(tuple(windows), tuple(step.name for step in waiting))


def interleaved_plan(schedule: Schedule, pasta: Sequence[Step], table: Sequence[Step],
                     way_back: Callable[[], Step], name: str = INTERLEAVED) -> Coroutine[Any, Any, None]:
    """The two plans as one: the pasta plan's steps in order; at an idle step with a window,
    first the window's table-setting steps, then the way back (``way_back()`` is called as the
    window opens, so it knows where the robot was), then the idle step itself, which waits on
    its event: if the water boiled or the pasta cooked meanwhile it ends at once, and if a step
    overran, the pasta's next step waits for it and for the event, never for a guess. The table
    steps no window took run after the pasta."""
    by_name = {step.name: step for step in table}

    async def plan() -> None:
        with tag(name):
            for step in pasta:
                if not step.when():
                    continue
                window = schedule.window(step.name) if step.idle else None
                if window is not None:
                    back = way_back()
                    for table_step in window.steps:
                        await run_step(by_name[table_step])
                    await run_step(back)
                await run_step(step)
            for table_step in schedule.after:
                await run_step(by_name[table_step])

    return plan()


def way_back_for(robot: Robot) -> Callable[[], Step]:
    """The step back to where the robot stands now: the pose is taken as the window opens."""

    def make() -> Step:
        pose = robot.pose.value
        return Step(RETURN_STEP, lambda: navigate(robot, pose), arms=0)

    return make


# -- the row ----------------------------------------------------------------------------------

@dataclass
class Subtask:
    name: str
    kind: str
    prediction: Prediction | None = None
    measured_s: list[float] = field(default_factory=list)  # its durations in the learning runs
    experiences: int = 0
    validation_mae: float | None = None
    learned: bool = False
    note: str = ""

    def summary(self) -> dict[str, Any]:
        return {"name": self.name, "kind": self.kind,
                "mean_s": None if self.prediction is None else round(self.prediction.mean_s, 3),
                "spread_s": None if self.prediction is None else round(self.prediction.spread_s, 3),
                "experiences": self.experiences, "learned": self.learned, "validation_mae": self.validation_mae,
                "note": self.note}


@dataclass
class Row:
    """What the row measured, run by run."""

    folder: Path
    seeds: list[int]  # those the durations are learned from
    evaluation_seeds: list[int]  # those the plans are compared on, none of the above
    store: ExperienceStore
    subplans: list[SubPlan] = field(default_factory=list)
    structures: dict[str, PlanStructure] = field(default_factory=dict)
    idle_steps: list[str] = field(default_factory=list)
    sequential: list[Times] = field(default_factory=list)
    table_alone: list[Times] = field(default_factory=list)
    interleaved: list[Times] = field(default_factory=list)
    baseline: list[Times] = field(default_factory=list)
    evaluated_sequential: list[Times] = field(default_factory=list)
    evaluated_table_alone: list[Times] = field(default_factory=list)
    schedules: dict[str, list[Schedule]] = field(default_factory=dict)
    runs: dict[str, list[str]] = field(default_factory=dict)
    episodes: dict[str, dict[str, int]] = field(default_factory=dict)

    @property
    def experiences(self) -> list[str]:
        return [raw_name(s) for s in self.subplans]


def observed_run(row: Row, kind: str, seed: int,
                 plan: Callable[[Session, Times], Coroutine[Any, Any, None]]) -> Times:
    """A run of a plan in a fresh kitchen, observed live with the generated specs."""
    session = open_session(f"interleaving-seed{seed}-{kind}", seed)
    observer = Observer(session.run, row.experiences, row.store)
    times = Times()
    try:
        session.executor.run(pursue(acquire_experiences(observer, period=OBSERVE_EVERY), plan(session, times)), name=kind)
        times.total_s = session.executor.now
    finally:
        session.close()
    row.runs.setdefault(kind, []).append(session.run)
    row.episodes[session.run] = {name: counts.kept for name, counts in observer.counts.items()}
    return times


def first_run(row: Row, seed: int) -> Times:
    """The first sequential run: recorded, its structure read from it, the specs generated from
    that and loaded, and then the run observed with them from the events the store holds."""
    session = open_session(f"interleaving-seed{seed}-sequential", seed)
    times = Times()
    try:
        structures = record_structure(session.executor, sequential(session.robot, seed, times), PLANS,
                                      name="sequential")
        times.total_s = session.executor.now
    finally:
        session.close()
    row.subplans = all_subplans(structures)
    row.structures = {structure.plan: structure for structure in structures}
    path = row.folder / SPEC_FILE
    path.write_text(generated_specs(row.subplans))
    load_generated_specs(path, row.subplans)
    observer = Observer(session.run, row.experiences, row.store)
    observer.collect(complete=True)
    row.runs.setdefault("sequential", []).append(session.run)
    row.episodes[session.run] = {name: counts.kept for name, counts in observer.counts.items()}
    return times


def learn_durations(row: Row) -> tuple[dict[str, Subtask], Executor]:
    """Each sub-plan's duration problem learned from everything observed; the models registered
    in an executor of their own. A sub-plan whose every run took the same time (the pasta
    cooking, 80 s by the stove's clock) has nothing for a learning system to learn: it refuses
    constant targets, so its prediction is the mean of its measured durations, which all equal
    it, with no spread; its note says so."""
    executor = Executor()
    subtasks = {}
    for subplan in row.subplans:
        subtask = Subtask(subplan.name, subplan.kind)
        durations = [e.end["duration"] for e in row.store[abstract_name(subplan)].retrieve()]
        subtask.experiences = len(durations)
        subtask.measured_s = durations
        try:
            result: LearningResult = learn(problem_id(subplan), row.store, executor, min_examples=3)
        except UninformativeExperiences:
            subtask.prediction = Prediction(sum(durations) / len(durations), 0.0)
            subtask.note = ("every run took the same time, a constant no learning system takes: "
                            "its prediction is the mean measured duration")
        except NotEnoughExperiences as error:
            subtask.note = str(error)
        else:
            # the mean system predicts the same whatever the inputs: those of any experience do
            answer = result.function.outputs(result.training.X[0])
            subtask.prediction = Prediction(float(answer["mean_s"]), float(answer["spread_s"]))
            subtask.learned = True
            subtask.validation_mae = round(result.validation_error, 3)
        subtasks[subplan.name] = subtask
    return subtasks, executor


def register_durations(learned: Executor, executor: Executor, subtasks: Mapping[str, Subtask]) -> None:
    """The learned duration models put in another executor, where the plan asks them."""
    for name in subtasks:
        function = learned.models.get(name, KIND)
        if function is not None:
            register(function.problem, function.model, executor, function.record, function.path)


def durations_now(executor: Executor, subtasks: Mapping[str, Subtask]) -> dict[str, Prediction]:
    """The models' predictions, and the fixed ones of sub-plans that always took the same time."""
    durations = {name: s.prediction for name, s in subtasks.items() if s.prediction is not None and not s.learned}
    durations.update(predicted_durations(executor, [name for name, s in subtasks.items() if s.learned]))
    return durations


def interleaved_run(row: Row, kind: str, seed: int, learned: Executor | None,
                    subtasks: Mapping[str, Subtask]) -> Times:
    """The interleaved plan of a seed, scheduled from the learned durations (``learned``) or,
    without them, from the baseline's mean measured durations."""

    async def plan(session: Session, times: Times) -> None:
        executor, robot = session.executor, session.robot
        pasta = PastaPlan(robot, seed, Stove.of_day(executor, seed)).steps()
        table = TableSetting(robot, seed).steps()
        if learned is not None:
            register_durations(learned, executor, subtasks)
            durations = durations_now(executor, subtasks)
        else:
            durations = mean_durations({name: s.measured_s for name, s in subtasks.items()})
        schedule = make_schedule(pasta, table, durations)
        row.idle_steps = [step.name for step in pasta if step.idle]
        row.schedules.setdefault(kind, []).append(schedule)
        await interleaved_plan(schedule, pasta, table, way_back_for(robot))

    return observed_run(row, kind, seed, plan)


def mean(values: Sequence[float]) -> float:
    return round(sum(values) / len(values), 2)


def total(times: Sequence[Times]) -> list[float]:
    return [t.total_s for t in times]


def interleaving_row(folder: Path, seed: int, runs: int = 3, evaluation_runs: int = 5) -> dict[str, Any]:
    """The row: specs from the plans' structure, the durations learned from sequential runs and
    runs of the table setting alone over ``runs`` seeds from ``seed``; then, on the
    ``evaluation_runs`` seeds after those, the plans run sequentially, the table setting alone,
    and the interleaved plan from the learned durations and from the baseline's means. Writes
    the specs, the experiences (SQLite), the models and ``timeline.png`` into ``folder``
    (emptied first); returns the figures, means over the evaluation seeds with their 95 %
    intervals."""
    if runs < 3:
        raise ValueError(f"the row learns from at least 3 seeds, not {runs}")
    if evaluation_runs < 2:
        raise ValueError(f"the row compares the plans on at least 2 seeds, not {evaluation_runs}")
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    start = time.perf_counter()
    learning, evaluation = split_seeds(seed, runs, evaluation_runs)
    row = Row(folder, learning, evaluation, ExperienceStore(folder))
    try:
        row.sequential.append(first_run(row, row.seeds[0]))
        for s in row.seeds[1:]:
            row.sequential.append(observed_run(row, "sequential", s, lambda se, t: sequential(se.robot, se.seed, t)))
        for s in row.seeds:
            row.table_alone.append(observed_run(row, "table_alone", s, lambda se, t: table_alone(se.robot, se.seed, t)))
        subtasks, learned = learn_durations(row)
        for s in row.evaluation_seeds:
            row.evaluated_sequential.append(observed_run(row, "sequential_evaluation", s,
                                                         lambda se, t: sequential(se.robot, se.seed, t)))
            row.evaluated_table_alone.append(observed_run(row, "table_alone_evaluation", s,
                                                          lambda se, t: table_alone(se.robot, se.seed, t)))
            row.interleaved.append(interleaved_run(row, "interleaved", s, learned, subtasks))
            row.baseline.append(interleaved_run(row, "interleaved_baseline", s, None, subtasks))
        timeline = draw_timeline(row, folder / "timeline.png")
        return figures(row, subtasks, timeline, time.perf_counter() - start)
    finally:
        row.store.close()


def figures(row: Row, subtasks: Mapping[str, Subtask], timeline: Path, wall_s: float) -> dict[str, Any]:
    """Every figure of the evaluation seeds: the mean, and its 95 % interval under "spread"."""
    per_run = {"sequential": total(row.evaluated_sequential),
               "pasta_alone": [t.pasta_s for t in row.evaluated_sequential if t.pasta_s is not None],
               "table_setting_alone": total(row.evaluated_table_alone),
               "interleaved": total(row.interleaved),
               "interleaved_baseline": total(row.baseline)}
    ratios = {"interleaved_over_sequential": [i / q for i, q in zip(per_run["interleaved"], per_run["sequential"], strict=True)],
              "baseline_over_sequential": [b / q for b, q in zip(per_run["interleaved_baseline"], per_run["sequential"], strict=True)],
              "interleaved_minus_baseline_s": [i - b for i, b in zip(per_run["interleaved"], per_run["interleaved_baseline"], strict=True)],
              "interleaved_over_pasta_alone": [i / p - 1.0 for i, p in zip(per_run["interleaved"], per_run["pasta_alone"], strict=True)],
              "table_setting_share_of_sequential": [t / q for t, q in zip(per_run["table_setting_alone"], per_run["sequential"], strict=True)]}
    spread = {f"{name}_s": interval(values) for name, values in per_run.items()} | {
        name: interval(values) for name, values in ratios.items()}
    first = row.schedules["interleaved"][0]
    baseline = row.schedules["interleaved_baseline"][0]
    return {
        **{name: figure["mean"] for name, figure in spread.items()},
        "spread": spread,
        "subtasks": [s.summary() for s in subtasks.values()],
        "runs": len(row.seeds),
        "learning_seeds": row.seeds,
        "evaluation_seeds": row.evaluation_seeds,
        "per_run_s": per_run,
        "schedule": [{"window": w.idle_step, "window_s": round(w.predicted_s, 2), "return_s": round(w.return_s, 2),
                      "steps": list(w.steps)} for w in first.windows],
        "after_pasta": list(first.after),
        "baseline_schedule": [list(w.steps) for w in baseline.windows],
        "baseline_after_pasta": list(baseline.after),
        "episodes_interleaved": {run: row.episodes[run] for run in row.runs["interleaved"]},
        "specs": str(row.folder / SPEC_FILE),
        "timeline": str(timeline),
        "wall_s": round(wall_s, 1),
    }


# -- the timeline -------------------------------------------------------------------------------

def step_spans(row: Row, run: str) -> list[tuple[str, float, float]]:
    """(step, begin, end) of every tagged block of a run, as the generated specs observed them."""
    spans = []
    for subplan in row.subplans:
        if subplan.kind != TAG:
            continue
        for experience in row.store[abstract_name(subplan)].retrieve():
            if experience.key[0] == run:
                spans.append((subplan.name, experience.begin_time, experience.end_time))
    return sorted(spans, key=lambda span: span[1])


def idle_windows(spans: list[tuple[str, float, float]], pasta_steps: set[str],
                 idle: set[str]) -> list[tuple[str, float, float]]:
    """The spans with each idle step drawn over its whole window: from the end of the pasta
    step before it (when the stove's process started) to its event."""
    drawn, last_pasta_end = [], 0.0
    for name, begin, end in spans:
        if name in idle:
            begin = last_pasta_end
        if name in pasta_steps:
            last_pasta_end = end
        drawn.append((name, begin, end))
    return drawn


def draw_timeline(row: Row, path: Path) -> Path:
    """Both plans' steps on a timeline: the first evaluation seed's sequential run above its interleaved
    run; the pasta plan's steps on one line, the table setting's on another, the pasta plan's
    waits hatched over the whole window the robot is free in."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pasta_steps = {block.name for block in row.structures[PASTA].blocks}
    idle = set(row.idle_steps)
    runs = [("sequential", row.runs["sequential_evaluation"][0]), ("interleaved", row.runs["interleaved"][0])]
    figure, axes = plt.subplots(len(runs), 1, figsize=(11, 4.2), sharex=True)
    for axis, (title, run) in zip(axes, runs, strict=True):
        spans = idle_windows(step_spans(row, run), pasta_steps, idle)
        for name, begin, finish in spans:
            line = 1 if name in pasta_steps else 0
            waiting = name in idle
            axis.barh(line, finish - begin, left=begin, height=0.6, edgecolor="black", linewidth=0.5,
                      color="#f2d279" if line else "#8fb8de", hatch="//" if waiting else None,
                      alpha=0.45 if waiting else 1.0)
            label = _wrapped(name.replace("_", " "))
            if finish - begin >= 1.05 * max(len(part) for part in label.split("\n")):
                axis.text(begin + 0.5 * (finish - begin), line, label, ha="center", va="center", fontsize=6)
        end = max(e for _, _, e in spans)
        pasta_end = max(e for n, _, e in spans if n in pasta_steps)
        axis.set_yticks([0, 1], ["table setting", "pasta"])
        axis.set_title(f"{title}: {end:.0f} s in all, the pasta done at {pasta_end:.0f} s", fontsize=9, loc="left")
    axes[-1].set_xlabel("simulated time (s); hatched: the pasta plan waits for the stove, the robot is free")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def _wrapped(label: str, width: int = 10) -> str:
    lines: list[str] = []
    for word in label.split():
        if lines and len(lines[-1]) + 1 + len(word) <= width:
            lines[-1] += " " + word
        else:
            lines.append(word)
    return "\n".join(lines)


# -- command line -----------------------------------------------------------------------------

def _stop_on_sigterm(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="roll-interleaving", description=__doc__.splitlines()[0])
    parser.add_argument("--print-specs", action="store_true",
                        help="print the specs made from the plans' structure and stop")
    parser.add_argument("--plans", nargs="+", choices=PLANS, default=list(PLANS))
    parser.add_argument("--out", type=Path, default=Path("out/interleaving"))
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--evaluation-runs", type=int, default=5, help="seeds, after the learning ones, the plans are compared on")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    signal.signal(signal.SIGTERM, _stop_on_sigterm)
    try:
        if args.print_specs:
            print(experience_specs(args.plans, args.seed), end="")
            return 0
        results = interleaving_row(args.out, args.seed, args.runs, args.evaluation_runs)
    except (SpecError, RollError, PrologUnavailable, ValueError) as error:
        print(f"roll: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("roll: interrupted", file=sys.stderr)
        return 130
    for key, value in results.items():
        if key != "subtasks":
            print(f"{key:36} {value}")
    print(f"{'subtask':22} {'kind':8} {'mean s':>8} {'spread s':>9} {'n':>3}")
    for s in results["subtasks"]:
        mean_s = "-" if s["mean_s"] is None else f"{s['mean_s']:.2f}"
        spread_s = "-" if s["spread_s"] is None else f"{s['spread_s']:.2f}"
        print(f"{s['name']:22} {s['kind']:8} {mean_s:>8} {spread_s:>9} {s['experiences']:>3}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
