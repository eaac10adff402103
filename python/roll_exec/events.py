"""The event log: every task begin and end, fluent change and local-variable change.

Events are tuples (see docs/design.md). The log buffers them and hands them to its sinks in
batches, so the Prolog store and the MCAP writer each pay once a batch, not once an event.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any, Protocol

Event = tuple[Any, ...]


class EventSink(Protocol):
    def write_batch(self, events: list[Event]) -> None: ...

    def close(self) -> None: ...


class EventLog:
    """Buffers events and flushes them to every sink, in order, in batches."""

    def __init__(self, sinks: Iterable[EventSink] = (), batch_size: int = 5000) -> None:
        self.sinks: list[EventSink] = list(sinks)
        self.batch_size = batch_size
        self._pending: list[Event] = []

    def add_sink(self, sink: EventSink) -> None:
        self.flush()
        self.sinks.append(sink)

    def append(self, event: Event) -> None:
        self._pending.append(event)
        if len(self._pending) >= self.batch_size:
            self.flush()

    def flush(self) -> None:
        if not self._pending:
            return
        batch, self._pending = self._pending, []
        for sink in self.sinks:
            sink.write_batch(batch)

    def close(self) -> None:
        """Flushes and closes every sink, even when one of them fails."""
        try:
            self.flush()
        finally:
            for sink in self.sinks:
                sink.close()


class MemorySink:
    """Keeps every event, for tests and for comparing runs."""

    def __init__(self) -> None:
        self.events: list[Event] = []

    def write_batch(self, events: list[Event]) -> None:
        self.events.extend(events)

    def close(self) -> None:
        pass
