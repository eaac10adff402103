"""The MCAP event log: writing and reading N events in the batch layout roll writes, beside the
per-event layout it wrote before (the baseline), and the encodings weighed for the batches.

    python bench/bench_log.py [events]        (default 1,000,000; about 100 s on 2 cores)

The events mirror the demo's log: per control period of 0.05 s a pose fluent and, two times in
three, the 8 arm joint angles as a list; now and then a boolean fluent, a routine with
arguments (full-precision poses), a local variable and the routine's end. Every figure is
measured in this run, the baseline too. Reading means from the file to the event tuples the
executor produces. The alternatives are timed on a tenth of the events, without MCAP; orjson
is among them when it is installed (it is no dependency of roll).
"""

from __future__ import annotations

import gc
import json
import math
import random
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

import msgspec
from mcap.reader import make_reader
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import Writer
from targets import figure, peak_rss_mb

from roll_exec.mcap_log import (EVENTS_PER_MESSAGE, McapEventReader, McapEventWriter, decode_event_batch,
                                encode_event_batch, read_events)
from roll_exec.values import from_json, to_json

try:
    import orjson
except ImportError:  # only a contender here, not a dependency of roll
    orjson = None

BATCH = 5000  # the EventLog's batch size


def demo_like_events(count: int, seed: int = 7) -> list[tuple]:
    rng = random.Random(seed)
    events: list[tuple] = []
    x, y, theta, joints, task = 2.2, -1.6, -1.5708, [0.0, -1.35, 2.8, 0.121] * 2, 1
    tick = 0
    while len(events) < count:
        t = round(tick * 0.05, 2)
        x, y = round(x + rng.uniform(-0.02, 0.02), 4), round(y + rng.uniform(-0.02, 0.02), 4)
        theta = round(theta + rng.uniform(-0.01, 0.01), 4)
        events.append(("fluent", t, "robot_pose", ("pose", x, y, theta)))
        if tick % 3:
            joints = [round(angle + rng.uniform(-0.01, 0.01), 3) for angle in joints]
            events.append(("fluent", t, "arm_joints", joints))
        if tick % 60 == 0:
            events.append(("fluent", t, "person_in_path", rng.random() < 0.5))
        if tick % 40 == 0:
            task += 1
            goal = ("pose", rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-3.14, 3.14))
            events.append(("task_begin", t, task, 1, "routine", "go2pose", [("goal", goal), ("arm", "left")]))
            events.append(("local", t, task, "object_pose", ("pose", rng.random(), rng.random(), rng.random())))
        if tick % 40 == 39:
            outcome = ("failed", "Slipped", "on a wet floor") if tick % 400 == 39 else "succeeded"
            events.append(("task_end", t, task, outcome))
        tick += 1
    return events[:count]


def timed(action: Callable[[], Any]) -> tuple[float, Any]:
    start = time.perf_counter()
    result = action()
    return time.perf_counter() - start, result


def rate(count: int, seconds: float) -> str:
    return f"{count / seconds:,.0f} events/s ({seconds:.2f} s)"


# -- the baseline: the per-event layout roll wrote before, with its reader ----------------------

_PER_EVENT_FIELDS = {"task_begin": ["task", "parent", "kind", "name", "args"], "task_end": ["task", "outcome"],
                     "fluent": ["name", "value"], "local": ["task", "name", "value"]}


def write_per_event(path: Path, events: list[tuple]) -> None:
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="", library="roll")
        writer.add_metadata("roll.run", {"run": "bench"})
        channels = {}
        for kind in _PER_EVENT_FIELDS:
            schema = writer.register_schema(f"roll.{kind}", SchemaEncoding.JSONSchema, b"{}")
            channels[kind] = writer.register_channel(f"/roll/{kind}", MessageEncoding.JSON, schema)
        schema = writer.register_schema("foxglove.PoseInFrame", SchemaEncoding.JSONSchema, b"{}")
        pose_channel = writer.register_channel("/pose/robot_pose", MessageEncoding.JSON, schema)
        for sequence, (kind, t, *fields) in enumerate(events, 1):
            message: dict[str, Any] = {"t": t}
            for name, value in zip(_PER_EVENT_FIELDS[kind], fields, strict=True):
                message[name] = {k: to_json(v) for k, v in value} if name == "args" else to_json(value)
            log_time = round(t * 1e9)
            writer.add_message(channels[kind], log_time, json.dumps(message).encode(), log_time, sequence=sequence)
            if kind == "fluent" and isinstance(fields[1], tuple):
                _, px, py, yaw = fields[1]
                pose = {"timestamp": {"sec": log_time // 10**9, "nsec": log_time % 10**9}, "frame_id": "map",
                        "pose": {"position": {"x": px, "y": py, "z": 0.0},
                                 "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2), "w": math.cos(yaw / 2)}}}
                writer.add_message(pose_channel, log_time, json.dumps(pose).encode(), log_time)
            if sequence % BATCH == 0:
                writer.flush()
        writer.finish()


def read_per_event(path: Path) -> list[tuple]:
    """The reader of the per-event layout as it was: every message through the mcap library."""
    keyed = []
    with open(path, "rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages(log_time_order=False):
            kind = channel.topic.removeprefix("/roll/")
            if kind not in _PER_EVENT_FIELDS:
                continue
            data = json.loads(message.data)
            fields = [[(k, from_json(v)) for k, v in data[name].items()] if name == "args" else from_json(data[name])
                      for name in _PER_EVENT_FIELDS[kind]]
            keyed.append((message.sequence, (kind, data["t"], *fields)))
    keyed.sort(key=lambda item: item[0])
    return [event for _, event in keyed]


# -- the alternatives: layouts, compound forms, JSON libraries -----------------------------------

def compound_single_key(value: Any) -> Any:
    """The compound form weighed against {"functor", "args"}: {"pose": [x, y, theta]}, with
    the same shortcut for flat values as roll_exec.values."""
    if type(value) is tuple:
        args = value[1:]
        return {value[0]: args if _flat(args) else [compound_single_key(arg) for arg in args]}
    if type(value) is list:
        return value if _flat(value) else [compound_single_key(item) for item in value]
    return value


def from_single_key(value: Any) -> Any:
    if type(value) is dict:
        ((functor, args),) = value.items()
        return (functor, *args) if _flat(args) else (functor, *[from_single_key(arg) for arg in args])
    if type(value) is list:
        return value if _flat(value) else [from_single_key(item) for item in value]
    return value


_SCALARS = frozenset({str, int, float, bool, type(None)})


def _flat(items: tuple | list) -> bool:
    return _SCALARS.issuperset(map(type, items))


def as_objects(events: list[tuple], encode_value: Callable[[Any], Any]) -> list[dict]:
    objects = []
    for kind, t, *fields in events:
        item: dict[str, Any] = {"event": kind, "t": t}
        for name, value in zip(_PER_EVENT_FIELDS[kind], fields, strict=True):
            item[name] = {k: encode_value(v) for k, v in value} if name == "args" else encode_value(value)
        objects.append(item)
    return objects


def as_arrays(events: list[tuple], encode_value: Callable[[Any], Any]) -> list[list]:
    arrays = []
    for kind, t, *fields in events:
        if kind == "task_begin":
            *head, args = fields
            arrays.append([kind, t, *head, {k: encode_value(v) for k, v in args}])
        else:
            arrays.append([kind, t, *fields[:-1], encode_value(fields[-1])])
    return arrays


def _check(condition: bool) -> None:
    if not condition:
        raise ValueError("malformed event")


def from_objects(items: list[dict], decode_value: Callable[[Any], Any]) -> list[tuple]:
    """Untyped decoding checks the fields in Python, as typed decoding does in C."""
    events = []
    for item in items:
        kind, t = item["event"], item["t"]
        _check(type(t) is float)
        if kind == "fluent":
            _check(type(item["name"]) is str)
            events.append(("fluent", t, item["name"], decode_value(item["value"])))
        elif kind == "local":
            _check(type(item["task"]) is int and type(item["name"]) is str)
            events.append(("local", t, item["task"], item["name"], decode_value(item["value"])))
        elif kind == "task_end":
            _check(type(item["task"]) is int)
            events.append(("task_end", t, item["task"], decode_value(item["outcome"])))
        else:
            _check(type(item["task"]) is int and type(item["name"]) is str and type(item["args"]) is dict)
            events.append(("task_begin", t, item["task"], item["parent"], item["kind"], item["name"],
                           [(k, decode_value(v)) for k, v in item["args"].items()]))
    return events


def from_arrays(items: list[list], decode_value: Callable[[Any], Any]) -> list[tuple]:
    events = []
    for item in items:
        kind, t = item[0], item[1]
        _check(type(t) is float)
        if kind == "task_begin":
            _, _, task, parent, task_kind, name, args = item
            _check(type(task) is int and type(name) is str and type(args) is dict)
            events.append((kind, t, task, parent, task_kind, name, [(k, decode_value(v)) for k, v in args.items()]))
        else:
            _check(type(item[2]) is (str if kind == "fluent" else int) and (kind != "local" or type(item[3]) is str))
            events.append((*item[:-1], decode_value(item[-1])))
    return events


class _ArrayBegin(msgspec.Struct, array_like=True, tag="task_begin", gc=False):
    t: float
    task: int
    parent: int | None
    kind: Literal["plan", "routine", "goal", "tag"]
    name: str
    args: dict[str, Any]


class _ArrayEnd(msgspec.Struct, array_like=True, tag="task_end", gc=False):
    t: float
    task: int
    outcome: Any


class _ArrayFluent(msgspec.Struct, array_like=True, tag="fluent", gc=False):
    t: float
    name: str
    value: Any


class _ArrayLocal(msgspec.Struct, array_like=True, tag="local", gc=False):
    t: float
    task: int
    name: str
    value: Any


class _ArrayBatch(msgspec.Struct, gc=False):
    events: list[_ArrayBegin | _ArrayEnd | _ArrayFluent | _ArrayLocal]


def from_array_structs(batch: _ArrayBatch) -> list[tuple]:
    events = []
    for item in batch.events:
        kind = type(item)
        if kind is _ArrayFluent:
            events.append(("fluent", item.t, item.name, from_json(item.value)))
        elif kind is _ArrayLocal:
            events.append(("local", item.t, item.task, item.name, from_json(item.value)))
        elif kind is _ArrayEnd:
            events.append(("task_end", item.t, item.task, from_json(item.outcome)))
        else:
            events.append(("task_begin", item.t, item.task, item.parent, item.kind, item.name,
                           [(k, from_json(v)) for k, v in item.args.items()]))
    return events


def alternatives() -> dict[str, tuple[Callable[[list[tuple]], bytes], Callable[[bytes], list[tuple]]]]:
    """Each contender: (events → message bytes, message bytes → events)."""
    libraries: dict[str, tuple[Callable[[Any], bytes], Callable[[bytes], Any]]] = {
        "stdlib json": (lambda data: json.dumps(data).encode(), json.loads),
        "msgspec untyped": (msgspec.json.encode, msgspec.json.decode),
    }
    if orjson is not None:
        libraries["orjson"] = (orjson.dumps, orjson.loads)
    contenders = {}
    for library, (dumps, loads) in libraries.items():
        for form, encode_value, decode_value in (("functor/args", to_json, from_json),
                                                 ("single key", compound_single_key, from_single_key)):
            contenders[f"objects, {form}, {library}"] = (
                lambda events, d=dumps, e=encode_value: d({"events": as_objects(events, e)}),
                lambda data, ld=loads, dv=decode_value: from_objects(ld(data)["events"], dv))
            contenders[f"arrays, {form}, {library}"] = (
                lambda events, d=dumps, e=encode_value: d({"events": as_arrays(events, e)}),
                lambda data, ld=loads, dv=decode_value: from_arrays(ld(data)["events"], dv))
    contenders["objects, functor/args, msgspec typed (chosen)"] = (encode_event_batch, decode_event_batch)
    array_decoder = msgspec.json.Decoder(_ArrayBatch)
    contenders["arrays, functor/args, msgspec typed"] = (
        lambda events: msgspec.json.encode({"events": as_arrays(events, to_json)}),
        lambda data: from_array_structs(array_decoder.decode(data)))
    return contenders


def compare_alternatives(events: list[tuple]) -> None:
    messages = [events[i:i + EVENTS_PER_MESSAGE] for i in range(0, len(events), EVENTS_PER_MESSAGE)]
    print(f"encodings of messages of {EVENTS_PER_MESSAGE} events, {len(events):,} events, best of 2 "
          "(encode; decode to checked event tuples; JSON bytes an event):")
    for name, (encode, decode) in alternatives().items():
        payloads = [encode(m) for m in messages]
        assert [event for p in payloads[:5] for event in decode(p)] == events[:5 * EVENTS_PER_MESSAGE], name
        encoding = best_of(2, lambda e=encode: [e(m) for m in messages])
        decoding = best_of(2, lambda d=decode: decode_all(d, payloads))
        size = sum(map(len, payloads)) / len(events)
        print(f"  {name:48s} encode {len(events) / encoding / 1e6:5.2f} M/s   "
              f"decode {len(events) / decoding / 1e6:5.2f} M/s   {size:5.1f} B")


def decode_all(decode: Callable[[bytes], list[tuple]], payloads: list[bytes]) -> None:
    for payload in payloads:  # each batch dropped as a streaming reader would
        decode(payload)


def best_of(times: int, action: Callable[[], Any]) -> float:
    return min(timed(action)[0] for _ in range(times))


def compare_message_sizes(events: list[tuple], folder: Path) -> None:
    print(f"events a message, writing and streaming {len(events):,} events through MCAP:")
    for size in (100, 250, 500, 1000, 2000, 5000):
        path = folder / f"size-{size}.mcap"
        writing = best_of(1, lambda s=size, p=path: write_batches(p, events, events_per_message=s))
        reading = best_of(2, lambda p=path: stream(p))
        print(f"  {size:5d}: write {rate(len(events), writing)}, read {rate(len(events), reading)}, "
              f"{path.stat().st_size / len(events):.1f} B an event on disk")


def write_batches(path: Path, events: list[tuple], **options: Any) -> None:
    writer = McapEventWriter(path, "bench", **options)
    try:
        for first in range(0, len(events), BATCH):
            writer.write_batch(events[first:first + BATCH])
    finally:
        writer.close()


# -- reading in a process of its own, for its peak memory ----------------------------------------

def stream(path: Path | str) -> int:
    count = 0
    with McapEventReader(path) as reader:
        for batch in reader.batches():
            count += len(batch)
    return count


_READERS: dict[str, Callable[[str], int]] = {
    "per-event": lambda path: len(read_per_event(Path(path))),
    "read_events": lambda path: len(read_events(path)[1]),
    "stream": stream,
}


def child(reader: str, path: str) -> None:
    seconds, count = timed(lambda: _READERS[reader](path))
    print(json.dumps({"seconds": seconds, "events": count, "peak_mb": peak_rss_mb()}))


def in_child(reader: str, path: Path, count: int) -> str:
    """Reads in a fresh process, as roll-observe would: its time and its peak memory."""
    result = subprocess.run([sys.executable, __file__, "--child", reader, str(path)],
                            capture_output=True, text=True, check=True)
    measured = json.loads(result.stdout)
    assert measured["events"] == count, (reader, measured)
    return f"{rate(count, measured['seconds'])}, peak {measured['peak_mb']:.0f} MB"


def main() -> None:
    if sys.argv[1:2] == ["--child"]:
        child(sys.argv[2], sys.argv[3])
        return
    count = int(sys.argv[1]) if len(sys.argv) > 1 else 1_000_000
    events = demo_like_events(count)
    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        old, new = folder / "per-event.mcap", folder / "batches.mcap"
        poses = sum(e[0] == "fluent" and type(e[3]) is tuple for e in events) / count
        lists = sum(e[0] == "fluent" and type(e[3]) is list for e in events) / count
        print(f"{count:,} events ({poses:.0%} poses, {lists:.0%} lists), baseline the per-event layout:")
        old_write, _ = timed(lambda: write_per_event(old, events))
        new_write, _ = timed(lambda: write_batches(new, events))
        figure("write", rate(count, new_write), rate(count, old_write))
        figure("file size", f"{new.stat().st_size / 1e6:.1f} MB", f"{old.stat().st_size / 1e6:.1f} MB")
        assert read_events(new)[1] == events
        figure("read_events, all in memory", in_child("read_events", new, count), in_child("per-event", old, count))
        figure("streaming read (McapEventReader.batches)", in_child("stream", new, count))
        figure("streaming read of a per-event layout log", in_child("stream", old, count))
        # The contenders below run beside the N events: keep the collector off them, as in a
        # process of its own.
        gc.collect()
        gc.freeze()
        compare_message_sizes(events[:max(1, count // 5)], folder)
        compare_alternatives(events[:max(1, count // 10)])


if __name__ == "__main__":
    main()
