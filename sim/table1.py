"""Table 1: the navigation time model's figures, measured in the simulated kitchen.

    python -m roll_sim.table1 [--rows navigation_timeout meta_learning continual arm_choice interleaving
                               learned_navigation]
                              [--out out/table1] [--seed N] [--seeds 5] [--arm-learning-rounds N] [--arm-tasks N] ...

Every row runs on --seeds seeds, 100 apart from --seed, each in a folder seed<N> under --out;
each number of a row is the mean over the seeds, with its 95 % interval under "spread".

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
plan's and the table setting's structure, learns each subtask's mean duration on some seeds,
schedules table steps into the pasta plan's idle windows and runs the interleaved plan on the
seeds after them, against both plans run one after the other and a schedule made from each
subtask's mean measured duration without its spread. The learned_navigation row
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
from threadpoolctl import threadpool_limits

from roll_exec import PlanFailure, TimeoutFailure
from roll_exec.prolog import PrologUnavailable
from roll_exec.specs import SpecError, bundled_spec, load_spec
from roll_learn import ArffExperience, RollError, fit_learner, learn_continually, structure_of
from roll_learn.acquisition import ExperienceStore, Observer
from roll_learn.continual import LearningOptions
from roll_learn.evaluation import compare_to_mean
from roll_learn.problem_classes import use_decision_rule
from roll_learn.problems import (LearningProblem, LearningResult, TrainingSet, learn, learning_problem, register,
                                 training_set)

from .arm_tasks import ArmChooser, TaskTimes, always, carry_tableware, exploring, heuristic_arm, learned_arm
from .interleaving import interleaving_row
from .learned_navigation import Sizes as NavigationSizes
from .learned_navigation import learned_navigation_row
from .demo import ABSTRACT_EXPERIENCE, PROBLEM, fault_trial, open_session, table_setting
from .plans import (FIXED_TIMEOUT, PICK_PLACES, TABLEWARE, TIMEOUT_FACTOR, TIMEOUT_MARGIN, navigate,
                    put_down_here_or_near, put_down_pose, set_the_table)
from .robot import ARMS, Robot
from .spread import shown, spreads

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
    interleaving_runs: int = 3  # seeds the subtask durations are learned from
    interleaving_evaluation_runs: int = 5  # seeds after those the plans are compared on
    navigation_goals: int = 50  # goals the learned routine and go2pose each drive to
    navigation_commands: int = 600  # velocity commands the waypoint follower is learned from
    navigation_trials: int = 30  # curve trials the Bezier parameters are learned from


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
    run of table setting, each new model the timeout from then on; then a fixed test set,
    navigations of `test_rounds` rounds in a world whose seed the run never used. Each point
    of the curve is the model learned from the run's first experiences up to that point,
    scored on that one test set; beside it, the in-run error on the point's own held-out
    experiences, and whether the re-learned model replaced the one in use."""
    load_navigation_spec()
    store = ExperienceStore(fresh_folder(folder))
    run = f"table1-seed{seed}-continual"
    session = open_session(run, seed, store)
    long_run = LongRun(session.robot, seed, sizes.continual_rounds)
    try:
        curve = learn_continually(session.executor, long_run.plan(), session.observer, PROBLEM,
                                  sizes.relearn_every,
                                  options=LearningOptions(min_examples=min(10, sizes.relearn_every)))
        test_seed = unseen_seed(seed, sizes.continual_rounds)
        test = fixed_test_set(store, test_seed, sizes.test_rounds)
        problem = learning_problem(PROBLEM)
        seen = sorted(of_run(store, run), key=lambda e: e.begin_time)
    finally:
        session.close()
        store.close()
    learned = [p for p in curve.points if p.error is None]
    test_errors = errors_on(problem, seen, [p.experiences for p in learned], test)
    points = [{"experiences": p.experiences, "test_mae": error, "mae": p.validation_error, "replaced": p.replaced,
               "refused": p.refused, "training": p.training, "held_out": p.held_out}
              for p, error in zip(learned, test_errors, strict=True)]
    failed = [{"experiences": p.experiences, "error": p.error} for p in curve.points if p.error is not None]
    return {"first_test_mae": test_errors[0] if test_errors else None,
            "last_test_mae": test_errors[-1] if test_errors else None,
            "test_mean_mae": float(np.mean(np.abs(test.y - np.mean(test.y)))) if len(test) else None,
            "curve": points, "failed": failed, "relearn_every": sizes.relearn_every,
            "rounds": sizes.continual_rounds, "rounds_aborted_by_timeout": long_run.aborted_rounds,
            "test_seed": test_seed, "n_test": len(test)}


def unseen_seed(seed: int, rounds: int) -> int:
    """A world seed the continual run never used: it uses ``seed`` for its world and
    ``seed`` to ``seed + rounds - 1`` for its rounds."""
    return seed + rounds + 500


def fixed_test_set(store: ExperienceStore, seed: int, rounds: int) -> TrainingSet:
    """The navigations of ``rounds`` rounds of table setting in a fresh world of ``seed``,
    under the fixed timeout (no model registered): every point of the curve is scored on them."""
    run = f"table1-seed{seed}-continual-test"
    session = open_session(run, seed, store)
    try:
        table_setting(session, seed, rounds)
    finally:
        session.close()
    return training_set(learning_problem(PROBLEM), of_run(store, run))


def errors_on(problem: LearningProblem, seen: list[Any], sizes: list[int], test: TrainingSet) -> list[float]:
    """For each size n, the mean absolute error on ``test`` of the problem's system learned
    from the first n experiences of ``seen`` (in the order they were made)."""
    errors = []
    for n in sizes:
        train = training_set(problem, seen[:n])
        structure = structure_of(train.X, train.y, problem.inputs, problem.outputs)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            model = fit_learner(problem.system, problem.system_options, train.X, train.y, problem_id=problem.id,
                                min_examples=1, structure=structure)
        errors.append(round(float(mean_absolute_error(test.y, model.predict(test.X))), 4))
    return errors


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

SEED_STEP = 100
"""Between two seeds of a table: a row uses seeds from its own up to some 30 after it (rounds,
test worlds) and 500 after for the continual row's test world, so rows of two seeds never
share a world."""


def seeds_of(seed: int, n: int) -> list[int]:
    return [seed + SEED_STEP * k for k in range(n)]


def run_rows(rows: list[str], out: Path, seed: int, sizes: Sizes, seeds: int = 1) -> dict[str, Any]:
    """Runs the rows asked for over ``seeds`` seeds from ``seed``; returns each row's figures:
    every number the mean over the seeds, its 95 % interval under "spread", each seed's figures
    under "per_seed", with the wall time. The interleaving row runs once: it learns on seeds
    of its own and reports the spread over its evaluation seeds."""
    results: dict[str, Any] = {}
    for row in rows:
        start = time.perf_counter()
        if row == "interleaving":
            figures = {**interleaving_row(out / "interleaving", seed, sizes.interleaving_runs,
                                          sizes.interleaving_evaluation_runs), "seed": seed}
        else:
            samples = [run_row(row, out / f"seed{s}" if seeds > 1 else out, s, sizes) for s in seeds_of(seed, seeds)]
            figures = over_seeds(row, samples)
        figures["seconds"] = round(time.perf_counter() - start, 1)
        results[row] = figures
    return results


_navigations: dict[tuple[Path, int], Navigations] = {}


def run_row(row: str, out: Path, seed: int, sizes: Sizes) -> dict[str, Any]:
    """One row's figures for one seed; navigation_timeout and meta_learning share one collection."""

    def shared() -> Navigations:
        key = (out, seed)
        if key not in _navigations:
            _navigations[key] = collect_navigations(out / "navigation", seed, sizes)
        return _navigations[key]

    runners: dict[str, Callable[[], dict[str, Any]]] = {
        "navigation_timeout": lambda: navigation_timeout(shared()),
        "meta_learning": lambda: meta_learning(shared(), out / "meta_learning"),
        "continual": lambda: continual(out / "continual", seed, sizes),
        "arm_choice": lambda: arm_choice(out / "arm_choice", seed, sizes),
        "learned_navigation": lambda: learned_navigation_row(
            out / "learned_navigation", seed, sizes.navigation_goals,
            NavigationSizes(sizes.navigation_commands, sizes.navigation_trials)),
    }
    return {**runners[row](), "seed": seed}


def close_navigations() -> None:
    while _navigations:
        _navigations.popitem()[1].close()


def over_seeds(row: str, samples: list[dict[str, Any]]) -> dict[str, Any]:
    """A row's figures over seeds: the first seed's, every number replaced by its mean over the
    seeds, the intervals under "spread" and each seed's figures under "per_seed". One seed's
    figures stay as they are."""
    if len(samples) == 1:
        return {**samples[0], "spread": spreads(samples), "seeds": [samples[0]["seed"]]}
    spread = {key: figure for key, figure in spreads(samples).items() if key != "seed"}
    figures = {**samples[0], **{key: figure["mean"] for key, figure in spread.items()}}
    if row == "meta_learning":
        figures["best"] = min(META_SYSTEMS, key=lambda system: figures[f"{system}_mae"])
    return {**figures, "spread": spread, "seeds": [sample["seed"] for sample in samples], "per_seed": samples}


def write_summary(out: Path, results: dict[str, Any]) -> Path:
    """summary.json under `out`: these rows' results over those of rows run earlier."""
    path = out / "summary.json"
    summary = json.loads(path.read_text()) if path.exists() else {}
    summary.update(results)
    path.write_text(json.dumps(summary, indent=2) + "\n")
    return path


def table1(rows: list[str] | tuple[str, ...] = ROWS, out: Path = Path("out/table1"), seed: int = 7,
           sizes: Sizes = Sizes(), seeds: int = 1) -> dict[str, Any]:
    """Runs the rows over ``seeds`` seeds and writes summary.json under `out`; returns the
    rows' results. BLAS runs on one thread: a sum split over threads may add in another order
    from one run to the next, and a learned network's last digits steer the simulation."""
    out.mkdir(parents=True, exist_ok=True)
    try:
        with threadpool_limits(limits=1):
            results = run_rows(list(rows), out, seed, sizes, seeds)
    finally:
        close_navigations()
    write_summary(out, results)
    return results


def _number(value: Any) -> str:
    if value is None:
        return "-"
    return f"{value:.2f}" if isinstance(value, float) else str(value)


def table_lines(results: dict[str, Any]) -> list[str]:
    """The results as a table: a line a figure, the mean [95 % interval] where it has one;
    the curve (the first seed's) a line a point."""
    lines = []
    for row, figures in results.items():
        spread = figures.get("spread", {})
        lines.append(f"{row}  ({figures.get('seconds', 0):.0f} s wall; seeds {figures.get('seeds', figures.get('evaluation_seeds'))})")
        for key, value in figures.items():
            if key in ("seconds", "seed", "spread", "per_seed", "seeds"):
                continue
            if key == "curve":
                lines.append(f"  {'curve':26} experiences  fixed-test MAE (s)  in-run MAE (s)  replaced")
                lines.extend(f"  {'':26} {p['experiences']:11d}  {p['test_mae']:17.3f}  {p['mae']:14.3f}  {p['replaced']}"
                             for p in value)
            elif key in spread and spread[key]["low"] is not None:
                lines.append(f"  {key:26} {shown(spread[key], 3)}")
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
    parser.add_argument("--interleaving-runs", type=int, default=defaults.interleaving_runs)
    parser.add_argument("--interleaving-evaluation-runs", type=int, default=defaults.interleaving_evaluation_runs)
    parser.add_argument("--navigation-goals", type=int, default=defaults.navigation_goals)
    parser.add_argument("--navigation-commands", type=int, default=defaults.navigation_commands)
    parser.add_argument("--navigation-trials", type=int, default=defaults.navigation_trials)
    parser.add_argument("--seeds", type=int, default=5, help="seeds every row runs on, 100 apart (interleaving: see its own)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    signal.signal(signal.SIGTERM, _stop_on_sigterm)
    sizes = Sizes(args.learning_rounds, args.test_rounds, args.continual_rounds, args.relearn_every,
                  args.arm_learning_rounds, args.arm_tasks, args.interleaving_runs, args.interleaving_evaluation_runs,
                  args.navigation_goals, args.navigation_commands, args.navigation_trials)
    start = time.perf_counter()
    try:
        results = table1(args.rows, args.out, args.seed, sizes, args.seeds)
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
