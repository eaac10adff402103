"""What observing costs the plan: table setting in simulation, with every raw experience of
specs/ observed, against the same plan without observer.

    python bench/bench_observer.py [rounds]

Without observer the events go nowhere; with it they go to the Prolog store and the observer
collects every simulated second. The observer's cost is the processor time spent in it
(storing events, collecting episodes, storing their rows) in percent of the plan's processor
time without observer: the plan, the simulation and Prolog share one thread, and on a shared
machine this accounting varies far less than the difference of two whole runs, which is
shown beside it, as is the time on the clock. A short run of `rounds` rounds (default 1) is
measured three times each way, alternately, the fastest kept; then a run ten times longer,
once each way: the cost should stay the same percentage as the run grows.
"""

from __future__ import annotations

import re
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from targets import figure, target

from roll_exec import EventLog, Executor, pursue
from roll_exec.prolog import PrologEventStore
from roll_exec.specs import load_spec
from roll_learn.acquisition import ExperienceStore, Observer, acquire_experiences
from roll_sim import KitchenWorld
from roll_sim.plans import set_the_table
from roll_sim.robot import Robot

SPECS = Path(__file__).resolve().parent.parent / "specs"
REPEATS = 3


def raw_experiences(folder: Path) -> list[str]:
    """The names of every raw experience the spec files of `folder` define."""
    names = []
    for spec in sorted(folder.glob("*.pl")):
        names += re.findall(r"^raw_experience\(\s*(\w+)", spec.read_text(), flags=re.MULTILINE)
    return names


class TimedStore(PrologEventStore):
    """The Prolog sink, counting the processor time it takes."""

    def __init__(self, run: str) -> None:
        super().__init__(run)
        self.seconds = 0.0

    def write_batch(self, events: list[tuple]) -> None:
        start = time.process_time()
        super().write_batch(events)
        self.seconds += time.process_time() - start


class TimedObserver(Observer):
    """The observer, counting the processor time its collections take."""

    seconds = 0.0

    def collect(self, *args: Any, **kwargs: Any) -> None:   # whatever the observer's signature
        start = time.process_time()
        super().collect(*args, **kwargs)
        self.seconds += time.process_time() - start


def table_setting(rounds: int, experiences: list[str], folder: Path) -> tuple[float, float, float, int]:
    """Processor and clock seconds of the plan, observed if `experiences` are given, the
    processor seconds spent observing, and the episodes kept."""
    world = KitchenWorld(seed=1)
    run = f"bench_observer_{len(experiences)}_{rounds}"
    store = TimedStore(run) if experiences else None
    events = EventLog([store] if store else [])
    executor = Executor(tick=world.time_step, step=world.step, events=events)
    robot = Robot(world, executor)
    plan = set_the_table(robot, seed=1, rounds=rounds)
    observer = TimedObserver(run, experiences, ExperienceStore(folder))
    cpu, clock = time.process_time(), time.perf_counter()
    executor.run(pursue(acquire_experiences(observer), plan) if experiences else plan)
    cpu, clock = time.process_time() - cpu, time.perf_counter() - clock
    world.close()
    observing = observer.seconds + (store.seconds if store else 0.0)
    return cpu, clock, observing, sum(counts.kept for counts in observer.counts.values())


def cost(rounds: int, experiences: list[str], folder: Path, repeats: int) -> float:
    """The observer's processor time in percent of the plan's without it, the fastest runs
    of `repeats` each way."""
    plain, observed = [], []
    for _ in range(repeats):
        plain.append(table_setting(rounds, [], folder))
        observed.append(table_setting(rounds, experiences, folder))
    (plain_cpu, plain_clock, _, _), (cpu, clock, observing, kept) = min(plain), min(observed)
    percent = observing / plain_cpu * 100
    figure(f"{rounds} round(s), observing {len(experiences)} experiences ({kept} episodes kept)",
           f"observer {observing:.2f} s processor = {percent:.1f} % of the plan; whole run "
           f"{cpu:.2f} s processor ({(cpu / plain_cpu - 1) * 100:+.1f} %), {clock:.2f} s clock",
           f"without observer {plain_cpu:.2f} s processor, {plain_clock:.2f} s clock")
    return percent


def main() -> None:
    rounds = int(sys.argv[1]) if len(sys.argv) > 1 else 1
    for spec in sorted(SPECS.glob("*.pl")):
        load_spec(spec)
    experiences = raw_experiences(SPECS)
    print(f"table setting in simulation, every raw experience of specs/: {', '.join(experiences)}")
    with tempfile.TemporaryDirectory() as folder:
        short = cost(rounds, experiences, Path(folder), REPEATS)
        long = cost(10 * rounds, experiences, Path(folder), 1)
    target(f"observer's cost, {rounds} round(s)", short, 5, " %")
    target(f"observer's cost, {10 * rounds} rounds against {rounds}: difference", abs(long - short), 1, " points")


if __name__ == "__main__":
    main()
