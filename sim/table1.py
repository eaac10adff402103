"""Table 1: the navigation time model's figures, measured in the simulated kitchen.

    python -m roll_sim.table1 [--rows navigation_timeout meta_learning continual arm_choice interleaving
                               learned_navigation]
                              [--out out/table1] [--seed N] [--arm-learning-rounds N] [--arm-tasks N]

Each row is a function of its own and can run alone; rows that need the same navigation
experiences (navigation_timeout and meta_learning) share one collection when they run
together. Every row starts from clean state: its working folder under --out is emptied
first. From Python, `table1(rows, out, seed, Sizes(...))` does the same. The figures go to
`summary.json` under --out (rows run alone replace their own key and keep the others'), and
a readable table to stdout.

The navigation experiences are collected as the demo (roll_sim.demo) collects them: rounds
of setting and clearing the table learned from, then, in a fresh world, rounds the model is
tested on. The test rounds run under the fixed timeout, so every healthy navigation ends;
a timeout's false alarm is a healthy navigation that took longer than the limit the timeout
sets, which `with_timeout` would have aborted.

The arm_choice row learns the pick-and-place time by arm (specs/arm_time.pl, a neural
network) from rounds with either arm drawn at random, and chooses the arm of the least
predicted time with a decision_function; the same seeded tasks then run with that choice,
always the left arm, always the right and the side heuristic of roll_sim.plans
(roll_sim.arm_tasks), and the row sums each way's simulated seconds.

The interleaving row (roll_sim.interleaving) generates duration experiences from the pasta
plan's and the table setting's structure, learns each subtask's mean duration, schedules table
steps into the pasta plan's idle windows and runs the interleaved plan, against both plans run
one after the other and a schedule made from a constant guess. The learned_navigation row
(roll_sim.learned_navigation) learns a waypoint follower and Bezier curve parameters and drives
the same goals with them and with the hand-written go2pose.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import random
import shutil
import signal
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.metrics import mean_absolute_error

from roll_exec import PlanFailure, TimeoutFailure
from roll_exec.prolog import PrologUnavailable
from roll_exec.specs import SpecError, bundled_spec, load_spec
from roll_learn import ArffExperience, RollError, fit_learner, learn_continually, structure_of
from roll_learn.acquisition import ExperienceStore, Observer
from roll_learn.continual import LearningOptions
from roll_learn.evaluation import compare_to_mean
from roll_learn.problem_classes import use_decision_rule
from roll_learn.problems import LearningResult, TrainingSet, learn, register, training_set

from .arm_tasks import ArmChooser, TaskTimes, always, carry_tableware, exploring, heuristic_arm, learned_arm
from .interleaving import interleaving_row
from .learned_navigation import learned_navigation_row
from .demo import ABSTRACT_EXPERIENCE, PROBLEM, fault_trial, open_session, table_setting
from .plans import (FIXED_TIMEOUT, PICK_PLACES, TABLEWARE, TIMEOUT_FACTOR, TIMEOUT_MARGIN, navigate,
                    put_down_here_or_near, put_down_pose, set_the_table)
from .robot import ARMS, Robot

ROWS = ("navigation_timeout", "meta_learning", "continual", "arm_choice", "interleaving", "learned_navigation")
META_SYSTEMS = ("regression_tree", "model_tree", "neural_network", "mean")


@dataclass(frozen=True)
class Sizes:
    """How much each row runs. A round sets or clears the table: ten navigations."""

    learning_rounds: int = 10
    test_rounds: int = 5  # 50 healthy navigations: false alarms are counted over at least 30
    continual_rounds: int = 16  # rounds a timeout aborts end early: fewer than 160 navigations
    relearn_every: int = 12
    arm_learning_rounds: int = 12  # 60 pick-and-places with either arm at random to learn from
    arm_tasks: int = 20  # pick-and-places each arm choice is measured on, in whole rounds of five
    interleaving_runs: int = 3  # seeds the subtask durations are learned from and the plans compared on
    navigation_goals: int = 50  # goals the learned routine and go2pose each drive to


@dataclass
class Navigations:
    """The navigation experiences of one collection, as the time model's rows."""

    folder: Path
    store: ExperienceStore
    learned: LearningResult
    train: TrainingSet  # every experience of the learning rounds
    test: TrainingSet  # those of the test rounds, collected afterwards in a fresh world
    seed: int

    def close(self) -> None:
        self.store.close()


def fresh_folder(folder: Path) -> Path:
    """An empty folder: a row starts from clean state, with no experience of an earlier run."""
    shutil.rmtree(folder, ignore_errors=True)
    folder.mkdir(parents=True)
    return folder


def load_navigation_spec() -> None:
    load_spec(bundled_spec("navigation_time"))


def of_run(store: ExperienceStore, run: str) -> list[Any]:
    """The abstract navigation experiences one run stored."""
    return [e for e in store[ABSTRACT_EXPERIENCE].retrieve() if e.key[0] == run]


def collect_navigations(folder: Path, seed: int, sizes: Sizes) -> Navigations:
    """Learning rounds, the time model learned from them, then test rounds in a fresh world
    with no model registered, so that they run under the fixed timeout."""
    load_navigation_spec()
    store = ExperienceStore(fresh_folder(folder))
    learn_run, test_run = f"table1-seed{seed}-learn", f"table1-seed{seed}-test"
    session = open_session(learn_run, seed, store)
    try:
        table_setting(session, seed, sizes.learning_rounds)
        learned = learn(PROBLEM, store, session.executor)
    finally:
        session.close()
    session = open_session(test_run, seed + 1, store)
    try:
        table_setting(session, seed + 1, sizes.test_rounds)
    finally:
        session.close()
    return Navigations(folder, store, learned, training_set(learned.problem, of_run(store, learn_run)),
                       training_set(learned.problem, of_run(store, test_run)), seed)


# -- rows -----------------------------------------------------------------------------------

def navigation_timeout(data: Navigations) -> dict[str, Any]:
    """The learned timeout against the fixed one: model error, detection of a jammed wheel,
    and false alarms over the healthy test navigations."""
    learned = data.learned
    scores = compare_to_mean(learned.model, learned.training.X, learned.training.y,
                             data.test.X, data.test.y)
    # the limit plans.navigation_timeout sets from the model's prediction
    limits = TIMEOUT_FACTOR * learned.model.predict(data.test.X) + TIMEOUT_MARGIN
    run = f"table1-seed{data.seed}-fault"
    with_learned = fault_trial(f"{run}-learned", data.seed, data.store, learned, None)
    with_fixed = fault_trial(f"{run}-fixed", data.seed, data.store, learned, FIXED_TIMEOUT)
    return {
        "learned_mae": scores["model_mae"],
        "mean_mae": scores["mean_mae"],
        "learned_detect_s": with_learned.seconds if with_learned.aborted else None,
        "fixed_detect_s": with_fixed.seconds if with_fixed.aborted else None,
        "false_alarms_learned": int(np.sum(data.test.y > limits)),
        "false_alarms_fixed": int(np.sum(data.test.y > FIXED_TIMEOUT)),
        "healthy_navigations": len(data.test),
        "n_train": scores["n_train"],
        "fixed_timeout_s": FIXED_TIMEOUT,
    }


def meta_learning(data: Navigations, folder: Path) -> dict[str, Any]:
    """The four learning systems on the same training experiences, each tested on the
    experiences collected afterwards; the two sets written as ARFF for WEKA."""
    problem = data.learned.problem
    fresh_folder(folder)
    attribute_types = problem.class_options["attribute_types"]
    for name, experiences in (("train", data.train), ("test", data.test)):
        ArffExperience(folder / f"{name}.arff", problem.id, attribute_types).store(experiences.experiences)
    structure = structure_of(data.train.X, data.train.y, problem.inputs, problem.outputs)
    errors = {}
    for system in META_SYSTEMS:
        # the spec's options for the spec's own system; the others as they come
        options = problem.system_options if system == problem.system else {}
        with warnings.catch_warnings():  # the network may stop before it converges: its error says how well
            warnings.simplefilter("ignore", ConvergenceWarning)
            model = fit_learner(system, options, data.train.X, data.train.y, problem_id=problem.id,
                                min_examples=1, structure=structure)
        errors[system] = float(mean_absolute_error(data.test.y, model.predict(data.test.X)))
    return {**{f"{system}_mae": error for system, error in errors.items()},
            "best": min(errors, key=errors.__getitem__),
            "n_train": len(data.train), "n_test": len(data.test),
            "train_arff": str(folder / "train.arff"), "test_arff": str(folder / "test.arff")}


@dataclass
class LongRun:
    """Table setting round after round under the timeouts of the models learned meanwhile."""

    robot: Robot
    seed: int
    rounds: int
    aborted_rounds: int = 0

    async def plan(self) -> None:
        """A round a timeout aborts is counted, the robot puts down what it holds, and the
        run goes on with the next round; it ends early only if that fails too."""
        rng = random.Random(self.seed)
        for round_number in range(self.rounds):
            try:
                await set_the_table(self.robot, seed=self.seed + round_number, rounds=1)
            except TimeoutFailure:
                self.aborted_rounds += 1
                try:
                    await self.put_down_what_is_held(rng)
                except PlanFailure:
                    return

    async def put_down_what_is_held(self, rng: random.Random) -> None:
        for arm in ARMS:
            entity = self.robot.holding(arm)
            if entity is not None:  # the fixed timeout: a recovery is not to be aborted in its turn
                await navigate(self.robot, put_down_pose(self.robot, entity, arm, list(PICK_PLACES), rng),
                               FIXED_TIMEOUT)
                await put_down_here_or_near(self.robot, entity, arm, list(PICK_PLACES), rng)


def continual(folder: Path, seed: int, sizes: Sizes) -> dict[str, Any]:
    """The navigation model re-learned every `relearn_every` new experiences during one long
    run of table setting, each new model the timeout from then on: its validation error (on
    its held-out experiences) at each re-learning, and whether it replaced the model in use."""
    load_navigation_spec()
    store = ExperienceStore(fresh_folder(folder))
    session = open_session(f"table1-seed{seed}-continual", seed, store)
    long_run = LongRun(session.robot, seed, sizes.continual_rounds)
    try:
        curve = learn_continually(session.executor, long_run.plan(), session.observer, PROBLEM,
                                  sizes.relearn_every,
                                  options=LearningOptions(min_examples=min(10, sizes.relearn_every)))
    finally:
        session.close()
        store.close()
    points = [{"experiences": p.experiences, "mae": p.validation_error, "replaced": p.replaced, "refused": p.refused,
               "training": p.training, "held_out": p.held_out} for p in curve.points if p.error is None]
    failed = [{"experiences": p.experiences, "error": p.error} for p in curve.points if p.error is not None]
    return {"curve": points, "failed": failed, "relearn_every": sizes.relearn_every,
            "rounds": sizes.continual_rounds, "rounds_aborted_by_timeout": long_run.aborted_rounds}


ARM_RAW_EXPERIENCE = "pick_and_place_time_exp"
ARM_TIME_PROBLEM, ARM_GRASP_PROBLEM = "pick_and_place_time_model", "pick_and_place_grasp_model"
ARM_DECISION = "pick_and_place_arm_decision"
TASKS_PER_ROUND = len(TABLEWARE)


def arm_choice(folder: Path, seed: int, sizes: Sizes) -> dict[str, Any]:
    """The pick-and-place time by arm, learned by a neural network from rounds with either
    arm drawn at random, then the arm of the least predicted time against always the left,
    always the right and the side heuristic: the same seeded tasks, each way in a fresh world."""
    load_spec(bundled_spec("arm_time"))
    store = ExperienceStore(fresh_folder(folder))
    try:
        learned, grasp = learn_arm_models(store, seed, sizes.arm_learning_rounds)
        choosers = {"learned": learned_arm, "left": always("left"), "right": always("right"),
                    "heuristic": heuristic_arm}
        runs = {way: arm_tasks(way, choose, seed + 1, sizes.arm_tasks, store, learned)
                for way, choose in choosers.items()}
    finally:
        store.close()
    return {**{f"{way}_total_s": times.total for way, times in runs.items()},
            "learned_failures": runs["learned"].failures,
            **{f"{way}_failures": times.failures for way, times in runs.items() if way != "learned"},
            "tasks": whole_rounds(sizes.arm_tasks) * TASKS_PER_ROUND, "tasks_done_learned": len(runs["learned"].seconds),
            "n_train": len(learned.training), "time_validation_mae": learned.validation_error,
            "grasp_validation_mae": grasp.validation_error}


def learn_arm_models(store: ExperienceStore, seed: int, rounds: int) -> tuple[LearningResult, LearningResult]:
    """Rounds of carrying the tableware with either arm at random, observed; then the time
    and grasp models learned from them."""
    session = open_session(f"table1-seed{seed}-arm-learn", seed, store)
    session.observer = Observer(session.observer.run, [ARM_RAW_EXPERIENCE], store)
    plan = carry_tableware(session.robot, seed, rounds, exploring(random.Random(seed)), TaskTimes())
    try:
        session.observed(plan, "carry_tableware")
        # few experiences in a short run: learn from what there is, at least five
        return (learn(ARM_TIME_PROBLEM, store, session.executor, min_examples=5),
                learn(ARM_GRASP_PROBLEM, store, session.executor, min_examples=5))
    finally:
        session.close()


def whole_rounds(tasks: int) -> int:
    """Rounds of setting the table (a pick-and-place a piece) that make at least `tasks`."""
    return math.ceil(tasks / TASKS_PER_ROUND)


def arm_tasks(way: str, choose: ArmChooser, seed: int, tasks: int, store: ExperienceStore,
              learned: LearningResult) -> TaskTimes:
    """`tasks` pick-and-places in rounds of TASKS_PER_ROUND, each round in a fresh world of its
    own seed, so that every chooser meets the same tasks."""
    times = TaskTimes()
    for round_number in range(whole_rounds(tasks)):
        round_seed = seed + round_number
        session = open_session(f"table1-seed{seed}-arm-{way}-{round_number}", round_seed, store)
        register(learned.problem, learned.model, session.executor)
        use_decision_rule(ARM_DECISION, session.executor)
        try:
            session.executor.run(carry_tableware(session.robot, round_seed, 1, choose, times), name="carry_tableware")
        finally:
            session.close()
    return times


# -- running and reporting ------------------------------------------------------------------

def run_rows(rows: list[str], out: Path, seed: int, sizes: Sizes) -> dict[str, Any]:
    """Runs the rows asked for; returns their results, each with its wall time and seed."""
    results: dict[str, Any] = {}
    navigations: Navigations | None = None

    def shared() -> Navigations:
        nonlocal navigations
        if navigations is None:
            navigations = collect_navigations(out / "navigation", seed, sizes)
        return navigations

    runners: dict[str, Callable[[], dict[str, Any]]] = {
        "navigation_timeout": lambda: navigation_timeout(shared()),
        "meta_learning": lambda: meta_learning(shared(), out / "meta_learning"),
        "continual": lambda: continual(out / "continual", seed, sizes),
        "arm_choice": lambda: arm_choice(out / "arm_choice", seed, sizes),
        "interleaving": lambda: interleaving_row(out / "interleaving", seed, sizes.interleaving_runs),
        "learned_navigation": lambda: learned_navigation_row(out / "learned_navigation", seed, sizes.navigation_goals),
    }
    try:
        for row in rows:
            start = time.perf_counter()
            results[row] = {**runners[row](), "seed": seed}
            # the first row that needs the navigations also pays for collecting them
            results[row]["seconds"] = round(time.perf_counter() - start, 1)
    finally:
        if navigations is not None:
            navigations.close()
    return results


def write_summary(out: Path, results: dict[str, Any]) -> Path:
    """summary.json under `out`: these rows' results over those of rows run earlier."""
    path = out / "summary.json"
    summary = json.loads(path.read_text()) if path.exists() else {}
    summary.update(results)
    path.write_text(json.dumps(summary, indent=2) + "\n")
    return path


def table1(rows: list[str] | tuple[str, ...] = ROWS, out: Path = Path("out/table1"), seed: int = 7,
           sizes: Sizes = Sizes()) -> dict[str, Any]:
    """Runs the rows and writes summary.json under `out`; returns the rows' results."""
    out.mkdir(parents=True, exist_ok=True)
    results = run_rows(list(rows), out, seed, sizes)
    write_summary(out, results)
    return results


def _number(value: Any) -> str:
    if value is None:
        return "-"
    return f"{value:.2f}" if isinstance(value, float) else str(value)


def table_lines(results: dict[str, Any]) -> list[str]:
    """The results as a table: a line a figure, the curve a line a point."""
    lines = []
    for row, figures in results.items():
        lines.append(f"{row}  ({figures.get('seconds', 0):.0f} s wall)")
        for key, value in figures.items():
            if key in ("seconds", "seed"):
                continue
            if key == "curve":
                lines.append(f"  {'curve':26} experiences  validation MAE (s)  replaced")
                lines.extend(f"  {'':26} {p['experiences']:11d}  {p['mae']:18.3f}  {p['replaced']}" for p in value)
            elif isinstance(value, list | dict):
                lines.append(f"  {key:26} ({len(value)} entries in summary.json)")
            else:
                lines.append(f"  {key:26} {_number(value)}")
    return lines


def _stop_on_sigterm(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="roll-table1", description=__doc__.splitlines()[0])
    defaults = Sizes()
    parser.add_argument("--rows", nargs="+", choices=ROWS, default=list(ROWS))
    parser.add_argument("--out", type=Path, default=Path("out/table1"))
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--learning-rounds", type=int, default=defaults.learning_rounds)
    parser.add_argument("--test-rounds", type=int, default=defaults.test_rounds)
    parser.add_argument("--continual-rounds", type=int, default=defaults.continual_rounds)
    parser.add_argument("--relearn-every", type=int, default=defaults.relearn_every)
    parser.add_argument("--arm-learning-rounds", type=int, default=defaults.arm_learning_rounds)
    parser.add_argument("--arm-tasks", type=int, default=defaults.arm_tasks)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    signal.signal(signal.SIGTERM, _stop_on_sigterm)
    sizes = Sizes(args.learning_rounds, args.test_rounds, args.continual_rounds, args.relearn_every,
                  args.arm_learning_rounds, args.arm_tasks)
    start = time.perf_counter()
    try:
        results = table1(args.rows, args.out, args.seed, sizes)
    except (SpecError, RollError, PrologUnavailable) as error:
        print(f"roll: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("roll: interrupted; no summary written", file=sys.stderr)
        return 130
    print("\n".join(table_lines(results)))
    print(f"wall time {time.perf_counter() - start:.0f} s; summary in {args.out / 'summary.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
