"""Event ingestion into Prolog: batched (what roll does) against one bridge call per event.

    python bench/bench_ingest.py [events]
"""

from __future__ import annotations

import sys
import time

from roll_exec.prolog import PrologEventStore, query_once


def synthetic_events(count: int) -> list[tuple]:
    """A navigation-like stream: a pose change every 0.05 s, a routine every 100 changes."""
    events: list[tuple] = []
    task = 0
    for i in range(count):
        t = i * 0.05
        if i % 100 == 0:
            task += 1
            events.append(("task_begin", t, task, None, "routine", "go2pose", [("goal", ("pose", 1.0, 2.0, 0.5))]))
        elif i % 100 == 99:
            events.append(("task_end", t, task, "succeeded"))
        else:
            events.append(("fluent", t, "robot_pose", ("pose", i * 1e-3, 0.5, 0.1)))
    return events


def batched(events: list[tuple], batch_size: int = 5000) -> float:
    store = PrologEventStore("bench_batched")
    start = time.perf_counter()
    for first in range(0, len(events), batch_size):
        store.write_batch(events[first:first + batch_size])
    return time.perf_counter() - start


def per_event(events: list[tuple]) -> float:
    store = PrologEventStore("bench_per_event")
    start = time.perf_counter()
    for event in events:
        store.write_batch([event])
    return time.perf_counter() - start


def lookups(count: int, events: int) -> float:
    start = time.perf_counter()
    for i in range(count):
        t = (i * 7919 % events) * 0.05 + 0.05
        query_once("roll_events:holds_at(bench_batched, robot_pose, T, _)", {"T": t})
    return time.perf_counter() - start


def main() -> None:
    count = int(sys.argv[1]) if len(sys.argv) > 1 else 200_000
    events = synthetic_events(count)
    query_once("true")
    fast = batched(events)
    slow = per_event(events[: count // 10])
    print(f"ingest {count} events, batches of 5000: {fast:.2f} s  ({count / fast:,.0f} events/s)")
    print(f"baseline, one bridge call per event ({count // 10} events): {slow:.2f} s  "
          f"({count // 10 / slow:,.0f} events/s)")
    n = 2000
    took = lookups(n, count)
    print(f"holds_at over {count - count // 50} pose changes: {took / n * 1e6:.0f} us a lookup (with the bridge call)")


if __name__ == "__main__":
    main()
