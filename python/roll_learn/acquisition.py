"""Acquiring experiences: an observer beside the plan, or a pass over a recorded MCAP log.

Both feed events to Prolog the same way and ask the same rules for new episodes, so a spec
finds the same experiences live and afterwards.
"""

from __future__ import annotations

import gc
import logging
import queue
import threading
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from roll_exec import current_executor, sleep
from roll_exec.events import Event
from roll_exec.mcap_log import RecognisedEpisode
from roll_ros2.reader import open_event_log
from roll_exec.prolog import PrologEventStore, bridge, warn_if_janus_leaks
from roll_exec.specs import content_hash
from roll_exec.values import shortened, unstorable

from .errors import ConfigError, RollError
from .experience import Experience, Provenance
from .experience_classes import ExperienceClass, open_experience_class
from .spec_checks import experience_mistakes, refuse

log = logging.getLogger(__name__)


class ExperienceStore:
    """Opens, once each, the experience classes the specs name, with files under `base_dir`."""

    def __init__(self, base_dir: str | Path) -> None:
        self.base_dir = Path(base_dir)
        self.base_dir.mkdir(parents=True, exist_ok=True)  # the classes' files go here: a new folder is made
        self._open: dict[str, ExperienceClass] = {}

    def __getitem__(self, name: str) -> ExperienceClass:
        if name not in self._open:
            class_name, options = bridge("py_experience_class", name)
            self._open[name] = open_experience_class(class_name, dict(options), name, self.base_dir)
        return self._open[name]

    def open_class(self, name: str, class_name: str, options: dict[str, Any]) -> ExperienceClass:
        """The experience class `name` under options given by the caller (a learning problem)."""
        if name not in self._open:
            self._open[name] = open_experience_class(class_name, options, name, self.base_dir)
        return self._open[name]

    def opened(self) -> list[ExperienceClass]:
        """The experience classes opened so far."""
        return list(self._open.values())

    def close(self) -> None:
        for experience_class in self._open.values():
            experience_class.close()
        self._open.clear()


class EpisodeSink(Protocol):
    """Takes the episodes an observer recognised, e.g. McapEventWriter's /roll/episodes channel."""

    def write_episodes(self, episodes: list[RecognisedEpisode]) -> None: ...


@dataclass
class Counts:
    """Episodes found for one raw experience: kept and discarded, abstract rows stored, and the
    episodes an abstraction failed on (they are stored nowhere): how many, and the first
    FAILURES_KEPT of them with the reason. Only the first are kept, and only the first failure
    of each of the first FAILURES_KEPT reasons is logged, so that a run of hours whose
    abstraction fails on every episode stays bounded and its log readable."""

    kept: int = 0
    discarded: int = 0
    stored: dict[str, int] = field(default_factory=dict)
    failed: int = 0
    failures: list[tuple[str, int, str]] = field(default_factory=list)  # (experience, task, reason)
    logged: set[tuple[str, str]] = field(default_factory=set)          # (experience, reason)

    def add_failures(self, experience: str, failures: list[tuple[int, str]]) -> list[tuple[int, str]]:
        """Counts the failures of `experience`; returns those to log: a reason not logged before."""
        self.failed += len(failures)
        room = FAILURES_KEPT - len(self.failures)
        self.failures.extend((experience, task, reason) for task, reason in failures[:max(room, 0)])
        new = []
        for task, reason in failures:
            if (experience, reason) not in self.logged and len(self.logged) < FAILURES_KEPT:
                self.logged.add((experience, reason))
                new.append((task, reason))
        return new


FAILURES_KEPT = 20


class Observer:
    """Finds the new episodes of raw experiences in one run and stores what derives from them.

    `source` names where the events come from in the experiences' provenance: "live", or the
    MCAP log observed again.

    After each collection the store of the run forgets what no open episode of these
    experiences can still need, keeping at least the last `retention` seconds, so a run of
    hours holds a bounded amount; `retention=None` keeps every event, for Prolog questions
    about the whole run afterwards (roll_automata:episode/3 sees only what the store holds).
    """

    def __init__(self, run: str, experiences: Sequence[str], store: ExperienceStore, source: str = "live",
                 retention: float | None = 0.0, episode_sinks: Sequence[EpisodeSink] = ()) -> None:
        self.run = run
        # each collection hands the episodes it recognised, kept and discarded, to these
        self.episode_sinks = list(episode_sinks)
        self.experiences = list(experiences)
        self.store = store
        self.source = source
        self.retention = retention
        warn_if_janus_leaks()
        self.counts = {name: Counts() for name in self.experiences}
        self._chains: dict[str, tuple[tuple[str, str, str], ...]] = {}
        self._open_storage()

    def _open_storage(self) -> None:
        """Opens every experience class now: a target that cannot be opened is refused before
        the plan runs, not when its first episode ends."""
        open_experience_classes(self.experiences, self.store)

    def collect(self, complete: bool = False, complete_before: float | None = None) -> None:
        """Asks Prolog for episodes that ended since the last call; stores their abstractions.

        An episode is found once the log has passed its end, since more events at its last
        instant may still come. `complete_before` says every event before that time is in
        (a live observer knows it from the clock); `complete` says no more events are coming
        for now (the plan ended, the log was read).
        """
        if complete:
            bridge("py_log_complete", self.run)
        elif complete_before is not None:
            bridge("py_complete_before", self.run, float(complete_before))
        recognised: list[RecognisedEpisode] = []
        if self.episode_sinks:
            results = bridge("py_new_experiences_of", self.run, self.experiences)
        else:  # the episodes themselves are wanted by no one: not turned into Python values
            results = bridge("py_new_rows_of", self.run, self.experiences)
        stopped = []
        for name, result in zip(self.experiences, results, strict=True):
            if isinstance(result, tuple):  # ("error", text): the others' rows are stored first
                stopped.append(f"{self._where(name)}: {name}: recognising its episodes stopped: {result[1]}")
                continue
            derived_rows, (kept, discarded) = result[0], result[1]
            if self.episode_sinks:
                recognised += [RecognisedEpisode.of(self.run, name, *episode) for episode in result[2]]
            counts = self.counts[name]
            counts.kept += kept
            counts.discarded += discarded
            for derived, rows, failures in derived_rows:
                rows, unstorable_rows = split_storable(rows)
                failures = [*failures, *unstorable_rows]
                if rows:  # a class may rewrite a whole file to store: not for nothing
                    try:
                        self.store[derived].store(self._experiences(derived, rows))
                    except ConfigError as error:
                        raise ConfigError(f"{self._where(derived)}: {derived}: {error}") from None
                counts.stored[derived] = counts.stored.get(derived, 0) + len(rows)
                for task, reason in counts.add_failures(derived, failures):
                    log.warning("%s: %s: episode %s of run %s left out: %s (further episodes left out so are "
                                "counted, not logged)", self._where(derived), derived, task, self.run, shortened(reason))
        if self.retention is not None:
            bridge("py_forget", self.run, self.experiences, float(self.retention))
        if recognised:
            for sink in self.episode_sinks:
                sink.write_episodes(recognised)
        if stopped:
            raise RollError("; ".join(stopped))

    def store_size(self) -> tuple[int, int, int]:
        """What the Prolog store holds of the run: tasks, chunks of changes, changes."""
        return tuple(bridge("py_store_size", self.run))

    def _experiences(self, name: str, rows: Iterable[Any]) -> list[Experience]:
        return [Experience((self.run, task), begin, end, dict(begin_pairs), dict(end_pairs),
                           self._provenance(name, task, begin, end, tasks))
                for task, begin, end, begin_pairs, end_pairs, tasks in rows]

    def _provenance(self, name: str, task: int, begin: float, end: float, tasks: list) -> Provenance:
        return Provenance(source=self.source, run=self.run, episode=task, time_span=(begin, end),
                          tasks=tuple(tasks), experiences=self._chain(name))

    def _where(self, name: str) -> str:
        """`file:line` of the spec of experience `name`."""
        file, line = bridge("py_spec_source", name)
        return f"{file}:{line}"

    def _chain(self, name: str) -> tuple[tuple[str, str, str], ...]:
        if name not in self._chains:
            chain = bridge("py_experience_chain", name)
            self._chains[name] = tuple((exp, file, content_hash(file)) for exp, file in chain)
        return self._chains[name]


def split_storable(rows: Sequence[tuple]) -> tuple[list[tuple], list[tuple[int, str]]]:
    """The rows a store can hold, and (task, reason) of those it cannot (an integer too long to
    write, a value nested too deep): these are left out as an episode a failed abstraction is."""
    storable, left_out = [], []
    for row in rows:
        task, _, _, begin_pairs, end_pairs, _ = row
        reason = next((f"its {name} at {phase} is {why}" for phase, pairs in (("begin", begin_pairs), ("end", end_pairs))
                       for name, value in pairs if (why := unstorable(value)) is not None), None)
        if reason is None:
            storable.append(row)
        else:
            left_out.append((task, reason))
    return storable, left_out


def open_experience_classes(experiences: Sequence[str], store: ExperienceStore) -> None:
    """Opens in `store` the class of every experience derived from the raw `experiences`;
    raises ConfigError, naming the spec's file and line, for one that cannot be opened."""
    for name in experiences:
        for experience, spec_file, line in bridge("py_derived_experiences", name):
            refuse(experience_mistakes(experience))  # as roll_learn.spec_checks words them
            try:
                store[experience]
            except ConfigError as error:
                raise ConfigError(f"{spec_file}:{line}: the experience class of {experience}: {error}") from None


async def acquire_experiences(observer: Observer, period: float = 1.0) -> None:
    """Observes the running plan: run it beside the plan, `pursue(acquire_experiences(...), plan)`.

    Every `period` seconds, at the start of a tick, the events so far go to Prolog and new
    episodes are stored: every earlier tick is then complete, so what is found live is what a
    pass over the log finds afterwards. When it is aborted (the plan ended) it collects once
    more, so the last episodes are not lost.
    """
    executor = current_executor()
    # an event sink that also logs episodes (McapEventWriter) gets those of its run
    observer.episode_sinks += [sink for sink in executor.events.sinks
                               if hasattr(sink, "write_episodes") and sink not in observer.episode_sinks]

    def collect() -> None:  # at the start of a tick: every earlier instant is complete
        executor.events.flush()
        observer.collect(complete_before=executor.now)

    stop = executor.every(period, collect)
    try:
        while True:
            await sleep(3600.0)
    finally:
        stop()
        executor.events.flush()
        observer.collect(complete=True)


def observe_log(path: str | Path, experiences: Sequence[str], store: ExperienceStore,
                run: str | None = None, batch_size: int = 5000, retention: float | None = 0.0,
                episode_sinks: Sequence[EpisodeSink] = (), names: LogNames | None = None,
                source: str | None = None) -> Observer:
    """Runs experience specs over a recorded MCAP log, in batches as a live run would;
    `retention` and `episode_sinks` as for Observer; `source` names the log in provenance
    (default: `path`; a URL the log was copied from). The log is read as it is ingested, never
    held whole, and once: `names`, if given, gathers the names it shows as it passes."""
    with open_event_log(path) as recorded:  # a ROS 2 bag too, through the loaded specs' mapping
        chunks = recorded.batches() if names is None else names.noting(recorded.batches())
        return observe_events(run or recorded.run, _read_ahead(chunks), experiences, store, source=source or str(path),
                              batch_size=batch_size, retention=retention, episode_sinks=episode_sinks)


def observe_events(run: str, chunks: Iterable[list[Event]], experiences: Sequence[str], store: ExperienceStore,
                   source: str, batch_size: int = 5000, retention: float | None = 0.0,
                   episode_sinks: Sequence[EpisodeSink] = ()) -> Observer:
    """observe_log over the events of a log already read (`chunks` of them in log order, e.g.
    [RecordedRun.events]); `source` names the log in the experiences' provenance."""
    sink = PrologEventStore(run)
    observer = Observer(run, experiences, store, source=source, retention=retention, episode_sinks=episode_sinks)
    with _fewer_collections():
        for batch in observed_batches(chunks, batch_size):
            sink.write_batch(batch)
            observer.collect()
        observer.collect(complete=True)
    return observer


@contextmanager
def _fewer_collections(young: int = 20_000) -> Iterator[None]:
    """The cyclic garbage collector run every `young` new objects meanwhile, not every 700:
    decoding a log makes millions of tuples, none in a cycle, and at 700 the collector took
    a third of the reader's time (3.2 s of processor time against 2.5 s to read and decode
    the million events of bench_offline.py's log). It still runs, so a cycle made meanwhile is still freed."""
    threshold = gc.get_threshold()
    gc.set_threshold(max(young, threshold[0]), *threshold[1:])
    try:
        yield
    finally:
        gc.set_threshold(*threshold)


@dataclass
class LogNames:
    """The names a log shows: tasks by kind (routine, goal, tag, plan), fluents and locals."""

    tasks: dict[str, set[str]] = field(default_factory=dict)
    fluents: set[str] = field(default_factory=set)
    locals: set[str] = field(default_factory=set)

    def add(self, events: Iterable[Event]) -> None:
        for event in events:
            kind = event[0]
            if kind == "fluent":  # most events, first
                self.fluents.add(event[2])
            elif kind == "local":
                self.locals.add(event[3])
            elif kind == "task_begin":
                _, _, _, _, task_kind, name, args = event
                self.tasks.setdefault(task_kind, set()).add(name)
                self.locals.update(name for name, _ in args)

    def noting(self, chunks: Iterable[list[Event]]) -> Iterator[list[Event]]:
        """The chunks, unchanged, each one's names added as it passes."""
        for chunk in chunks:
            self.add(chunk)
            yield chunk


def _read_ahead(chunks: Iterable[list[Event]], depth: int = 4) -> Iterator[list[Event]]:
    """The chunks, read and decoded in a thread of their own while the caller works on the
    ones before: janus lets go of Python while Prolog runs, so reading the log and
    recognising its episodes share the machine's cores. At most `depth` chunks wait."""
    waiting: queue.Queue[tuple[str, Any]] = queue.Queue(maxsize=depth)
    stop = threading.Event()

    def read() -> None:
        try:
            for chunk in chunks:
                while not stop.is_set():
                    try:
                        waiting.put(("chunk", chunk), timeout=0.1)
                        break
                    except queue.Full:
                        continue
                if stop.is_set():
                    return
            waiting.put(("end", None))
        except BaseException as error:  # handed to the caller, raised there
            waiting.put(("error", error))

    reader = threading.Thread(target=read, name="roll-log-reader", daemon=True)
    reader.start()
    try:
        while True:
            kind, item = waiting.get()
            if kind == "end":
                return
            if kind == "error":
                raise item
            yield item
    finally:
        stop.set()
        reader.join()


def observed_batches(chunks: Iterable[list[Event]], size: int) -> Iterable[list[Event]]:
    """Batches of about `size` events, each ending where the time changes, as a live
    observer sees them: complete up to the time of its last event. `chunks` are the log's
    events as they are read; the batches are cut as if the whole log were one list."""
    pending: list[Event] = []
    chunks = iter(chunks)
    while True:
        chunk = next(chunks, None)
        if chunk is not None:
            pending += chunk
        start = 0
        while start < len(pending):
            end = min(start + size, len(pending))
            while end < len(pending) and pending[end][1] == pending[end - 1][1]:
                end += 1
            if end == len(pending) and chunk is not None:
                break  # the last instant may go on in the next chunk
            yield pending[start:end]
            start = end
        if chunk is None:
            return
        del pending[:start]
