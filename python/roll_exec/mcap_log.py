"""The event log as an MCAP file: batches of events as JSON messages, read back as a stream.

Every message on `/roll/events` holds a batch of events in log order (schema `roll.EventBatch`,
a JSON schema), and messages follow each other in log order. For viewers (docs/logs.md), a live
observer's recognised episodes go to `/roll/episodes` (schema `roll.Episode`, one message an
episode, stamped with its begin) and `/roll/episodes/log` (`foxglove.Log`), each task that ends
to `/roll/tasks` (`roll.Task`, stamped with its begin), and pose-valued
fluents to `/pose/<fluent>` as `foxglove.PoseInFrame`: Foxglove's schemas as the foxglove-sdk
package ships them (protobuf), so the run's pose, tasks and episodes share Foxglove's timeline.
Logs of the earlier layout, one message per event on one channel per event kind
(`/roll/task_begin`, ...), are read as well; channels the reader does not know are skipped.

Reading frames the file's records itself, so a file whose writer was killed, or that was cut
anywhere, yields every event its intact records hold, with a warning saying where the damage
starts; after damage in the middle, reading goes on at the next intact chunk, and a chunk is
decompressed only to a bounded size (MAX_CHUNK_SIZE). Only in a finished file, whose summary
says which channels each chunk indexes, are a chunk's roll messages found through the message
indexes after it (when exactly those are there and fit the chunk): the poses written for
viewers are then never read.
"""

from __future__ import annotations

import bisect
import gc
import itertools
import json
import logging
import math
import os
import struct
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path
from types import TracebackType
from typing import Annotated, Any, Literal

import msgspec
import zstandard
from lz4.frame import LZ4FrameDecompressor
from foxglove.messages import Log, LogLevel, Pose, PoseInFrame, Quaternion, Timestamp, Vector3
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import ChunkIndex, Metadata
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import Writer

from .events import Event
from .values import MAX_DEPTH, VALUE_JSON_SCHEMA_DEFS, NotDecodable, brief, from_json, to_json
from .values import shortened as _shortened

log = logging.getLogger(__name__)

EVENTS_TOPIC = "/roll/events"
EPISODES_TOPIC = "/roll/episodes"
TASKS_TOPIC = "/roll/tasks"
EPISODE_LOG_TOPIC = "/roll/episodes/log"
POSE_FRAME = "map"
# bench/bench_log.py: messages of 50 to 250 events read fastest, 1000 about 12 % slower, 5000 20 %;
# writing and the file's size hardly change.
EVENTS_PER_MESSAGE = 250

# -- the records of one event each, as JSON objects tagged by "event" ------------------------

_Time = Annotated[float, msgspec.Meta(description="simulation time, seconds")]
_TaskId = Annotated[int, msgspec.Meta(description="the task's id, unique in the run")]
_Value = Annotated[Any, msgspec.Meta(extra_json_schema={"$ref": "#/$defs/Value"})]
_Outcome = Annotated[Any, msgspec.Meta(
    description='"succeeded", "aborted", or the compound failed(class name, message)',
    extra_json_schema={"anyOf": [{"enum": ["succeeded", "aborted"]}, {"$ref": "#/$defs/Compound"}]})]


class TaskBegin(msgspec.Struct, tag="task_begin", tag_field="event", gc=False):
    """A task begins; args are its parameters, name to value."""

    t: _Time
    task: _TaskId
    parent: int | None
    kind: Literal["plan", "routine", "goal", "tag"]
    name: str
    args: dict[str, _Value]

    def event(self) -> Event:
        args = [(name, from_json(value)) for name, value in self.args.items()]
        return ("task_begin", self.t, self.task, self.parent, self.kind, self.name, args)


class TaskEnd(msgspec.Struct, tag="task_end", tag_field="event", gc=False):
    """A task ends."""

    t: _Time
    task: _TaskId
    outcome: _Outcome

    def event(self) -> Event:
        outcome = from_json(self.outcome)
        if outcome not in ("succeeded", "aborted") and not _is_failure(outcome):
            raise NotDecodable(f'an outcome is "succeeded", "aborted" or failed(class, message), not {brief(outcome)}')
        return ("task_end", self.t, self.task, outcome)


class FluentChange(msgspec.Struct, tag="fluent", tag_field="event", gc=False):
    """A fluent takes a new value."""

    t: _Time
    name: str
    value: _Value

    def event(self) -> Event:
        return ("fluent", self.t, self.name, from_json(self.value))


class LocalChange(msgspec.Struct, tag="local", tag_field="event", gc=False):
    """A local variable of a task takes a new value."""

    t: _Time
    task: _TaskId
    name: str
    value: _Value

    def event(self) -> Event:
        return ("local", self.t, self.task, self.name, from_json(self.value))


class EventBatch(msgspec.Struct, gc=False):
    """Events of a roll run in the order they happened; the messages follow each other in log order."""

    events: list[TaskBegin | TaskEnd | FluentChange | LocalChange]


def _is_failure(outcome: Any) -> bool:
    return (type(outcome) is tuple and len(outcome) == 3 and outcome[0] == "failed"
            and type(outcome[1]) is str and type(outcome[2]) is str)


_RECORD_OF = {
    "task_begin": lambda t, task, parent, kind, name, args: TaskBegin(
        t, task, parent, kind, name, {key: to_json(value) for key, value in args}),
    "task_end": lambda t, task, outcome: TaskEnd(t, task, to_json(outcome)),
    "fluent": lambda t, name, value: FluentChange(t, name, to_json(value)),
    "local": lambda t, task, name, value: LocalChange(t, task, name, to_json(value)),
}


_ENCODER = msgspec.json.Encoder()
_BATCH_DECODER = msgspec.json.Decoder(EventBatch)


def encode_event_batch(events: list[Event]) -> bytes:
    """A `roll.EventBatch` message of these events."""
    return _ENCODER.encode(EventBatch([_RECORD_OF[kind](*fields) for kind, *fields in events]))


def decode_event_batch(message: bytes | memoryview) -> list[Event]:
    """The events of a `roll.EventBatch` message; raises msgspec.DecodeError (invalid JSON, a
    missing field, a field of the wrong type) or NotDecodable (a malformed value)."""
    return [record.event() for record in _BATCH_DECODER.decode(message).events]


def event_batch_schema() -> dict[str, Any]:
    """The JSON schema of `roll.EventBatch`, from the record types above, with the batch inlined
    at the top (viewers look for the properties there)."""
    generated = msgspec.json.schema(EventBatch)
    definitions = generated["$defs"]
    batch = definitions.pop("EventBatch")
    return {"$schema": "https://json-schema.org/draft/2020-12/schema",
            **batch, "title": "roll.EventBatch",
            "$defs": {**definitions, **VALUE_JSON_SCHEMA_DEFS}}


# -- recognised episodes, for viewers --------------------------------------------------------

_Outcome3 = Annotated[Literal["succeeded", "aborted", "failed"], msgspec.Meta(description="how the activity ended")]
_EpisodeId = Annotated[int | str, msgspec.Meta(
    description="the anchored task's id, or interval@<begin> for an activity of the environment")]


class Failure(msgspec.Struct, frozen=True, gc=False):
    """The failure an activity ended with: the PlanFailure class that escaped it and its message."""

    failure_class: str = msgspec.field(name="class")
    message: str


class SubEpisode(msgspec.Struct, frozen=True, gc=False):
    """A run of a sub-automaton inside its parent's episode, with its own sub-episodes."""

    automaton: Annotated[str, msgspec.Meta(description="the sub-automaton's name in the spec")]
    task: _TaskId
    begin: _Time
    end: _Time
    outcome: _Outcome3
    failure: Failure | None
    sub_episodes: list[SubEpisode]

    @classmethod
    def of(cls, automaton: str, task: int, begin: float, end: float, outcome: Any, subs: list) -> SubEpisode:
        """From the bridge's -(Name, Id, Begin, End, Outcome, Subs)."""
        return cls(automaton, task, float(begin), float(end), *_outcome_parts(outcome),
                   [cls.of(*sub) for sub in subs])


class RecognisedEpisode(msgspec.Struct, frozen=True, gc=False):
    """An episode of a raw experience as the observer recognised it: the anchored activity's
    span, how it ended, what the experience handling did with it, and its sub-episodes."""

    run: str
    experience: Annotated[str, msgspec.Meta(description="the raw experience")]
    episode: _EpisodeId
    begin: _Time
    end: _Time
    duration: Annotated[float, msgspec.Meta(description="end - begin, seconds (for plots)")]
    outcome: _Outcome3
    failure: Failure | None
    reaction: Annotated[Literal["keep", "discard"], msgspec.Meta(
        description="what the experience handling did: a kept episode is abstracted and stored")]
    sub_episodes: list[SubEpisode]

    @classmethod
    def of(cls, run: str, experience: str, episode: int | str, begin: float, end: float, outcome: Any,
           reaction: str, subs: list) -> RecognisedEpisode:
        """From the bridge's (Id, Begin, End, Outcome, Reaction, Subs) (roll_bridge:py_new_experiences/5)."""
        return cls(run, experience, episode, float(begin), float(end), float(end) - float(begin),
                   *_outcome_parts(outcome), reaction, [SubEpisode.of(*sub) for sub in subs])

    def text(self) -> str:
        """One line for a log viewer."""
        ended = self.outcome if self.failure is None else f"failed ({self.failure.failure_class}: {self.failure.message})"
        subs = f", {len(self.sub_episodes)} sub-episodes" if self.sub_episodes else ""
        return (f"{self.experience}: episode {self.episode} {ended}, {self.reaction} "
                f"[{self.begin:.2f} s, {self.end:.2f} s]{subs}")


def _outcome_parts(outcome: Any) -> tuple[str, Failure | None]:
    if _is_failure(outcome):
        return "failed", Failure(outcome[1], outcome[2])
    return outcome, None


class TaskSpan(msgspec.Struct, frozen=True, gc=False):
    """A task of the plan that has ended: what it was, when it ran and how it ended."""

    task: _TaskId
    parent: int | None
    kind: Literal["plan", "routine", "goal", "tag"]
    name: str
    begin: _Time
    end: _Time
    duration: Annotated[float, msgspec.Meta(description="end - begin, seconds (for plots)")]
    outcome: _Outcome3
    failure: Failure | None


def task_schema() -> dict[str, Any]:
    """The JSON schema of `roll.Task`, from TaskSpan."""
    return _titled_schema(TaskSpan, "roll.Task")


_EPISODE_DECODER = msgspec.json.Decoder(RecognisedEpisode)


def encode_episode(episode: RecognisedEpisode) -> bytes:
    return _ENCODER.encode(episode)


def decode_episode(message: bytes | memoryview) -> RecognisedEpisode:
    """The episode of a `roll.Episode` message; raises msgspec.DecodeError if malformed."""
    return _EPISODE_DECODER.decode(message)


def episode_schema() -> dict[str, Any]:
    """The JSON schema of `roll.Episode`, from RecognisedEpisode."""
    return _titled_schema(RecognisedEpisode, "roll.Episode")


def _titled_schema(struct: type, title: str) -> dict[str, Any]:
    """A struct's JSON schema with the struct inlined at the top (viewers look for the
    properties there), titled with its schema name."""
    generated = msgspec.json.schema(struct)
    definitions = generated["$defs"]
    top = definitions.pop(struct.__name__)
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", **top, "title": title, "$defs": definitions}


class McapEventWriter:
    """An event sink writing an MCAP file; `close()` finishes it (call it in `finally`)."""

    def __init__(self, path: str | Path, run: str, chunk_size: int = 1024 * 1024,
                 events_per_message: int = EVENTS_PER_MESSAGE) -> None:
        self.path = Path(path)
        self.events_per_message = events_per_message
        self._file = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._file, chunk_size=chunk_size)
        self._writer.start(profile="", library="roll")
        self._writer.add_metadata("roll.run", {"run": run})
        self._file.flush()  # the header and the run id are on disk before the plan runs
        self.run = run
        self._events = self._json_channel(EVENTS_TOPIC, "roll.EventBatch", event_batch_schema())
        self._episode_channels: tuple[int, int] | None = None  # registered with the first episode
        self._tasks: int | None = None  # the /roll/tasks channel, registered with the first task that ends
        self._running: dict[int, tuple] = {}  # task → (begin, parent, kind, name) until it ends
        self._pose_channels: dict[str, int] = {}
        self._sequence = 0

    def _json_channel(self, topic: str, schema_name: str, schema: dict[str, Any]) -> int:
        schema_id = self._writer.register_schema(schema_name, SchemaEncoding.JSONSchema, json.dumps(schema).encode())
        return self._writer.register_channel(topic, MessageEncoding.JSON, schema_id)

    def _foxglove_channel(self, topic: str, message_type: Any) -> int:
        """A channel of one of Foxglove's message types, with the schema foxglove-sdk ships."""
        schema = message_type.get_schema()
        schema_id = self._writer.register_schema(schema.name, schema.encoding, schema.data)
        return self._writer.register_channel(topic, MessageEncoding.Protobuf, schema_id)

    def write_episodes(self, episodes: list[RecognisedEpisode]) -> None:
        """Logs recognised episodes of this writer's run, each stamped with its begin (published
        when recognised, after its end); ends the chunk on disk, as a batch of events does."""
        if self._episode_channels is None:
            self._episode_channels = (self._json_channel(EPISODES_TOPIC, "roll.Episode", episode_schema()),
                                      self._foxglove_channel(EPISODE_LOG_TOPIC, Log))
        episodes_channel, log_channel = self._episode_channels
        for episode in episodes:
            if episode.run != self.run:
                continue
            begin, end = _nanoseconds(episode.begin), _nanoseconds(episode.end)
            self._writer.add_message(episodes_channel, begin, encode_episode(episode), end)
            line = Log(timestamp=_timestamp(end), level=_log_level(episode), message=episode.text(),
                       name=episode.experience)
            self._writer.add_message(log_channel, end, line.encode(), end)
        self._writer.flush()
        self._file.flush()

    def write_batch(self, events: list[Event]) -> None:
        for first in range(0, len(events), self.events_per_message):
            self._write_message(events[first:first + self.events_per_message])
        # Each batch ends its chunk and hands it to the operating system: a run killed later, or
        # a plan ending the process with os._exit, loses none of it.
        self._writer.flush()
        self._file.flush()

    def _write_message(self, events: list[Event]) -> None:
        log_time = _nanoseconds(events[0][1])
        self._sequence += 1
        self._writer.add_message(self._events, log_time, encode_event_batch(events), log_time,
                                 sequence=self._sequence)
        for kind, time, *fields in events:
            if kind == "fluent":
                if _is_pose(fields[1]):
                    self._write_pose(fields[0], _nanoseconds(time), fields[1])
            elif kind == "task_begin":
                self._running[fields[0]] = (time, *fields[1:4])
            elif kind == "task_end" and fields[0] in self._running:
                self._write_task(fields[0], self._running.pop(fields[0]), time, fields[1])

    def _write_task(self, task: int, begun: tuple, end: float, outcome: Any) -> None:
        if self._tasks is None:
            self._tasks = self._json_channel(TASKS_TOPIC, "roll.Task", task_schema())
        begin, parent, kind, name = begun
        record = TaskSpan(task, parent, kind, name, begin, end, end - begin, *_outcome_parts(outcome))
        self._writer.add_message(self._tasks, _nanoseconds(begin), _ENCODER.encode(record), _nanoseconds(end))

    def _write_pose(self, fluent: str, log_time: int, pose: tuple) -> None:
        if fluent not in self._pose_channels:
            self._pose_channels[fluent] = self._foxglove_channel(f"/pose/{fluent}", PoseInFrame)
        self._writer.add_message(self._pose_channels[fluent], log_time, pose_in_frame(log_time, pose).encode(), log_time)

    def close(self) -> None:
        if self._file.closed:
            return
        try:
            self._writer.finish()
        finally:
            self._file.close()


def _nanoseconds(time: float) -> int:
    return round(time * 1e9)


def _timestamp(nanoseconds: int) -> Timestamp:
    return Timestamp(sec=nanoseconds // 1_000_000_000, nsec=nanoseconds % 1_000_000_000)


def _is_pose(value: Any) -> bool:
    return (isinstance(value, tuple) and len(value) == 4 and value[0] == "pose"
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value[1:]))


def pose_in_frame(log_time: int, pose: tuple) -> PoseInFrame:
    """The foxglove.PoseInFrame of a pose(x, y, theta) fluent at `log_time` ns: on the floor, in the map frame."""
    _, x, y, theta = pose
    return PoseInFrame(timestamp=_timestamp(log_time), frame_id=POSE_FRAME,
                       pose=Pose(position=Vector3(x=float(x), y=float(y), z=0.0),
                                 orientation=Quaternion(x=0.0, y=0.0, z=math.sin(theta / 2), w=math.cos(theta / 2))))


def _log_level(episode: RecognisedEpisode) -> LogLevel:
    if episode.outcome == "failed":
        return LogLevel.Error
    return LogLevel.Info if episode.reaction == "keep" and episode.outcome == "succeeded" else LogLevel.Warning


# -- reading ----------------------------------------------------------------------------------

_MAGIC = b"\x89MCAP0\r\n"
# Record opcodes as plain ints: comparing with the IntEnum members costs more than reading a record.
_CHANNEL, _MESSAGE, _CHUNK = int(Opcode.CHANNEL), int(Opcode.MESSAGE), int(Opcode.CHUNK)
_MESSAGE_INDEX, _CHUNK_INDEX = int(Opcode.MESSAGE_INDEX), int(Opcode.CHUNK_INDEX)
_METADATA, _DATA_END, _FOOTER_OPCODE = int(Opcode.METADATA), int(Opcode.DATA_END), int(Opcode.FOOTER)
_RECORD_HEADER = struct.Struct("<BQ")  # opcode, content length
_RECORD_HEADER_SIZE = _RECORD_HEADER.size
_CHANNEL_ID = struct.Struct("<H")  # a message's first field
_MESSAGE_HEADER_SIZE = 22  # channel id u16, sequence u32, log time u64, publish time u64
_CHUNK_HEADER = struct.Struct("<QQQII")  # start and end time, uncompressed size and CRC, compression name length
_FOOTER = struct.Struct("<BQQQI")  # opcode, length, summary start, summary offsets start, CRC
_INDEX_HEADER = struct.Struct("<HI")  # a message index's channel id and the byte length of its entries
_INDEX_ENTRY = struct.Struct("<QQ")  # log time, offset of the message in the chunk's records
# Opcode 0 is no record (MCAP reserves it): zeroed bytes read as one. Any other is a record,
# skipped unless known (MCAP says so, for records of later versions and private ones).
_OPCODES = frozenset(range(0x01, 0x100))
_CHUNK_OPCODE_BYTE = bytes([_CHUNK])
_SCAN_WINDOW = 1 << 20  # bytes read at a time when looking for the next intact chunk after damage
# A chunk whose records would take more than this decompressed is refused before it is
# decompressed (a few kilobytes of zstd can claim gigabytes). roll's writer ends a chunk past
# 1 MiB, so only a single message of hundreds of megabytes comes near it.
MAX_CHUNK_SIZE = 256 * 1024 * 1024

# The earlier layout: one event a message, the same object without its "event" tag.
_PER_EVENT_DECODERS = {f"/roll/{cls.__struct_config__.tag}": msgspec.json.Decoder(cls)
                       for cls in (TaskBegin, TaskEnd, FluentChange, LocalChange)}
_EVENT_TOPICS = {EVENTS_TOPIC, *_PER_EVENT_DECODERS}


class NotAnMcapLog(ValueError):
    """A file given as a log is not an MCAP file."""


class NoRollEvents(NotAnMcapLog):
    """An MCAP file with no roll event channel: not a log that roll wrote."""


class McapEventReader:
    """Reads a roll MCAP log as a stream: `run` at once, then `batches()` in log order.

    Memory stays that of one chunk, however long the log. Use it in a `with` block. With
    `episodes=True` it also gathers the `/roll/episodes` channel's episodes into `episodes`
    as it goes (`has_episodes` says whether the log has that channel).
    """

    def __init__(self, path: str | Path, episodes: bool = False) -> None:
        self.path = Path(path)
        self.run = "run"
        self._run_problem: str | None = "it has no roll.run metadata record"  # None once the run id is read
        self.episodes: list[RecognisedEpisode] = []
        self.has_episodes = False
        self._read_episodes = episodes
        self._episode_channels: set[int] = set()
        self._topics: dict[int, str] = {}  # channel id → roll event topic
        self._other_topics: set[str] = set()
        self._messages = 0  # roll messages seen, to name a malformed one
        self._damaged = False
        self._file = open(self.path, "rb")  # noqa: SIM115 - closed in close()
        try:
            self._size = os.fstat(self._file.fileno()).st_size
            self._check_magic()
        except BaseException:
            self._file.close()
            raise
        # With every channel known from the summary, a chunk's message indexes say where its
        # roll messages are, and the others (poses for viewers, most of a log) are never framed.
        self._indexed_channels: dict[int, frozenset[int]] = {}  # chunk offset → channels with an index
        self._chunk_starts: list[int] = []  # the offset of every chunk the summary lists, in order
        self._channels_known = self._read_summary_channels()
        if self._channels_known and not self._topics:
            self._file.close()
            raise self._no_roll_events()
        self._records = self._data_records()
        self._first_data = self._read_up_to_data()

    def __enter__(self) -> McapEventReader:
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        self._file.close()

    def batches(self) -> Iterator[list[Event]]:
        """The events, one list per chunk, in log order; raises NoRollEvents at the end of an
        undamaged file (or one with other channels) that has no roll event channel."""
        records = itertools.chain([self._first_data] if self._first_data else [], self._records)
        self._first_data = None
        chunk: tuple[int, bytes, list[bytes]] | None = None  # a chunk waits for the indexes after it
        for offset, opcode, content in records:
            if opcode == _MESSAGE_INDEX:
                if chunk is not None:
                    chunk[2].append(content)
                continue
            if chunk is not None:
                yield from self._chunk_batch(*chunk)
                chunk = None
            if opcode == _CHUNK:
                chunk = (offset, content, [])
            elif opcode == _MESSAGE:
                yield from self._events_in(offset, opcode, content)
            else:
                self._take(offset, opcode, content)
        if chunk is not None:
            yield from self._chunk_batch(*chunk)
        if not self._topics and (self._other_topics or not self._damaged):
            raise self._no_roll_events()
        self._say_if_no_run()

    def _no_roll_events(self) -> NoRollEvents:
        found = f"its channels are {', '.join(sorted(self._other_topics))}" if self._other_topics else "it has no channels"
        return NoRollEvents(f"{self.path} holds no roll events: it has no {EVENTS_TOPIC} channel ({found})")

    # File structure. Records are (offset, opcode, content); only those that matter are read.

    def _check_magic(self) -> None:
        start = self._file.read(len(_MAGIC))
        if not start or not _MAGIC.startswith(start):
            what = "it is empty" if not start else "it does not start with the MCAP magic bytes"
            raise NotAnMcapLog(f"{self.path} is not an MCAP file ({what})")
        if start != _MAGIC:
            self._damage(len(start), "the file ends inside its magic bytes")

    def _read_summary_channels(self) -> bool:
        """Takes the channels a finished file lists in its summary, so that the messages of every
        intact chunk are read even when the chunk declaring their channel is damaged; returns
        whether there was such a summary."""
        footer = self._size - len(_MAGIC) - _FOOTER.size
        if self._damaged or footer <= len(_MAGIC):
            return False
        self._file.seek(footer)
        tail = self._file.read(_FOOTER.size + len(_MAGIC))
        opcode, length, summary, _, _ = _FOOTER.unpack_from(tail)
        if tail[-len(_MAGIC):] != _MAGIC or opcode != _FOOTER_OPCODE or length != _FOOTER.size - 9 \
                or not len(_MAGIC) < summary < footer:
            return False
        self._file.seek(summary)
        records = self._file.read(footer - summary)
        try:
            for opcode, start, end in _framed(records):
                if opcode == _CHANNEL:
                    self._take(summary + start, opcode, records[start:end])
                elif opcode == _CHUNK_INDEX:
                    self._take_chunk_index(records[start:end])
        except _CutShort:
            self._chunk_starts = []
            return False  # reading the data section will say where the file is damaged
        self._chunk_starts = [start for start in self._chunk_starts if len(_MAGIC) <= start < summary]
        return True

    def _take_chunk_index(self, content: bytes) -> None:
        """Which channels have a message index after the chunk a chunk index is of."""
        try:
            index = ChunkIndex.read(ReadDataStream(BytesIO(content)))
        except (ValueError, struct.error, UnicodeDecodeError, McapError, EOFError):
            return  # that chunk is then read record by record
        self._indexed_channels[index.chunk_start_offset] = frozenset(index.message_index_offsets)
        bisect.insort(self._chunk_starts, index.chunk_start_offset)

    def _read_up_to_data(self) -> tuple[int, int, bytes] | None:
        """Reads the records before the first message, the run's metadata among them."""
        for offset, opcode, content in self._records:
            if opcode in (_CHUNK, _MESSAGE):
                return offset, opcode, content
            self._take(offset, opcode, content)
        return None

    def _data_records(self) -> Iterator[tuple[int, int, bytes]]:
        """The data section's records of interest, a chunk's as its records decompressed; the
        summary after it is only framed, so that a file cut inside it is reported too. After
        damage, reading goes on at the next intact chunk (see _resume_after)."""
        if self._damaged:
            return
        offset, in_summary = len(_MAGIC), False
        while True:
            self._file.seek(offset)
            header = self._file.read(_RECORD_HEADER_SIZE)
            if not header:
                self._damage(offset, "the file ends before its footer (its writer did not finish)")
                return
            if len(header) < _RECORD_HEADER_SIZE:
                problem = "a record header is cut short by the end of the file"
            else:
                opcode, length = _RECORD_HEADER.unpack(header)
                end = offset + _RECORD_HEADER_SIZE + length
                problem = self._framing_problem(offset, opcode, length, end)
            if problem is None and opcode == _FOOTER_OPCODE:
                self._check_file_end(end)
                return
            if problem is None and opcode == _CHUNK and not in_summary:
                data, problem = self._read_chunk(offset, length)
                if problem is None:
                    yield offset, opcode, data
                    offset = end
                    continue
                problem = f"the chunk there cannot be read: {problem}"
            if problem is not None:
                offset = self._resume_after(offset, problem, in_summary)
                if offset is None:
                    return
                continue
            in_summary = in_summary or opcode == _DATA_END
            if not in_summary and opcode in (_MESSAGE, _CHANNEL, _METADATA, _MESSAGE_INDEX):
                yield offset, opcode, self._file.read(length)
            offset = end

    def _framing_problem(self, offset: int, opcode: int, length: int, end: int) -> str | None:
        """What is wrong with a record header at `offset`, if anything."""
        if opcode not in _OPCODES:
            return f"no record starts there (opcode {opcode:#04x})"
        if end > self._size:
            return (f"a record of {length} bytes (opcode {opcode:#04x}) is cut short by the end of the file "
                    f"at byte {self._size}")
        listed = self._next_listed_chunk(offset)
        if listed is not None and listed < end:
            return f"a record of {length} bytes (opcode {opcode:#04x}) runs over the chunk at byte {listed}"
        return None

    def _read_chunk(self, offset: int, length: int) -> tuple[bytes, str | None]:
        """The records of the chunk at `offset` (the file positioned after its header), or why not."""
        try:
            return _chunk_records(self._file.read(length)), None
        # lz4 raises RuntimeError for data that is no lz4 frame
        except (ValueError, struct.error, UnicodeDecodeError, zstandard.ZstdError, RuntimeError) as error:
            return b"", _shortened(str(error))
        except MemoryError:
            return b"", f"its {length} bytes do not fit in memory"

    def _resume_after(self, offset: int, problem: str, in_summary: bool) -> int | None:
        """Says where the damage at `offset` ends: at the next intact chunk, which the summary's
        chunk index lists or a scan finds (a chunk record whose lengths agree and whose records
        match their CRC); returns that chunk's offset, None when none follows."""
        resume = None if in_summary else self._next_intact_chunk(offset)
        if resume is None:
            self._damage(offset, problem)
        else:
            self._damaged = True
            log.warning("%s is damaged from byte %d to byte %d: %s; reading goes on at the chunk at byte %d",
                        self.path, offset, resume, problem, resume)
        return resume

    def _next_listed_chunk(self, offset: int) -> int | None:
        position = bisect.bisect_right(self._chunk_starts, offset)
        return self._chunk_starts[position] if position < len(self._chunk_starts) else None

    def _next_intact_chunk(self, offset: int) -> int | None:
        if self._chunk_starts:  # a finished file's summary lists every chunk
            candidates: Iterator[int] = iter(self._chunk_starts[bisect.bisect_right(self._chunk_starts, offset):])
        else:
            candidates = self._chunk_opcodes_after(offset)
        return next((start for start in candidates if self._is_intact_chunk(start)), None)

    def _chunk_opcodes_after(self, offset: int) -> Iterator[int]:
        """Every position after `offset` holding the chunk opcode, in order."""
        window_start = offset + 1
        while window_start < self._size:
            self._file.seek(window_start)
            window = self._file.read(_SCAN_WINDOW)
            found = window.find(_CHUNK_OPCODE_BYTE)
            while found != -1:
                yield window_start + found
                found = window.find(_CHUNK_OPCODE_BYTE, found + 1)
            window_start += len(window)

    def _is_intact_chunk(self, start: int) -> bool:
        self._file.seek(start)
        head = self._file.read(_RECORD_HEADER_SIZE + _CHUNK_HEADER.size)
        if len(head) < _RECORD_HEADER_SIZE + _CHUNK_HEADER.size:
            return False
        opcode, length = _RECORD_HEADER.unpack_from(head)
        _, _, size, _, name_length = _CHUNK_HEADER.unpack_from(head, _RECORD_HEADER_SIZE)
        if opcode != _CHUNK or start + _RECORD_HEADER_SIZE + length > self._size or size > MAX_CHUNK_SIZE \
                or name_length > 16 or length < _CHUNK_HEADER.size + name_length + 8:
            return False
        self._file.seek(start + _RECORD_HEADER_SIZE + _CHUNK_HEADER.size + name_length)
        (records_length,) = struct.unpack("<Q", self._file.read(8))
        if _CHUNK_HEADER.size + name_length + 8 + records_length != length:
            return False
        self._file.seek(start + _RECORD_HEADER_SIZE)
        return self._read_chunk(start, length)[1] is None

    def _check_file_end(self, end: int) -> None:
        """The magic bytes after the footer end the file: say so of anything missing or after them."""
        self._file.seek(end)
        if self._file.read(len(_MAGIC)) != _MAGIC:
            self._damage(end, "the magic bytes that close the file are missing or cut short")
        elif end + len(_MAGIC) < self._size:
            log.warning("%s has %d bytes after its end (the magic bytes closing it at byte %d): they are not read",
                        self.path, self._size - end - len(_MAGIC), end)

    def _damage(self, offset: int, what: str) -> None:
        self._damaged = True
        log.warning("%s is damaged at byte %d: %s; every event before it was read", self.path, offset, what)

    def _take(self, offset: int, opcode: int, content: bytes) -> None:
        try:
            if opcode == _CHANNEL:
                self._add_channel(content)
            elif opcode == _METADATA:
                metadata = Metadata.read(ReadDataStream(BytesIO(content)))
                if metadata.name == "roll.run":
                    self._take_run(metadata.metadata)
        except (ValueError, struct.error, UnicodeDecodeError, McapError) as error:
            log.warning("%s: the record at byte %d is malformed and skipped: %s", self.path, offset, error)

    def _take_run(self, metadata: dict[str, str]) -> None:
        run = metadata.get("run")
        if run:
            self.run, self._run_problem = run, None
        elif self._run_problem is not None:
            held = ", ".join(_shortened(repr(key), 40) for key in metadata) or "nothing"
            self._run_problem = f'its roll.run metadata has no "run" key, or an empty one (it holds {held})'

    def _say_if_no_run(self) -> None:
        """A log without its run id is observed as run `run`: said once the log was read."""
        if self._run_problem is not None and self._topics:
            log.warning("%s records no run id: %s; a roll log holds the metadata record roll.run {\"run\": ID}. "
                        "Its events are taken as run %r", self.path, self._run_problem, self.run)

    def _add_channel(self, content: bytes) -> None:
        channel, _, topic_length = struct.unpack_from("<HHI", content)
        topic = content[8:8 + topic_length].decode()
        if topic in _EVENT_TOPICS:
            self._topics[channel] = topic
            return
        self._other_topics.add(topic)
        if topic == EPISODES_TOPIC:
            self.has_episodes = True
            if self._read_episodes:
                self._episode_channels.add(channel)

    # Events.

    def _events_in(self, offset: int, opcode: int, content: bytes) -> Iterator[list[Event]]:
        events = self._message_events(content, 0, len(content), offset)
        if events:
            yield events

    def _chunk_batch(self, offset: int, content: bytes, indexes: list[bytes]) -> Iterator[list[Event]]:
        events = self._chunk_events(offset, content, indexes)
        if events:
            yield events

    def _chunk_events(self, offset: int, data: bytes, indexes: list[bytes] = ()) -> list[Event]:
        """The events of a chunk's records (decompressed and checked by _data_records)."""
        positions = self._indexed_positions(offset, data, indexes) if self._channels_known else None
        if positions is not None:
            events: list[Event] = []
            for start, end in positions:
                events += self._message_events(data, start, end, offset)
            return events
        return self._framed_events(offset, data)

    def _indexed_positions(self, offset: int, data: bytes, indexes: list[bytes]) -> list[tuple[int, int]] | None:
        """(start, end) of the content of each roll message in the chunk's records, in their
        order, from the chunk's message indexes; None unless the summary's chunk index says
        which channels have one and exactly those follow the chunk, each fitting the records
        (the records are then read one by one, as without indexes). A chunk index naming no
        message index says the chunk has none (the MCAP specification: "an empty map indicates
        no message indexing is available"), not that it holds no messages."""
        wanted = self._topics.keys() | self._episode_channels
        expected = self._indexed_channels.get(offset)
        if not expected:
            return None
        positions, seen = set(), []
        try:
            for index in indexes:
                channel, length = _INDEX_HEADER.unpack_from(index)
                seen.append(channel)
                if channel not in wanted:
                    continue
                entries = index[_INDEX_HEADER.size:_INDEX_HEADER.size + length]
                for _, position in _INDEX_ENTRY.iter_unpack(entries):
                    opcode, size = _RECORD_HEADER.unpack_from(data, position)
                    start = position + _RECORD_HEADER_SIZE
                    if opcode != _MESSAGE or start + size > len(data) or size < _MESSAGE_HEADER_SIZE \
                            or _CHANNEL_ID.unpack_from(data, start)[0] != channel:
                        return None
                    positions.add((start, start + size))
        except (struct.error, OverflowError):  # an entry's offset beyond the records, or beyond any size
            return None
        if len(seen) != len(set(seen)) or set(seen) != expected:
            return None
        return sorted(positions)

    def _framed_events(self, offset: int, data: bytes) -> list[Event]:
        events: list[Event] = []
        try:
            for opcode, start, end in _framed(data):
                if opcode == _MESSAGE:
                    events += self._message_events(data, start, end, offset)
                elif opcode == _CHANNEL:
                    self._take(offset, opcode, data[start:end])
        except _CutShort as cut:
            self._damaged = True
            log.warning("%s: the chunk at byte %d is damaged at byte %d of its records: %s; the rest of it is skipped",
                        self.path, offset, cut.position, cut.what)
        return events

    def _take_episode(self, data: bytes, start: int, end: int, offset: int) -> None:
        try:
            self.episodes.append(decode_episode(memoryview(data)[start + _MESSAGE_HEADER_SIZE:end]))
        except (msgspec.DecodeError, RecursionError) as error:
            log.warning("%s: an episode message (%s, in the record at byte %d) is malformed and skipped: %s",
                        self.path, EPISODES_TOPIC, offset, _decoding_error(error))

    def _message_events(self, data: bytes, start: int, end: int, offset: int) -> list[Event]:
        """The events of the message record at data[start:end]; an episode message is taken
        aside, and any other (most are poses for viewers) skipped before any other work."""
        if end - start < _MESSAGE_HEADER_SIZE:
            return []
        channel = _CHANNEL_ID.unpack_from(data, start)[0]
        topic = self._topics.get(channel)
        if topic is None:
            if channel in self._episode_channels:
                self._take_episode(data, start, end, offset)
            return []
        self._messages += 1
        payload = memoryview(data)[start + _MESSAGE_HEADER_SIZE:end]
        try:
            if topic == EVENTS_TOPIC:
                return decode_event_batch(payload)
            return [_PER_EVENT_DECODERS[topic].decode(payload).event()]
        except (msgspec.DecodeError, NotDecodable, RecursionError) as error:
            log.warning("%s: message %d of the log (%s, in the record at byte %d) is malformed and skipped: %s",
                        self.path, self._messages, topic, offset, _decoding_error(error))
            return []


class _CutShort(ValueError):
    def __init__(self, position: int, what: str) -> None:
        super().__init__(f"at byte {position}: {what}")
        self.position, self.what = position, what


def _framed(data: bytes) -> Iterator[tuple[int, int, int]]:
    """(opcode, start, end) of each record in a run of records held in memory."""
    position, size = 0, len(data)
    while position < size:
        if position + _RECORD_HEADER_SIZE > size:
            raise _CutShort(position, "a record header is cut short")
        opcode, length = _RECORD_HEADER.unpack_from(data, position)
        start = position + _RECORD_HEADER_SIZE
        position = start + length
        if position > size:
            raise _CutShort(start - _RECORD_HEADER_SIZE, f"a record of {length} bytes is cut short")
        yield opcode, start, position


def _chunk_records(content: bytes) -> bytes:
    """The records a chunk holds, decompressed and checked against its CRC; raises ValueError
    for a chunk whose records would be larger than MAX_CHUNK_SIZE, or than it declares, before
    they are decompressed."""
    if len(content) < _CHUNK_HEADER.size + 8:
        raise ValueError(f"it is {len(content)} bytes long, shorter than a chunk's header")
    _, _, size, crc, name_length = _CHUNK_HEADER.unpack_from(content)
    start = _CHUNK_HEADER.size + name_length + 8
    if start > len(content):
        raise ValueError(f"its compression's name of {name_length} bytes runs past its end")
    compression = content[_CHUNK_HEADER.size:_CHUNK_HEADER.size + name_length].decode()
    (length,) = struct.unpack_from("<Q", content, start - 8)
    compressed = content[start:start + length]
    if len(compressed) != length:
        raise ValueError("its records are cut short")
    if size > MAX_CHUNK_SIZE:
        raise ValueError(f"its records would take {size} bytes decompressed, more than the {MAX_CHUNK_SIZE} "
                         "a chunk may hold")
    if compression == "zstd":
        data = _zstd_records(compressed, size)
    elif compression == "lz4":
        data = _lz4_records(compressed, size)
    elif compression == "":
        data = compressed
    else:
        raise ValueError(f"its compression {_shortened(repr(compression))} is not supported (zstd, lz4 or none)")
    if len(data) != size:
        raise ValueError(f"its records are {len(data)} bytes decompressed, not the {size} it declares")
    if crc and zlib.crc32(data) != crc:
        raise ValueError("its CRC does not match its records")
    return data


def _zstd_records(compressed: bytes, size: int) -> bytes:
    # A frame that states its own size is decompressed to that size whatever the limit given,
    # so that size is checked first.
    stated = zstandard.frame_content_size(compressed)
    if stated > size:
        raise ValueError(f"its records decompress to {stated} bytes, more than the {size} it declares")
    return zstandard.ZstdDecompressor().decompress(compressed, max_output_size=size)


def _lz4_records(compressed: bytes, size: int) -> bytes:
    decompressor = LZ4FrameDecompressor()
    data = decompressor.decompress(compressed, max_length=size)
    if not decompressor.eof:
        raise ValueError(f"its records are cut short, or decompress to more than the {size} bytes it declares")
    return data


def _decoding_error(error: Exception) -> str:
    if isinstance(error, RecursionError):  # msgspec's own decoding recursed as deep as Python allows
        return f"its JSON nests arrays and objects far more than {MAX_DEPTH} deep, more than roll reads"
    return _shortened(str(error))


def read_events(path: str | Path) -> tuple[str, list[Event]]:
    """The run id and the events of an MCAP log, in their original order, all in memory
    (`McapEventReader` reads them as a stream)."""
    with McapEventReader(path) as reader, _collector_paused():
        events = [event for batch in reader.batches() for event in batch]
        return reader.run, events


@dataclass(frozen=True)
class RecordedRun:
    """What a log holds: its run id, its events in order, and the episodes its observer
    recognised (None when the log has no /roll/episodes channel), in the order written."""

    run: str
    events: list[Event]
    episodes: list[RecognisedEpisode] | None


def read_run(path: str | Path) -> RecordedRun:
    """Events and recognised episodes of an MCAP log, all in memory, in one pass."""
    with McapEventReader(path, episodes=True) as reader, _collector_paused():
        events = [event for batch in reader.batches() for event in batch]
        return RecordedRun(reader.run, events, reader.episodes if reader.has_episodes else None)


@contextmanager
def _collector_paused() -> Iterator[None]:
    # Every few hundred new tuples the cyclic garbage collector runs, and now and then over
    # everything built so far: holding a million events makes reading them several times
    # slower. Events hold no reference cycles, so it would find nothing.
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()
