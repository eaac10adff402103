"""A deterministic, robot-like event stream for the benchmarks, and its MCAP log.

A day of table setting, round after round: each round is a tagged block (`round`) of a
navigation (`go2pose` with a goal pose), a goal `entity_at_place` (pick_up with one or two
`grip` runs, a navigation, put_down with a `drop`) and sometimes a tagged `inspect` block.
Some navigations fail or are aborted, some grips slip, a few rounds put down before they
pick up. Beside the plan: the robot's pose changes 20 times a second (it drives during a
navigation and jitters otherwise), the battery loses a percent every 10 s and is recharged
at 15 %, a person enters or leaves the kitchen every 20 to 60 s. Locals change as a routine
would set them (`distance_left` twice a second while navigating, `object_pose` in grip).

The same seed gives the same events; times are multiples of 1/20 s.

    python bench/robot_log.py 100000 /tmp/day.mcap
"""

from __future__ import annotations

import math
import random
import sys
from collections.abc import Iterator
from pathlib import Path

TICKS_PER_SECOND = 20
ENTITIES = ("cup", "plate", "fork", "knife", "bowl", "glass")
ARMS = ("left", "right")
RUN = "bench_day"


def seconds(tick: int) -> float:
    return tick / TICKS_PER_SECOND


class Round:
    """The task and local events of one round, built in time order, and where the robot drives."""

    def __init__(self, day: RobotDay, start: int) -> None:
        self.day = day
        self.random = day.random
        self.tick = start
        self.events: list[tuple[int, tuple]] = []
        self.drives: list[tuple[int, int, tuple, tuple]] = []   # (tick0, tick1, from, to)

    def emit(self, tick: int, event: tuple) -> None:
        self.events.append((tick, event))

    def begin(self, parent: int | None, kind: str, name: str, args: list[tuple]) -> int:
        task = self.day.new_id()
        self.emit(self.tick, ("task_begin", seconds(self.tick), task, parent, kind, name, args))
        return task

    def end(self, task: int, outcome: object) -> None:
        self.emit(self.tick, ("task_end", seconds(self.tick), task, outcome))

    def wait(self, low: float, high: float) -> None:
        self.tick += max(1, round(self.random.uniform(low, high) * TICKS_PER_SECOND))

    def go2pose(self, parent: int, fate: str = "succeeded") -> object:
        """A navigation to a random goal; `fate` is how it ends. Returns its outcome."""
        goal = self.day.random_pose()
        task = self.begin(parent, "routine", "go2pose", [("goal", goal)])
        start_pose = self.day.pose
        distance = math.dist(start_pose[1:3], goal[1:3])
        ticks = max(2, round((1.0 + distance / 0.5) * TICKS_PER_SECOND))
        if fate != "succeeded":                        # stopped on the way
            ticks = max(2, round(ticks * self.random.uniform(0.2, 0.8)))
        t0 = self.tick
        reached = goal if fate == "succeeded" else _between(start_pose, goal, self.random.uniform(0.2, 0.8))
        self.drives.append((t0, t0 + ticks, start_pose, reached))
        # The routine knows how far it still has to go from its first control step on.
        for step in range(1, ticks, TICKS_PER_SECOND // 2):
            left = distance * (1 - step / ticks)
            self.emit(t0 + step, ("local", seconds(t0 + step), task, "distance_left", round(left, 3)))
        self.tick = t0 + ticks
        self.day.pose = reached
        outcome: object = fate
        if fate == "failed":
            outcome = ("failed", "NavigationFailure", "the path is blocked")
        self.end(task, outcome)
        return outcome

    def grip(self, parent: int, entity: str, arm: str) -> object:
        task = self.begin(parent, "routine", "grip", [("entity", entity), ("arm", arm)])
        self.wait(0.2, 0.5)
        seen = self.day.object_pose()
        self.emit(self.tick, ("local", seconds(self.tick), task, "object_pose", seen))
        if self.random.random() < 0.3:                 # seen again, a little elsewhere
            self.wait(0.2, 0.6)
            seen = ("pose", round(seen[1] + 0.01, 3), seen[2], seen[3])
            self.emit(self.tick, ("local", seconds(self.tick), task, "object_pose", seen))
        self.wait(0.5, 2.0)
        outcome: object = "succeeded"
        if self.random.random() < 0.2:
            outcome = ("failed", "GripFailure", f"{entity} slipped")
        self.end(task, outcome)
        return outcome

    def pick_up(self, parent: int, entity: str, arm: str) -> object:
        task = self.begin(parent, "routine", "pick_up", [("entity", entity), ("arm", arm)])
        self.wait(0.05, 0.3)
        outcome: object = "succeeded"
        if self.random.random() >= 0.03:               # else it holds the object already
            outcome = self.grip(task, entity, arm)
            if outcome != "succeeded":                 # one more try
                self.wait(0.1, 0.5)
                outcome = self.grip(task, entity, arm)
        if outcome == "succeeded":                     # a failure ends the parent at once
            self.wait(0.05, 0.3)
        self.end(task, outcome)
        return outcome

    def put_down(self, parent: int, entity: str, arm: str) -> object:
        task = self.begin(parent, "routine", "put_down", [("entity", entity), ("arm", arm)])
        if self.random.random() < 0.6:
            self.emit(self.tick, ("local", seconds(self.tick), task, "held", entity))
        self.wait(0.1, 0.5)
        drop = self.begin(task, "routine", "drop", [("arm", arm)])
        self.wait(0.5, 1.5)
        outcome: object = "succeeded"
        if self.random.random() < 0.04:
            outcome = ("failed", "DropFailure", "the table is full")
        self.end(drop, outcome)
        if outcome == "succeeded":
            self.wait(0.05, 0.3)
        self.end(task, outcome)
        return outcome

    def fetch(self, parent: int) -> object:
        """The goal entity_at_place: pick up, drive, put down; a failure ends it."""
        entity, arm = self.random.choice(ENTITIES), self.random.choice(ARMS)
        task = self.begin(parent, "goal", "entity_at_place", [("entity", entity), ("arm", arm)])
        self.wait(0.05, 0.2)
        steps = ["pick_up", "go2pose", "put_down"]
        if self.random.random() < 0.04:                # puts down what it held, then picks up
            steps = ["put_down", "pick_up", "go2pose"]
        outcome: object = "succeeded"
        for step in steps:
            if step == "pick_up":
                outcome = self.pick_up(task, entity, arm)
            elif step == "put_down":
                outcome = self.put_down(task, entity, arm)
            else:
                outcome = self.go2pose(task, self._navigation_fate())
                if outcome == "aborted":               # a timeout: the goal goes on
                    outcome = "succeeded"
            if outcome != "succeeded":
                break
            self.wait(0.05, 0.3)
        self.end(task, outcome)
        return outcome

    def inspect(self, parent: int) -> None:
        task = self.begin(parent, "tag", "inspect", [])
        look = self.begin(task, "routine", "look_around", [("direction", self.random.choice(["left", "right"]))])
        self.wait(1.0, 4.0)
        self.end(look, "succeeded")
        self.wait(0.05, 0.2)
        self.end(task, "succeeded")

    def _navigation_fate(self) -> str:
        draw = self.random.random()
        return "failed" if draw < 0.1 else "aborted" if draw < 0.16 else "succeeded"

    def build(self, parent: int) -> int:
        """The whole round; returns the tick it ends at."""
        task = self.begin(parent, "tag", "round", [])
        fate = self._navigation_fate()
        if self.random.random() < 0.03:
            fate = "aborted_round"                     # the round is given up while driving
        outcome = self.go2pose(task, "aborted" if fate == "aborted_round" else fate)
        if fate == "aborted_round":
            self.end(task, "aborted")
            return self.tick
        if outcome == "aborted":
            outcome = "succeeded"
        if outcome == "succeeded":
            self.wait(0.05, 0.5)
            outcome = self.fetch(task)
        if outcome == "succeeded" and self.random.random() < 0.3:
            self.wait(0.05, 0.5)
            self.inspect(task)
        if outcome == "succeeded":
            self.wait(0.05, 0.3)
        self.end(task, outcome)
        return self.tick


def _between(a: tuple, b: tuple, fraction: float) -> tuple:
    return ("pose", round(a[1] + (b[1] - a[1]) * fraction, 4), round(a[2] + (b[2] - a[2]) * fraction, 4),
            round(a[3] + (b[3] - a[3]) * fraction, 4))


class RobotDay:
    """The events of a day, round after round, until at least `count` events are out."""

    def __init__(self, seed: int = 1) -> None:
        self.random = random.Random(seed)
        self.noise = random.Random(seed + 1)           # pose jitter, independent of the plan
        self.pose: tuple = ("pose", 0.0, 0.0, 0.0)
        self._next_id = 1
        self.battery = 100
        self.person = False
        self.next_toggle = self.random.randint(400, 1200)

    def new_id(self) -> int:
        task, self._next_id = self._next_id, self._next_id + 1
        return task

    def random_pose(self) -> tuple:
        return ("pose", round(self.random.uniform(0, 6), 3), round(self.random.uniform(0, 4), 3),
                round(self.random.uniform(-math.pi, math.pi), 3))

    def object_pose(self) -> tuple:
        _, x, y, theta = self.pose
        return ("pose", round(x + self.random.uniform(0.3, 0.8), 3), round(y + self.random.uniform(-0.3, 0.3), 3),
                round(theta, 3))

    def events(self, count: int) -> Iterator[tuple]:
        """The day's events in time order, ending the day once `count` have been emitted."""
        day = self.new_id()
        yield ("task_begin", 0.0, day, None, "plan", "day", [("rounds", "until_evening")])
        emitted = 1
        for event in self._fluents(0, self.pose):
            emitted += 1
            yield event
        tick = 1
        while emitted < count:
            round_ = Round(self, tick)
            start_pose = self.pose
            end = round_.build(day)
            end += max(1, round(self.random.uniform(0.5, 3.0) * TICKS_PER_SECOND))   # idle between rounds
            for event in self._ticks(tick, end, round_, start_pose):
                emitted += 1
                yield event
            tick = end
        yield ("task_end", seconds(tick), day, "succeeded")

    def _ticks(self, first: int, end: int, round_: Round, start_pose: tuple) -> Iterator[tuple]:
        """Every tick of [first, end): the round's events of that tick, then the fluents."""
        by_tick: dict[int, list[tuple]] = {}
        for tick, event in round_.events:
            by_tick.setdefault(tick, []).append(event)
        drives = iter(round_.drives)
        drive = next(drives, None)
        pose = start_pose
        for tick in range(first, end):
            yield from by_tick.get(tick, ())
            while drive is not None and tick > drive[1]:
                pose = drive[3]
                drive = next(drives, None)
            if drive is not None and drive[0] <= tick <= drive[1]:
                pose = _between(drive[2], drive[3], (tick - drive[0]) / (drive[1] - drive[0]))
            yield from self._fluents(tick, pose)

    def _fluents(self, tick: int, pose: tuple) -> Iterator[tuple]:
        t = seconds(tick)
        _, x, y, theta = pose
        yield ("fluent", t, "robot_pose", ("pose", round(x + self.noise.gauss(0, 0.002), 4),
                                           round(y + self.noise.gauss(0, 0.002), 4), theta))
        if tick == 0:
            yield ("fluent", t, "battery", self.battery)
            yield ("fluent", t, "person_in_kitchen", self.person)
            return
        if tick % (10 * TICKS_PER_SECOND) == 0:
            self.battery = 100 if self.battery <= 15 else self.battery - 1
            yield ("fluent", t, "battery", self.battery)
        if tick == self.next_toggle:
            self.person = not self.person
            self.next_toggle = tick + self.random.randint(20 * TICKS_PER_SECOND, 60 * TICKS_PER_SECOND)
            yield ("fluent", t, "person_in_kitchen", self.person)


def robot_events(count: int, seed: int = 1) -> Iterator[tuple]:
    """About `count` events of a robot's day (the last round is finished, then the day)."""
    return RobotDay(seed).events(count)


def write_log(path: str | Path, count: int, seed: int = 1, batch_size: int = 5000, run: str = RUN) -> int:
    """Writes the day's events to an MCAP log with roll's writer, as run `run`; returns how many."""
    from roll_exec.mcap_log import McapEventWriter

    writer = McapEventWriter(path, run)
    written = 0
    batch: list[tuple] = []
    try:
        for event in robot_events(count, seed):
            batch.append(event)
            if len(batch) >= batch_size:
                writer.write_batch(batch)
                written += len(batch)
                batch = []
        if batch:
            writer.write_batch(batch)
            written += len(batch)
    finally:
        writer.close()
    return written


if __name__ == "__main__":
    print(write_log(sys.argv[2], int(sys.argv[1])), "events written")
