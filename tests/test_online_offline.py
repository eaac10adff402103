"""Online and offline are the same: a spec finds the same experiences live and over the MCAP log.

Random plans (nested sequences, par and pursue, each a tagged task, of a routine that may fail) run with an observer
collecting at a random period; the log is then observed again in batches of a random size: keeping every event,
forgetting what no open episode needs, and with events repeated or out of time order mixed in. Several experiences
share an anchor (two on move, two on someone being here) and others overlap them (while, uninteresting, the
complement of an invariant).
"""

from __future__ import annotations

import itertools
import random
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from roll_exec import EventLog, Executor, PlanFailure, current_executor, par, pursue, routine, sleep, tag
from roll_exec.mcap_log import McapEventWriter, read_events
from roll_exec.prolog import PrologEventStore, query_once
from roll_exec.specs import load_spec
from roll_learn.acquisition import ExperienceStore, Observer, acquire_experiences, observe_log

SPEC = """\
raw_experience(move_exp,
    anonymous_automaton([ rpl(routine_execution(move)),
                          begin([ t = time, start = fluent(robot_pose), goal = local(this, goal) ]),
                          end([ t = time, outcome = status, last = fluent(last_move) ]) ]),
    [ experience_handling([ event(fail) -> discard ]) ]).

fluent(someone_here).

raw_experience(company_exp,
    anonymous_automaton([ environment(fluent(someone_here)),
                          begin([ t = time, pose = fluent(robot_pose) ]), end([ t = time ]),
                          subautomaton(move, routine_execution(move), [ end([ t = time ]) ]) ]),
    []).

abstract_experience(company_abstract_exp,
    parent_experience(company_exp),
    anonymous_automaton([ end([ moves = count(move), stay = var(t, end) - var(t, begin) ]) ]),
    [ experience_class(memory_experience, []) ]).

raw_experience(group_exp,
    anonymous_automaton([ rpl(tagged(group)),
                          begin([ t = time ]), end([ t = time, outcome = status ]),
                          subautomaton(move, routine_execution(move),
                              [ begin([ t = time ]), end([ t = time, outcome = status ]) ]) ]),
    [ experience_handling([ event(abort) -> discard,
                            event(fail) -> keep([ add(failed = 1) ]) ]) ]).

abstract_experience(group_abstract_exp,
    parent_experience(group_exp),
    anonymous_automaton([ end([ moves = count(move), longest = maximum(move, var(t, move, end) - var(t, move, begin)),
                                span = var(t, end) - var(t, begin) ]) ]),
    [ experience_class(memory_experience, []) ]).

raw_experience(company_again_exp,
    anonymous_automaton([ environment(fluent(someone_here)), begin([ t = time ]) ]),
    []).

raw_experience(alone_exp,
    anonymous_automaton([ environment(\\+ fluent(someone_here)), end([ t = time, pose = fluent(robot_pose) ]) ]),
    []).

raw_experience(quiet_move_exp,
    anonymous_automaton([ rpl(routine_execution(move)), end([ t = time ]) ]),
    [ uninteresting(watched, fluent(someone_here)) ]).

raw_experience(lone_move_exp,
    anonymous_automaton([ rpl(while(routine_execution(move), \\+ fluent(someone_here))), begin([ t = time ]) ]),
    []).

abstract_experience(move_abstract_exp,
    parent_experience(move_exp),
    with_binding([ p1 = var(start, begin), p2 = var(goal, begin) ],
        anonymous_automaton([ begin([ dist = euclid_distance(p1, p2) ]),
                              end([ duration = var(t, end) - var(t, begin), last = var(last, end) ]) ])),
    [ experience_class(memory_experience, []) ]).
"""

runs = itertools.count()


class Slipped(PlanFailure):
    pass


@routine
async def move(goal: tuple, duration: float, fail: bool) -> None:
    await sleep(duration)
    if fail:
        raise Slipped("slipped")


leaves = st.tuples(st.just("move"), st.integers(-5, 5), st.integers(1, 12), st.booleans())
plans = st.recursive(leaves, lambda children: st.tuples(st.sampled_from(["seq", "par", "pursue"]),
                                                        st.lists(children, min_size=1, max_size=3)),
                     max_leaves=8)


async def execute(node: tuple) -> None:
    kind, *rest = node
    try:
        if kind == "move":
            x, ticks, fail = rest
            try:
                await move(("pose", float(x), 1.0, 0.0), ticks * 0.1, fail)
            finally:  # at the instant the move ended: its end data must see this, live and replayed
                current_executor().fluent("last_move").set(float(x))
            return
        (children,) = rest
        with tag("group"):  # every composite step is a task, the anchor of group_exp
            if kind == "seq":
                for child in children:
                    await execute(child)
            else:
                await (par if kind == "par" else pursue)(*(execute(child) for child in children))
    except Slipped:
        pass


EXPERIENCES = ["move_exp", "company_exp", "group_exp", "company_again_exp", "alone_exp", "quiet_move_exp",
               "lone_move_exp"]
ABSTRACT = ("move_abstract_exp", "company_abstract_exp", "group_abstract_exp")


def kitchen(run: str, folder: Path) -> tuple[Executor, EventLog]:
    """An executor logging to Prolog and to MCAP, the robot's pose changing every 0.15 s
    and nobody here yet."""
    events = EventLog([PrologEventStore(run), McapEventWriter(folder / f"{run}.mcap", run)])
    executor = Executor(tick=0.05, events=events)
    executor.fluent("robot_pose", ("pose", 0.0, 0.0, 0.0))
    executor.every(0.15, lambda: executor.fluent("robot_pose").set(("pose", round(executor.now, 3), 0.0, 0.0)))
    executor.fluent("someone_here", False)
    return executor, events


def live_run(plan: tuple, toggles: set[int], period: float, folder: Path) -> Observer:
    """Runs the plan; someone comes or goes at each tick of 0.1 s in `toggles`."""
    run = f"live{next(runs)}"
    executor, events = kitchen(run, folder)
    someone = executor.fluent("someone_here")
    executor.every(0.1, lambda: someone.set(someone.value != (round(executor.now * 10) in toggles)))
    observer = Observer(run, EXPERIENCES, ExperienceStore(folder), retention=None)  # episodes asked afterwards

    async def day() -> None:
        await execute(plan)
        await sleep(3.0)  # time for the comings and goings the plan did not last for

    try:
        executor.run(pursue(acquire_experiences(observer, period), day()))
    finally:
        events.close()
    return observer


def episodes(run: str, experience: str = "move_exp") -> list:
    return query_once("findall(_E, roll_automata:episode(R, X, _E), _Es), "
                      "maplist(roll_events:py_value, _Es, Es)", {"R": run, "X": experience})["Es"]


def stored(observer: Observer, name: str = "move_abstract_exp") -> list:
    return [(e.key[1], e.begin_time, e.end_time, e.begin, e.end) for e in observer.store[name].retrieve()]


@pytest.fixture(scope="module")
def spec(tmp_path_factory) -> Path:
    """The spec, loaded once: a name may be defined by one file only."""
    path = tmp_path_factory.mktemp("spec") / "move.pl"
    path.write_text(SPEC)
    load_spec(path)
    return path


def damaged(events: list, seed: int) -> tuple[list, int]:
    """The events with some repeated right after themselves and copies of earlier ones put
    where their time has passed: the damage a merged or re-sent log can hold."""
    rng = random.Random(seed)
    out: list = []
    damage = 0
    for event in events:
        out.append(event)
        if rng.random() < 0.1:
            out.append(event)
            damage += 1
        earlier = [e for e in out[-20:] if e[1] < event[1]]
        if earlier and rng.random() < 0.1:
            out.append(rng.choice(earlier))
            damage += 1
    return out, damage


def replay(events: list, run: str, batch_size: int, retention: float | None, folder: Path) -> tuple[Observer, int]:
    """Observes events as observe_log does, batches cut where the time changes; returns the
    observer and how many events the store refused."""
    sink = PrologEventStore(run)
    observer = Observer(run, EXPERIENCES, ExperienceStore(folder), source="replay", retention=retention)
    start = 0
    while start < len(events):
        end = min(start + batch_size, len(events))
        while end < len(events) and events[end][1] == events[end - 1][1]:
            end += 1
        sink.write_batch(events[start:end])
        observer.collect()
        start = end
    observer.collect(complete=True)
    return observer, len(sink.problems)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(plan=plans, toggles=st.sets(st.integers(1, 30), max_size=6), period=st.sampled_from([0.05, 0.3, 1.0, 5.0]),
       batch_size=st.integers(1, 40), seed=st.integers(0, 1000))
def test_live_and_replayed_observation_find_the_same_experiences(tmp_path, spec, plan, toggles, period, batch_size,
                                                                  seed) -> None:
    live = live_run(plan, toggles, period, tmp_path)
    replayed = observe_log(tmp_path / f"{live.run}.mcap", EXPERIENCES, ExperienceStore(tmp_path),
                           run=f"replayed_{live.run}", batch_size=batch_size, retention=None)
    for name in ABSTRACT:
        assert stored(replayed, name) == stored(live, name)
    assert replayed.counts == live.counts
    _, events = read_events(tmp_path / f"{live.run}.mcap")
    bad_events, damage = damaged(events, seed)
    forgetting, refused = replay(bad_events, f"forgetting_{live.run}", batch_size, 0.0, tmp_path)
    assert refused == damage
    assert forgetting.counts == live.counts
    for name in ABSTRACT:
        assert stored(forgetting, name) == stored(live, name)
    for name in EXPERIENCES:
        assert episodes(replayed.run, name) == episodes(live.run, name)
    moves = query_once("aggregate_all(count, roll_events:task(R, _, _, routine, move, _), N)",
                       {"R": live.run})["N"]
    counts = live.counts["move_exp"]
    assert counts.kept + counts.discarded == moves == len(episodes(live.run))


def test_a_long_run_holds_a_bounded_store_and_finds_what_keeping_everything_finds(tmp_path, spec) -> None:
    run = f"long{next(runs)}"
    executor, events = kitchen(run, tmp_path)
    someone = executor.fluent("someone_here")
    executor.every(2.0, lambda: someone.set(not someone.value))
    observer = Observer(run, EXPERIENCES, ExperienceStore(tmp_path))
    sizes: list[tuple[float, int]] = []

    def measure() -> None:
        sizes.append((executor.now, observer.store_size()[2]))

    executor.every(1.0, measure)
    async def day() -> None:  # forty groups one after the other: no episode spans the run
        for _ in range(40):
            await execute(("seq", [("move", i % 7 - 3, 1 + i % 5, i % 11 == 0) for i in range(10)]))

    try:
        executor.run(pursue(acquire_experiences(observer, 0.5), day()))
    finally:
        events.close()
    kept_all = observe_log(tmp_path / f"{run}.mcap", EXPERIENCES, ExperienceStore(tmp_path),
                           run=f"all_{run}", retention=None)
    assert observer.counts == kept_all.counts
    for name in ABSTRACT:
        assert stored(observer, name) == stored(kept_all, name)
    assert observer.counts["move_exp"].kept > 300
    half = len(sizes) // 2
    early, late = max(n for _, n in sizes[:half]), max(n for _, n in sizes[half:])
    assert late <= 1.5 * early  # the store does not grow with the run
    whole = query_once("roll_events:store_size(R, counts(_, _, N))", {"R": f"all_{run}"})["N"]
    assert late < whole / 10
