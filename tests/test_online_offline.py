"""Online and offline are the same: a spec finds the same experiences live and over the MCAP log.

Random plans (nested sequences, par and pursue, each a tagged task, of a routine that may fail) run with an observer
collecting at a random period; the log is then observed again in batches of a random size.
"""

from __future__ import annotations

import itertools
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from roll_exec import EventLog, Executor, PlanFailure, current_executor, par, pursue, routine, sleep, tag
from roll_exec.mcap_log import McapEventWriter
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


EXPERIENCES = ["move_exp", "company_exp", "group_exp"]


def live_run(plan: tuple, toggles: set[int], period: float, folder: Path) -> Observer:
    """Runs the plan; someone comes or goes at each tick of 0.1 s in `toggles`."""
    run = f"live{next(runs)}"
    events = EventLog([PrologEventStore(run), McapEventWriter(folder / f"{run}.mcap", run)])
    executor = Executor(tick=0.05, events=events)
    executor.fluent("robot_pose", ("pose", 0.0, 0.0, 0.0))
    executor.every(0.15, lambda: executor.fluent("robot_pose").set(("pose", round(executor.now, 3), 0.0, 0.0)))
    someone = executor.fluent("someone_here", False)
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


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(plan=plans, toggles=st.sets(st.integers(1, 30), max_size=6), period=st.sampled_from([0.05, 0.3, 1.0, 5.0]),
       batch_size=st.integers(1, 40))
def test_live_and_replayed_observation_find_the_same_experiences(tmp_path, plan, toggles, period, batch_size) -> None:
    spec = tmp_path / "move.pl"
    spec.write_text(SPEC)
    load_spec(spec)
    live = live_run(plan, toggles, period, tmp_path)
    replayed = observe_log(tmp_path / f"{live.run}.mcap", EXPERIENCES, ExperienceStore(tmp_path),
                           run=f"replayed_{live.run}", batch_size=batch_size, retention=None)
    for name in ("move_abstract_exp", "company_abstract_exp", "group_abstract_exp"):
        assert stored(replayed, name) == stored(live, name)
    assert replayed.counts == live.counts
    for name in EXPERIENCES:
        assert episodes(replayed.run, name) == episodes(live.run, name)
    moves = query_once("aggregate_all(count, roll_events:task(R, _, _, routine, move, _), N)",
                       {"R": live.run})["N"]
    counts = live.counts["move_exp"]
    assert counts.kept + counts.discarded == moves == len(episodes(live.run))
