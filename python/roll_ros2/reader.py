"""A ROS 2 bag read as roll's event stream, through the mapping the loaded specs write.

`BagEventReader` gives what `roll_exec.mcap_log.McapEventReader` gives, the run id (the bag's
name) and then lists of events in log order, so observing, episodes, questions and reports
take a bag as they take roll's own log. `open_event_log` is the one place that tells a bag
from a roll log.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Iterator
from pathlib import Path
from types import TracebackType
from typing import Any

from roll_exec.events import Event

from .bag import Bag, BagError, Topic, log, open_bag
from .mapping import Mapper, Mapping, MissingField, TfSource

MESSAGES_PER_BATCH = 5000


class BagEventReader:
    """Reads a bag as roll's events: `run` at once, then `batches()`; use it in a `with` block.

    Only the topics the mapping reads are decoded. A message that cannot be decoded, or that
    lacks a field the mapping names, is skipped with one warning per topic naming the bag, the
    topic, the byte and what is wrong; the other messages are used.
    """

    def __init__(self, path: str | Path, mapping: Mapping | None = None, episodes: bool = False) -> None:
        self.path = Path(path)
        self.bag: Bag = open_bag(self.path)
        self.run = self.bag.name
        self.mapping = mapping if mapping is not None else Mapping.loaded()
        self.episodes: list[Any] = []  # a bag holds no recognised episodes
        self.has_episodes = False
        self._warned: set[tuple[str, str]] = set()
        self._names: dict[tuple, Event] = {}  # one event of each name, for bag_names
        self._skipped: dict[str, int] = {}

    def __enter__(self) -> BagEventReader:
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        pass  # the bag's files are open only while batches() reads them

    def batches(self) -> Iterator[list[Event]]:
        mapper = Mapper(self.mapping)
        wanted = self.mapping.topics()
        decoder = self.bag.decoder
        batch: list[Event] = []
        count = 0
        topics = self.bag.topics
        for raw in self.bag.messages(wanted):
            if raw.topic not in mapper.live:
                continue
            topic = topics[raw.topic]
            if not topic.schema:
                self._warn_once(raw.topic, "schema", f"{self.path}: topic {raw.topic}: its type {topic.type or '?'} "
                                "has no schema in the bag and none is known: its messages are not read")
                continue
            try:
                message = decoder.decode(raw.data, topic.type)
            except Exception as error:  # rosbags raises what the bytes make it raise
                self._skip(raw, topic, f"cannot be decoded with the bag's schema of {topic.type} "
                                        f"({type(error).__name__}: {error}); is it of another ROS distribution?")
                continue
            events = mapper.events(raw.topic, raw.log_time / 1e9, message)
            if mapper.errors:
                for error in mapper.errors:
                    self._skip(raw, topic, self._missing_field(error, topic) if isinstance(error, MissingField)
                               else f"the mapping's expressions fail on it ({type(error).__name__}: {error})",
                               "the terms that fail give no events of such messages, the others do")
                mapper.errors.clear()
            if events:
                batch.extend(events)
                self._note_names(events)
            count += 1
            if count >= MESSAGES_PER_BATCH:
                yield batch
                batch, count = [], 0
        if batch:
            yield batch
        _names_seen[_bag_key(self.path)] = [list(self._names.values())]
        self._report(mapper)

    def _note_names(self, events: list[Event]) -> None:
        names = self._names
        for event in events:
            kind = event[0]
            key = (kind, event[4], event[5]) if kind == "task_begin" else (kind, event[2]) if kind == "fluent" else None
            if key is not None and key not in names:
                names[key] = event

    def _skip(self, raw: Any, topic: Topic, what: str,
              consequence: str = "such messages are skipped, the others used") -> None:
        self._skipped[raw.topic] = self._skipped.get(raw.topic, 0) + 1
        where = f"the record at byte {raw.offset}" + (f" of {raw.file.name}" if raw.file != self.path else "") if raw.offset >= 0 \
            else f"log time {raw.log_time}"
        self._warn_once(raw.topic, f"skip: {what[:40]}", f"{self.path}: topic {raw.topic}, the message in {where}: {what}; "
                                           f"{consequence}")

    def _missing_field(self, missing: MissingField, topic: Topic) -> str:
        fields = [name for name in getattr(missing.message, "__dataclass_fields__", {}) if name != "__msgtype__"]
        kind = getattr(missing.message, "__msgtype__", type(missing.message).__name__)
        near = difflib.get_close_matches(missing.name, fields, n=1)
        return (f"the mapping names the field {missing.name}, which {kind} does not have (its fields: "
                f"{', '.join(fields) or 'none'})" + (f"; did you mean {near[0]}?" if near else ""))

    def _warn_once(self, topic: str, what: str, message: str) -> None:
        if (topic, what) not in self._warned:
            self._warned.add((topic, what))
            log.warning("%s", message)

    def _report(self, mapper: Mapper) -> None:
        for topic, n in self._skipped.items():
            if n > 1:
                log.warning("%s: topic %s: %d messages skipped in all", self.path, topic, n)
        for warning in mapping_warnings(self.mapping, self.bag, mapper):
            log.warning("%s", warning)


def topics_listing(topics: dict[str, Topic]) -> str:
    return ", ".join(f"{t.name} ({t.type}, {t.count})" for t in sorted(topics.values(), key=lambda t: t.name)) \
        or "none"


def mapping_warnings(mapping: Mapping, bag: Bag, mapper: Mapper) -> list[str]:
    """What the mapping names that the bag never has, and a bag that maps to no task."""
    warnings = []
    topics = bag.topics
    missing = []
    for what, topic in mapping.uses():
        if topic not in topics and not (topic == "/tf" and "/tf_static" in topics):
            near = difflib.get_close_matches(topic, sorted(topics), n=1)
            missing.append(f"{what}: {topic}" + (f" (did you mean {near[0]}?)" if near else ""))
    if missing:
        warnings.append(f"{bag.path}: the mapping reads topics the bag never has: {'; '.join(missing)} "
                        f"(its topics: {topics_listing(topics)})")
    for fluent in mapping.fluents:
        sources = getattr(fluent.source, "sources", [fluent.source])
        frames = mapper.tf.frames()
        for source in sources:
            if isinstance(source, TfSource) and not source.given and frames:
                unknown = [f for f in (source.parent, source.child) if f not in frames]
                what = (f"no frame {', '.join(unknown)}" if unknown
                        else f"frames {source.parent} and {source.child} are never connected")
                near = [n for f in unknown for n in difflib.get_close_matches(f, sorted(frames), n=1)]
                fallback = " (the next source of first_of gives it)" if len(sources) > 1 else ""
                warnings.append(f"{bag.path}: ros2_fluent({fluent.name}): tf_pose({source.parent}, {source.child}): "
                                f"{what} on /tf and /tf_static (its frames: {', '.join(sorted(frames))})"
                                + (f"; did you mean {near[0]}?" if near else "") + fallback)
    for tasks in mapping.tasks:
        unseen = tasks.unseen() if tasks.seen else []
        if unseen:
            seen = sorted(map(str, tasks.seen))
            named = "; ".join(f"{option}({value!r})" + "".join(
                f" (did you mean {near!r}?)" for near in difflib.get_close_matches(str(value), seen, n=1))
                for option, value in unseen)
            warnings.append(f"{bag.path}: ros2_tasks({tasks.topic}): status values that never occur on {tasks.topic}: "
                            f"{named} (its values: {', '.join(seen)})")
    for action in mapping.actions:
        if action.begun_without_goal:
            warnings.append(f"{bag.path}: ros2_action({action.name}): {action.begun_without_goal} goals began with no "
                            f"goal message (no {action.send_goal_topic} event and no {action.goal_topic or 'goal_topic'} "
                            "message before them): their args are missing")
    if mapper.tasks_begun == 0 and (mapping.actions or mapping.tasks or mapping.empty()):
        what = "no mapping is loaded (give --spec specs/nav2.pl, or a mapping of your own)" if mapping.empty() \
            else "the mapping gives no task"
        warnings.append(f"{bag.path}: {what}: the bag maps to no task; its topics: {topics_listing(topics)}")
    return warnings


def open_event_log(path: str | Path, episodes: bool = False) -> Any:
    """A reader of roll's events from `path`: a bag's (BagEventReader) or a roll log's (McapEventReader)."""
    from .bag import is_bag

    if is_bag(path):
        return BagEventReader(path, episodes=episodes)
    from roll_exec.mcap_log import McapEventReader

    return McapEventReader(path, episodes=episodes)


__all__ = ["BagError", "BagEventReader", "open_event_log", "topics_listing"]


# The names of the events the last pass over each bag made (kind, name): observe warns about
# the names its specs use that a log never shows, and a bag is not decoded twice for that.
_names_seen: dict[tuple[str, float], list[list[Event]]] = {}


def _bag_key(path: Path) -> tuple[str, float]:
    return (str(path.resolve()), path.stat().st_mtime)


def bag_names(path: str | Path, names: Any) -> Any:
    """`names` (roll_learn.observe.LogNames) given the names of the bag's events."""
    path = Path(path)
    seen = _names_seen.get(_bag_key(path))
    if seen is None:
        with BagEventReader(path) as reader:
            for batch in reader.batches():
                names.add(batch)
        return names
    names.add(seen[0])
    return names


def read_bag_run(path: str | Path, specs: Iterable[Path] = ()) -> Any:
    """A bag's events in memory, as roll_exec.mcap_log.read_run gives a log's, through the mapping
    of the specs loaded and of `specs` (loaded first)."""
    from roll_exec.mcap_log import RecordedRun
    from roll_exec.specs import load_spec

    for spec in specs:
        load_spec(spec)
    with BagEventReader(path) as reader:
        events = [event for batch in reader.batches() for event in batch]
        return RecordedRun(reader.run, events, None)
