"""What observing costs the plan: table setting in simulation with and without the observer.

    python bench/bench_observer.py [rounds]
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from roll_exec import EventLog, Executor, pursue
from roll_exec.prolog import PrologEventStore
from roll_exec.specs import bundled_spec, load_spec
from roll_learn.acquisition import ExperienceStore, Observer, acquire_experiences
from roll_sim import KitchenWorld
from roll_sim.plans import set_the_table
from roll_sim.robot import Robot

ALL = ["navigation_time_exp", "arm_choice_exp", "presence_exp", "watched_navigation_exp",
       "undisturbed_navigation_exp"]


def table_setting(rounds: int, experiences: list[str], folder: Path) -> tuple[float, int]:
    world = KitchenWorld(seed=1)
    run = f"bench_{len(experiences)}"
    events = EventLog([PrologEventStore(run)])
    executor = Executor(tick=world.time_step, step=world.step, events=events)
    robot = Robot(world, executor)
    plan = set_the_table(robot, seed=1, rounds=rounds)
    observer = Observer(run, experiences, ExperienceStore(folder))
    start = time.perf_counter()
    executor.run(pursue(acquire_experiences(observer), plan) if experiences else plan)
    took = time.perf_counter() - start
    world.close()
    return took, sum(counts.kept for counts in observer.counts.values())


def main() -> None:
    rounds = int(sys.argv[1]) if len(sys.argv) > 1 else 3
    for spec in ("navigation_time", "arm_choice", "people"):
        load_spec(bundled_spec(spec))
    with tempfile.TemporaryDirectory() as folder:
        plain, _ = table_setting(rounds, [], Path(folder))
        print(f"table setting, {rounds} rounds, without observer (baseline): {plain:.2f} s")
        for experiences in (ALL[:1], ALL):
            observed, episodes = table_setting(rounds, experiences, Path(folder))
            print(f"table setting, {rounds} rounds, observing {len(experiences)} experiences "
                  f"({episodes} episodes): {observed:.2f} s ({(observed / plain - 1) * 100:+.1f} %)")


if __name__ == "__main__":
    main()
