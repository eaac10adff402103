"""A row for each grip: an abstract experience written parent_experience(Raw, for_each(grip)).

Two pick-and-place episodes run on the executor (no simulation): the first grip of the cup
slips and the second holds, the plate is held at once. The observer stores one row per grip,
keyed (run, task of the grip) with that grip's time span and tasks; observing the MCAP log
again finds the same rows, and storing them again replaces them.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from roll_exec import EventLog, Executor, PlanFailure, current_task, pursue, routine, sleep
from roll_exec.mcap_log import McapEventWriter
from roll_exec.prolog import PrologEventStore, query_once
from roll_exec.specs import load_spec
from roll_learn.acquisition import ExperienceStore, Observer, acquire_experiences, observe_log

SPEC = """\
raw_experience(handover_exp,
    anonymous_automaton([ rpl(routine_execution(pick_and_place)),
                          begin([ t = time, entity = arg(this, entity) ]), end([ t = time ]),
                          subautomaton(pick_up, routine_execution(pick_up),
                              [ begin([ t = time ]),
                                subautomaton(grip, routine_execution(grip),
                                    [ begin([ t = time, arm = arg(this, arm) ]), end([ t = time ]),
                                      during([ object_pose = on_change(local(this, object_pose)) ]) ]) ]) ]),
    [ experience_handling([ event(fail) -> discard ]) ]).

abstract_experience(handover_grasp_exp,
    parent_experience(handover_exp, for_each(grip)),
    anonymous_automaton([ begin([ arm = var(arm, grip, begin), entity = var(entity, begin),
                                  since_pick_up = var(t, grip, begin) - var(t, pick_up, begin),
                                  object_x = x(series_first(var(object_pose, grip, during))) ]),
                          end([ grasp_duration = var(t, grip, end) - var(t, grip, begin) ]) ]),
    [ experience_class(database_experience, [database('grasps.sqlite')]) ]).

abstract_experience(handover_grasp_ms_exp,
    parent_experience(handover_grasp_exp),
    anonymous_automaton([ end([ grasp_ms = 1000 * var(grasp_duration, end) ]) ]),
    [ experience_class(memory_experience, []) ]).
"""

EXPERIENCES = ["handover_exp"]


class Slipped(PlanFailure):
    pass


@routine
async def grip(entity: str, arm: str, hold: float, slips: bool) -> None:
    current_task().set_local("object_pose", ("pose", 1.0 if arm == "left" else 2.0, 0.5, 0.0))
    await sleep(hold)
    if slips:
        raise Slipped("slipped")


@routine
async def pick_up(entity: str, arm: str, slips: int, hold: float) -> None:
    for attempt in range(slips + 1):
        try:
            await grip(entity, arm, hold, attempt < slips)
            return
        except Slipped:
            await sleep(0.1)


@routine
async def pick_and_place(entity: str, arm: str, slips: int, hold: float) -> None:
    await sleep(0.2)
    await pick_up(entity, arm, slips, hold)
    await sleep(0.3)


@pytest.fixture(scope="module")
def spec(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("spec") / "grasps.pl"
    path.write_text(SPEC)
    load_spec(path)
    return path


def live_run(run: str, folder: Path) -> Observer:
    events = EventLog([PrologEventStore(run), McapEventWriter(folder / f"{run}.mcap", run)])
    executor = Executor(tick=0.05, events=events)
    observer = Observer(run, EXPERIENCES, ExperienceStore(folder), retention=None)  # tasks asked afterwards

    async def day() -> None:
        await pick_and_place("cup", "left", 1, 0.4)
        await pick_and_place("plate", "right", 0, 0.6)

    try:
        executor.run(pursue(acquire_experiences(observer, 0.5), day()))
    finally:
        events.close()
    return observer


def rows(observer: Observer, name: str = "handover_grasp_exp") -> list:
    return sorted((e.key, e.begin_time, e.end_time, e.begin, e.end, e.provenance.tasks)
                  for e in observer.store[name].retrieve())


def grip_tasks(run: str) -> list[int]:
    return query_once("findall(_Id, roll_events:task(R, _Id, _, routine, grip, _), _Ids0), msort(_Ids0, Ids)",
                      {"R": run})["Ids"]


def test_one_row_per_grip_keyed_by_its_task(tmp_path, spec) -> None:
    live = live_run("grasps", tmp_path)
    grips = grip_tasks("grasps")
    assert len(grips) == 3
    stored = rows(live)
    assert [key for key, *_ in stored] == [("grasps", task) for task in grips]
    assert [tasks for *_, tasks in stored] == [(task,) for task in grips]
    for (_, begin, end, begin_data, end_data, _), arm, since in zip(
            stored, ["left", "left", "right"], [0.0, 0.5, 0.0]):
        assert begin_data["arm"] == arm
        assert begin_data["since_pick_up"] == pytest.approx(since)
        assert begin_data["object_x"] == (1.0 if arm == "left" else 2.0)
        assert end_data["grasp_duration"] == pytest.approx(end - begin)
    assert [e[4]["grasp_duration"] for e in stored] == pytest.approx([0.4, 0.4, 0.6])
    assert [e[3]["entity"] for e in stored] == ["cup", "cup", "plate"]
    assert live.counts["handover_exp"].stored == {"handover_grasp_exp": 3, "handover_grasp_ms_exp": 3}
    later = rows(live, "handover_grasp_ms_exp")
    assert [(key, e["grasp_ms"]) for key, _, _, _, e, _ in later] == \
        [(key, pytest.approx(1000 * e["grasp_duration"])) for key, _, _, _, e, _ in stored]


def test_replayed_rows_equal_live_ones_and_replace_them(tmp_path, spec) -> None:
    live_folder, replayed_folder = tmp_path / "live", tmp_path / "replayed"
    live_folder.mkdir()
    replayed_folder.mkdir()
    live = live_run("grasps_live", live_folder)
    log = live_folder / "grasps_live.mcap"
    replayed = observe_log(log, EXPERIENCES, ExperienceStore(replayed_folder), run="grasps_replayed", batch_size=7)
    assert len(rows(replayed)) == 3
    assert [(key[1], *rest) for key, *rest in rows(replayed)] == [(key[1], *rest) for key, *rest in rows(live)]
    assert replayed.counts == live.counts
    again = observe_log(log, EXPERIENCES, ExperienceStore(live_folder))
    assert again.run == "grasps_live"  # the same keys: storing again replaces each grip's row
    assert rows(again) == rows(live)
    assert len(rows(again)) == 3
