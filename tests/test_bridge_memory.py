"""What the bridge hands to Python is freed once Python drops it: an observer of a long run
holds no more objects after thousands of episodes than after hundreds.

janus-swi 1.5.3 leaks each list it finds inside a tuple on the way to Python, so the bridge
answers with lists where a result holds lists (roll_bridge:py_new_experiences/3)."""

from __future__ import annotations

import gc

from roll_exec.prolog import PrologEventStore, prolog
from roll_exec.specs import bundled_spec, load_spec
from roll_learn.acquisition import ExperienceStore, Observer


def navigations(first: int, count: int) -> list[tuple]:
    """`count` go2pose tasks of 2 s each from task id `first`, the pose changing in each."""
    events = []
    for task in range(first, first + count):
        t = 3.0 * task
        events += [("fluent", t, "robot_pose", ("pose", 0.1 * task, 0.0, 0.0)),
                   ("task_begin", t, task, None, "routine", "go2pose", [("goal", ("pose", 1.0, 2.0, 0.5))]),
                   ("local", t, task, "goal", ("pose", 1.0, 2.0, 0.5)),
                   ("fluent", t + 1.0, "robot_pose", ("pose", 0.1 * task, 1.0, 0.0)),
                   ("task_end", t + 2.0, task, "succeeded")]
    return events


def objects_after(store: PrologEventStore, observer: Observer, first: int, count: int) -> int:
    for start in range(first, first + count, 100):
        store.write_batch(navigations(start, 100))
        observer.collect()
    gc.collect()
    return len(gc.get_objects())


def test_an_observer_holds_as_many_objects_after_3000_episodes_as_after_300(tmp_path) -> None:
    load_spec(bundled_spec("navigation_time"))
    store = PrologEventStore("memory")
    observer = Observer("memory", ["navigation_time_exp"], ExperienceStore(tmp_path))
    early = objects_after(store, observer, 1, 300)
    late = objects_after(store, observer, 301, 2700)
    assert observer.counts["navigation_time_exp"].kept == 2999  # the last ends at the horizon: still open
    assert late - early < 500, f"{late - early} more objects after 2,700 more episodes"  # a leak: 8,100 or more


def test_the_leak_the_bridge_avoids_is_still_there_in_janus() -> None:
    """If this fails, janus frees lists inside tuples now and the bridge may answer in tuples again."""
    janus = prolog()
    gc.collect()
    before = len(gc.get_objects())
    for _ in range(1000):
        janus.query_once("X = f-[1, 2]")
    gc.collect()
    assert len(gc.get_objects()) - before >= 900
