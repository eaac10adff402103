"""Event ingestion into Prolog, with ten raw experiences active, against appending to a list.

    python bench/bench_ingest.py [events]

The events are a robot's day (robot_log.py, 1M by default), in memory beforehand. They go
to the Prolog store in batches of about 5000, cut where the time changes; after each batch
an observer asks for the new episodes of the ten raw experiences of specs/ten_experiences.pl
and stores their rows, as a live observer does, in memory: the spec stores them in SQLite
(for bench_offline.py's measure of memory), but this figure is the engine's, not SQLite's.
The baseline is a Python loop appending the same events to a list. Also: the same batches with no experience asked, one
bridge call per event, and the cost of a holds_at lookup. Times are of the processor: all
runs in this one thread, and on a shared machine the clock varies with the load of others.
"""

from __future__ import annotations

import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import extractor
import robot_log
from targets import figure, target

from roll_exec.prolog import PrologEventStore, prolog, query_once
from roll_exec.specs import load_spec
from roll_learn.acquisition import ExperienceStore, Observer, observed_batches

SPEC = Path(__file__).parent / "specs" / "ten_experiences.pl"
BATCH = 5000


def batches(events: list[tuple], size: int = BATCH) -> Iterator[list[tuple]]:
    """Batches of about `size`, each ending where the time changes, as an observer sees them."""
    yield from observed_batches([events], size)


def appended(events: list[tuple]) -> float:
    """The baseline: the same events appended to a Python list, one by one."""
    sink: list[tuple] = []
    start = time.process_time()
    for event in events:
        sink.append(event)
    return time.process_time() - start


def observed(events: list[tuple], folder: Path) -> tuple[float, float, int]:
    """Seconds in all, seconds of those storing events, and the episodes found."""
    store = PrologEventStore("bench_ingest_observed")
    rows = ExperienceStore(folder)
    for experience in extractor.EXPERIENCES:
        rows.open_class(experience.removesuffix("_exp") + "_row", "memory_experience", {})
    observer = Observer(store.run, list(extractor.EXPERIENCES), rows)
    storing = 0.0
    start = time.process_time()
    for batch in batches(events):
        before = time.process_time()
        store.write_batch(batch)
        storing += time.process_time() - before
        observer.collect()
    observer.collect(complete=True)          # the log is read: the last episodes too
    took = time.process_time() - start
    episodes = sum(counts.kept + counts.discarded for counts in observer.counts.values())
    return took, storing, episodes


def batched(events: list[tuple]) -> float:
    store = PrologEventStore("bench_ingest_batched")
    start = time.process_time()
    for batch in batches(events):
        store.write_batch(batch)
    return time.process_time() - start


def converted(events: list[tuple]) -> float:
    """The bridge's share: each batch handed to Prolog and only counted there (janus turns
    the tuples into terms), what any store behind the bridge pays before storing anything."""
    janus = prolog()
    start = time.process_time()
    for batch in batches(events):
        janus.apply_once("system", "length", batch)
    return time.process_time() - start


def per_event(events: list[tuple]) -> float:
    store = PrologEventStore("bench_ingest_per_event")
    start = time.process_time()
    for event in events:
        store.write_batch([event])
    return time.process_time() - start


def lookups(count: int, horizon: float) -> float:
    start = time.process_time()
    for i in range(count):
        t = (i * 7919) % int(horizon * 20) / 20
        query_once("roll_events:holds_at(bench_ingest_batched, robot_pose, T, _)", {"T": t})
    return time.process_time() - start


def rate(count: int, seconds: float) -> str:
    return f"{seconds:.2f} s ({count / seconds:,.0f} events/s)"


def main() -> None:
    count = int(sys.argv[1]) if len(sys.argv) > 1 else 1_000_000
    events = list(robot_log.robot_events(count))
    count = len(events)
    load_spec(SPEC)
    baseline = appended(events)
    with tempfile.TemporaryDirectory() as folder:
        took, storing, episodes = observed(events, Path(folder))
    print(f"{count:,} events of a robot's day, batches of about {BATCH}")
    figure("ingest with 10 raw experiences asked after each batch",
           f"{rate(count, took)}; storing {storing:.2f} s, asking {took - storing:.2f} s, {episodes:,} episodes",
           f"appending to a Python list {rate(count, baseline)}")
    plain = batched(events)
    figure("ingest alone", rate(count, plain), f"appending to a Python list {rate(count, baseline)}")
    figure("handing the batches to Prolog, nothing stored", rate(count, converted(events)),
           f"ingest alone {rate(count, plain)}")
    few = events[: count // 10]
    slow = per_event(few)
    figure("one bridge call per event", rate(len(few), slow), f"batches {rate(count, plain)}")
    n = 2000
    figure("holds_at of the pose, with the bridge call", f"{lookups(n, events[-1][1]) / n * 1e6:.0f} us a lookup")
    target("ingest with 10 raw experiences active", count / took, 1_000_000, " events/s", at_least=True)


if __name__ == "__main__":
    main()
