"""The event log as an MCAP file: one JSON channel per event kind, loadable back as events.

Every event is one message; its MCAP sequence number is its position in the log, so reading
back restores the exact order even where events share a time stamp. Pose-valued fluents are
also written as `foxglove.PoseInFrame`, so the run can be watched in Foxglove.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Metadata
from mcap.stream_reader import StreamReader
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import Writer

from .events import Event
from .values import from_json, to_json

log = logging.getLogger(__name__)

_VALUE = {"description": "a value; compounds are {functor, args}"}
_NUMBER = {"type": "number"}
_TASK_ID = {"type": "integer"}

# Event kind → (topic, schema name, field names after the time, JSON schema of those fields).
_KINDS: dict[str, tuple[str, str, list[str], dict[str, Any]]] = {
    "task_begin": (
        "/roll/task_begin",
        "roll.TaskBegin",
        ["task", "parent", "kind", "name", "args"],
        {
            "task": _TASK_ID,
            "parent": {"type": ["integer", "null"]},
            "kind": {"type": "string", "enum": ["plan", "routine", "goal", "tag"]},
            "name": {"type": "string"},
            "args": {"type": "object", "additionalProperties": _VALUE},
        },
    ),
    "task_end": (
        "/roll/task_end",
        "roll.TaskEnd",
        ["task", "outcome"],
        {"task": _TASK_ID, "outcome": {"description": "succeeded, aborted or {functor: failed, args: [class, message]}"}},
    ),
    "fluent": ("/roll/fluent", "roll.FluentChange", ["name", "value"], {"name": {"type": "string"}, "value": _VALUE}),
    "local": (
        "/roll/local",
        "roll.LocalChange",
        ["task", "name", "value"],
        {"task": _TASK_ID, "name": {"type": "string"}, "value": _VALUE},
    ),
}
_TOPIC_KIND = {topic: kind for kind, (topic, _, _, _) in _KINDS.items()}

_POSE_IN_FRAME_SCHEMA = {
    "type": "object",
    "properties": {
        "timestamp": {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
        "frame_id": {"type": "string"},
        "pose": {"type": "object"},
    },
}


def _schema(fields: dict[str, Any]) -> bytes:
    properties = {"t": {"type": "number", "description": "simulation time, seconds"}, **fields}
    return json.dumps({"type": "object", "properties": properties}).encode()


class McapEventWriter:
    """An event sink writing an MCAP file; `close()` finishes it (call it in `finally`)."""

    def __init__(self, path: str | Path, run: str, chunk_size: int = 1024 * 1024) -> None:
        self.path = Path(path)
        self._file = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._file, chunk_size=chunk_size)
        self._writer.start(profile="", library="roll")
        self._writer.add_metadata("roll.run", {"run": run})
        self._channels = {kind: self._channel(topic, name, _schema(fields))
                          for kind, (topic, name, _, fields) in _KINDS.items()}
        self._pose_channels: dict[str, int] = {}
        self._sequence = 0

    def _channel(self, topic: str, schema_name: str, schema: bytes) -> int:
        schema_id = self._writer.register_schema(schema_name, SchemaEncoding.JSONSchema, schema)
        return self._writer.register_channel(topic, MessageEncoding.JSON, schema_id)

    def write_batch(self, events: list[Event]) -> None:
        for event in events:
            self._write(event)
        # Each batch ends its chunk on disk: a run killed later loses none of it.
        self._writer.flush()

    def _write(self, event: Event) -> None:
        kind, time, *fields = event
        _, _, names, _ = _KINDS[kind]
        message: dict[str, Any] = {"t": time}
        for name, value in zip(names, fields, strict=True):
            message[name] = {k: to_json(v) for k, v in value} if name == "args" else to_json(value)
        log_time = round(time * 1e9)
        self._sequence += 1
        self._writer.add_message(self._channels[kind], log_time, json.dumps(message).encode(),
                                 log_time, sequence=self._sequence)
        if kind == "fluent" and _is_pose(fields[1]):
            self._write_pose(fields[0], log_time, fields[1])

    def _write_pose(self, fluent: str, log_time: int, pose: tuple) -> None:
        if fluent not in self._pose_channels:
            self._pose_channels[fluent] = self._channel(
                f"/pose/{fluent}", "foxglove.PoseInFrame", json.dumps(_POSE_IN_FRAME_SCHEMA).encode())
        _, x, y, theta = pose
        message = {
            "timestamp": {"sec": log_time // 1_000_000_000, "nsec": log_time % 1_000_000_000},
            "frame_id": "map",
            "pose": {"position": {"x": x, "y": y, "z": 0.0},
                     "orientation": _yaw_quaternion(theta)},
        }
        self._writer.add_message(self._pose_channels[fluent], log_time, json.dumps(message).encode(), log_time)

    def close(self) -> None:
        if self._file.closed:
            return
        try:
            self._writer.finish()
        finally:
            self._file.close()


def _is_pose(value: Any) -> bool:
    return isinstance(value, tuple) and len(value) == 4 and value[0] == "pose"


def _yaw_quaternion(theta: float) -> dict[str, float]:
    return {"x": 0.0, "y": 0.0, "z": math.sin(theta / 2), "w": math.cos(theta / 2)}


_MAGIC = b"\x89MCAP0\r\n"


class NotAnMcapLog(ValueError):
    """A file given as a log is not an MCAP file."""


def read_events(path: str | Path) -> tuple[str, list[Event]]:
    """The run id and the events of an MCAP log, in their original order.

    A file whose writer was killed has no summary; then every complete chunk is read.
    """
    path = Path(path)
    with open(path, "rb") as stream:
        if stream.read(len(_MAGIC)) != _MAGIC:
            raise NotAnMcapLog(f"{path} is not an MCAP file (it does not start with the MCAP magic bytes)")
        stream.seek(0)
        try:
            reader = make_reader(stream)
            run = _run_of(reader.iter_metadata())
            records = [(channel, message) for _, channel, message in reader.iter_messages(log_time_order=False)]
        except (McapError, ValueError, EOFError, AssertionError):
            log.warning("%s is incomplete (its writer did not finish); reading what it holds", path)
            stream.seek(0)
            run, records = _read_incomplete(stream)
    events = [_event(channel.topic, message) for channel, message in records if channel.topic in _TOPIC_KIND]
    order = sorted(range(len(events)), key=lambda i: events[i][0])
    return run, [events[i][1] for i in order]


def _run_of(metadata: Iterator[Any]) -> str:
    for record in metadata:
        if record.name == "roll.run":
            return record.metadata["run"]
    return "run"


def _read_incomplete(stream: Any) -> tuple[str, list[tuple[Channel, Message]]]:
    run, channels, records = "run", {}, []
    try:
        for record in StreamReader(stream, skip_magic=False).records:
            if isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message):
                records.append((channels[record.channel_id], record))
            elif isinstance(record, Metadata) and record.name == "roll.run":
                run = record.metadata["run"]
    except (McapError, ValueError, EOFError, AssertionError, KeyError) as error:
        log.warning("stopped at a damaged record: %s", error)
    return run, records


def _event(topic: str, message: Message) -> tuple[int, Event]:
    kind = _TOPIC_KIND[topic]
    _, _, names, _ = _KINDS[kind]
    data = json.loads(message.data)
    fields = [[(k, from_json(v)) for k, v in data[name].items()] if name == "args"
              else from_json(data[name]) for name in names]
    return message.sequence, (kind, data["t"], *fields)
