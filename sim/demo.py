"""The navigation-time demo (paper, section 6): observe, learn, use the model as a timeout.

    python -m roll_sim.demo --out out

1. sets the table in simulation while an observer acquires navigation experiences;
2. learns the time model of go2pose (a regression tree) from the stored experiences;
3. sets the table again, now with the learned timeout, and measures the model on these fresh
   episodes against predicting the mean;
4. jams a wheel and shows the learned timeout catching the stuck navigation, against the fixed one.
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from roll_exec import EventLog, Executor, TimeoutFailure, pursue
from roll_exec.mcap_log import McapEventWriter
from roll_exec.prolog import PrologEventStore
from roll_exec.specs import SpecError, bundled_spec, load_spec
from roll_learn import NotEnoughExperiences, RollError
from roll_learn.acquisition import ExperienceStore, Observer, acquire_experiences
from roll_learn.evaluation import compare_to_mean
from roll_learn.problems import learn, training_set

from .plans import FIXED_TIMEOUT, navigate, set_the_table
from .robot import Robot
from .world import PLACES, KitchenWorld

RAW_EXPERIENCE = "navigation_time_exp"
ABSTRACT_EXPERIENCE = "navigation_time_abstract_exp"
PROBLEM = "go2pose_time_model"


@dataclass
class Session:
    world: KitchenWorld
    executor: Executor
    robot: Robot
    observer: Observer
    store: ExperienceStore


def open_session(out: Path, seed: int) -> Session:
    world = KitchenWorld(seed=seed)
    run = f"demo-{seed}"
    events = EventLog([PrologEventStore(run), McapEventWriter(out / "events.mcap", run)])
    executor = Executor(tick=world.time_step, step=world.step, events=events)
    store = ExperienceStore(out)
    observer = Observer(run, [RAW_EXPERIENCE], store)
    return Session(world, executor, Robot(world, executor), observer, store)


def observed_table_setting(session: Session, seed: int, rounds: int) -> float:
    """Sets the table with experiences acquired in parallel; returns when it started."""
    start = session.executor.now
    plan = set_the_table(session.robot, seed=seed, rounds=rounds)
    session.executor.run(pursue(acquire_experiences(session.observer), plan), name="set_the_table")
    return start


def stuck_navigation(session: Session, timeout: float | None) -> tuple[str, float]:
    """Navigates with a jammed wheel; returns how it ended and how long it took."""
    goal = PLACES["dishwasher"] if session.world.robot_pose().x < 0.5 else PLACES["cupboard"]

    async def attempt() -> str:
        try:
            await navigate(session.robot, goal, timeout)
        except TimeoutFailure as failure:
            return f"aborted, {failure}"
        return "arrived"

    start = session.executor.now
    outcome = session.executor.run(attempt(), name="navigate")
    return outcome, session.executor.now - start


def run_demo(out: Path, seed: int, learning_rounds: int, test_rounds: int) -> None:
    out.mkdir(parents=True, exist_ok=True)
    load_spec(bundled_spec("navigation_time"))
    session = open_session(out, seed)
    wall = time.perf_counter()
    try:
        observed_table_setting(session, seed, learning_rounds)
        counts = session.observer.counts[RAW_EXPERIENCE]
        print(f"learning phase: {counts.kept} episodes kept, {counts.discarded} discarded "
              f"({session.executor.now:.0f} s simulated)")

        result = learn(PROBLEM, session.store, session.executor)
        print(f"learned {PROBLEM} ({result.problem.system}) from {len(result.training.y)} experiences")

        test_start = observed_table_setting(session, seed + 1, test_rounds)
        fresh = [e for e in session.store[ABSTRACT_EXPERIENCE].retrieve() if e.begin_time >= test_start]
        test = training_set(result.problem, fresh)
        scores = compare_to_mean(result.function.model, result.training.X, result.training.y, test.X, test.y)
        counts = session.observer.counts[RAW_EXPERIENCE]
        print(f"episodes: {counts.kept} kept, {counts.discarded} discarded in all")
        print(f"on {scores['n_test']} fresh episodes: mean absolute error {scores['model_mae']:.2f} s, "
              f"predicting the mean {scores['mean_mae']:.2f} s")

        session.world.jam_wheel("front_left")
        outcome, took = stuck_navigation(session, timeout=None)
        print(f"wheel jammed, learned timeout: {outcome} after {took:.1f} s")
        outcome, took = stuck_navigation(session, timeout=FIXED_TIMEOUT)
        print(f"wheel jammed, fixed {FIXED_TIMEOUT:.0f} s timeout: {outcome} after {took:.1f} s")
    finally:
        session.executor.events.close()
        session.store.close()
        session.world.close()
    print(f"wall time {time.perf_counter() - wall:.1f} s")
    print(f"MCAP log:           {out / 'events.mcap'}")
    print(f"experience database: {out / 'navigation.sqlite'}")
    print(f"model:              {result.model_path}")


def _stop_on_sigterm(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="roll-demo", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out"), help="folder for the log, database and model")
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--learning-rounds", type=int, default=6)
    parser.add_argument("--test-rounds", type=int, default=2)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    signal.signal(signal.SIGTERM, _stop_on_sigterm)
    try:
        run_demo(args.out, args.seed, args.learning_rounds, args.test_rounds)
    except SpecError as error:
        print(f"roll: the spec was refused:\n{error}", file=sys.stderr)
        return 2
    except (NotEnoughExperiences, RollError) as error:
        print(f"roll: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("roll: interrupted; what was recorded so far is in the output folder", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
