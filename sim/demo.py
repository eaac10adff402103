"""The navigation-time demo (paper, section 6): observe, learn, use the model as a timeout.

    python -m roll_sim.demo --out out

1. sets and clears the table in simulation (the robot carries the tableware with its arms)
   while an observer acquires navigation experiences;
2. learns the time model of go2pose (a regression tree) from the stored experiences;
3. sets and clears the table again, now with the learned timeout, and measures the model on
   these fresh episodes against predicting the mean;
4. jams a wheel and shows the learned timeout catching the stuck navigation, against a fixed one.

Every run writes into a folder of its own under --out, so no earlier run's data is overwritten.
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import time
from collections.abc import Coroutine
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

from roll_exec import EventLog, Executor, TimeoutFailure, pursue
from roll_exec.mcap_log import McapEventWriter
from roll_exec.prolog import PrologEventStore, PrologUnavailable
from roll_exec.specs import SpecError, bundled_spec, load_spec
from roll_learn import RollError
from roll_learn.acquisition import ExperienceStore, Observer, acquire_experiences
from roll_learn.evaluation import compare_to_mean
from roll_learn.problems import LearningResult, learn, register, training_set

from .plans import FIXED_TIMEOUT, navigate, set_the_table
from .robot import Robot
from .world import PLACES, KitchenWorld

RAW_EXPERIENCE = "navigation_time_exp"
ABSTRACT_EXPERIENCE = "navigation_time_abstract_exp"
PROBLEM = "go2pose_time_model"
JAMMED_WHEEL = "front_left"
STUCK_GOAL = "counter"  # from the start at the door, a jammed front-left wheel stalls the base


@dataclass
class Session:
    """One simulated world with its executor, event log, robot and observer."""

    world: KitchenWorld
    executor: Executor
    robot: Robot
    observer: Observer | None

    def observed(self, plan: Coroutine[Any, Any, Any], name: str) -> Any:
        """Runs a plan with experiences acquired in parallel, as the paper's `pursue` does (or
        alone, for a session with no observer)."""
        if self.observer is None:
            return self.executor.run(plan, name=name)
        return self.executor.run(pursue(acquire_experiences(self.observer), plan), name=name)

    def close(self) -> None:
        try:
            self.executor.events.close()
        finally:
            self.world.close()


def open_session(run: str, seed: int, store: ExperienceStore, mcap: Path | None = None) -> Session:
    world = KitchenWorld(seed=seed)
    sinks: list[Any] = [PrologEventStore(run)]
    if mcap is not None:
        sinks.append(McapEventWriter(mcap, run))
    executor = Executor(tick=world.time_step, step=world.step, events=EventLog(sinks))
    return Session(world, executor, Robot(world, executor), Observer(run, [RAW_EXPERIENCE], store))


def table_setting(session: Session, seed: int, rounds: int) -> float:
    """Sets the table under observation; returns when it started."""
    start = session.executor.now
    session.observed(set_the_table(session.robot, seed=seed, rounds=rounds), "set_the_table")
    return start


@dataclass(frozen=True)
class FaultTrial:
    """How a navigation with a jammed wheel ended, after how many simulated seconds, and how
    the observer took its episode."""

    aborted: bool
    seconds: float
    kept: int
    discarded: int

    def __str__(self) -> str:
        ended = "aborted" if self.aborted else "arrived"
        return f"{ended} after {self.seconds:.1f} s; episodes kept {self.kept}, discarded {self.discarded}"


def fault_trial(run: str, seed: int, store: ExperienceStore, learned: LearningResult,
                timeout: float | None) -> FaultTrial:
    """In a fresh world, jams a wheel and navigates with the learned timeout (`timeout` None)
    or a fixed one."""
    session = open_session(run, seed, store)
    register(learned.problem, learned.model, session.executor)
    session.world.jam_wheel(JAMMED_WHEEL)

    async def attempt() -> bool:
        try:
            await navigate(session.robot, PLACES[STUCK_GOAL], timeout)
        except TimeoutFailure:
            return True
        return False

    try:
        aborted = session.observed(attempt(), "navigate")
        seconds = session.executor.now
    finally:
        session.close()
    counts = session.observer.counts[RAW_EXPERIENCE]
    return FaultTrial(aborted, seconds, counts.kept, counts.discarded)


def run_demo(out: Path, seed: int, learning_rounds: int, test_rounds: int) -> None:
    run = f"demo-seed{seed}-{datetime.now():%Y%m%dT%H%M%S}"
    folder = out / run
    folder.mkdir(parents=True)
    load_spec(bundled_spec("navigation_time"))
    store = ExperienceStore(folder)
    wall = time.perf_counter()
    session = open_session(run, seed, store, folder / "events.mcap")
    try:
        table_setting(session, seed, learning_rounds)
        counts = session.observer.counts[RAW_EXPERIENCE]
        print(f"observed {learning_rounds} rounds of setting and clearing the table "
              f"({session.executor.now:.0f} s simulated): "
              f"{counts.kept} navigation episodes kept, {counts.discarded} discarded")

        learned = learn(PROBLEM, store, session.executor)
        print(f"learned {PROBLEM} ({learned.problem.system}) from {len(learned.training.y)} experiences, "
              f"{len(learned.validation.y)} held out: validation error {learned.validation_error:.2f} s")

        test_start = table_setting(session, seed + 1, test_rounds)
        fresh = [e for e in store[ABSTRACT_EXPERIENCE].retrieve() if e.begin_time >= test_start]
        test = training_set(learned.problem, fresh)
        scores = compare_to_mean(learned.model, learned.training.X, learned.training.y,
                                 test.X, test.y)
        print(f"on {scores['n_test']} fresh episodes, not learned from: mean absolute error "
              f"{scores['model_mae']:.2f} s; predicting the mean: {scores['mean_mae']:.2f} s")
    finally:
        session.close()

    print(f"{JAMMED_WHEEL.replace('_', ' ')} wheel jammed, navigating from the door to the {STUCK_GOAL}:")
    print(f"  learned timeout:      {fault_trial(f'{run}-learned', seed, store, learned, None)}")
    print(f"  fixed {FIXED_TIMEOUT:.0f} s timeout:   "
          f"{fault_trial(f'{run}-fixed', seed, store, learned, FIXED_TIMEOUT)}")
    store.close()
    print(f"wall time {time.perf_counter() - wall:.1f} s; written to {folder}/:")
    print(f"  MCAP log             {folder / 'events.mcap'}")
    print(f"  experience database  {folder / 'navigation.sqlite'}")
    print(f"  model                {learned.model_path}")


def _stop_on_sigterm(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="roll-demo", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out"), help="folder for the runs' logs and models")
    parser.add_argument("--seed", type=int, default=7)
    # 5 and 2 rounds (each sets or clears the table: ten navigations, five grips and put-downs,
    # about 95 s simulated, 4 s on a laptop core) keep the demo within 40 s; more rounds give a
    # better model (50 episodes: mean absolute error 0.66 s against 1.31 s; 100: 0.35 against 0.97)
    parser.add_argument("--learning-rounds", type=int, default=5, help="rounds of table setting to learn from")
    parser.add_argument("--test-rounds", type=int, default=2, help="rounds of table setting to test the model on")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    signal.signal(signal.SIGTERM, _stop_on_sigterm)
    try:
        run_demo(args.out, args.seed, args.learning_rounds, args.test_rounds)
    except (SpecError, RollError, PrologUnavailable) as error:
        print(f"roll: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"roll: interrupted; what was recorded so far is in {args.out}", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
