"""The MCAP log: written by the executor, read back by the mcap library, in the same order."""

from __future__ import annotations

import json
import logging
import math
import os
import re
import signal
import subprocess
import sys
import textwrap
import tracemalloc
from pathlib import Path

import msgspec
import pytest
from foxglove.messages import Log, Pose, PoseInFrame, Quaternion, Timestamp, Vector3
from mcap.reader import make_reader
from mcap.writer import IndexType, Writer

from roll_exec import EventLog, Executor, MemorySink, PlanFailure, par, routine, sleep
from roll_exec.mcap_log import McapEventReader, McapEventWriter, NoRollEvents, NotAnMcapLog, read_events

_MAGIC = b"\x89MCAP0\r\n"


class Slipped(PlanFailure):
    pass


@routine
async def drive(goal: tuple, fail: bool = False) -> None:
    from roll_exec import current_executor

    pose = current_executor().fluent("robot_pose")
    for step in range(3):
        pose.set(("pose", goal[1] * step / 2, goal[2] * step / 2, 0.25))
        await sleep(0.1)
    if fail:
        raise Slipped("on a wet floor")


async def errands() -> None:
    try:
        await par(drive(("pose", 1.0, 2.0, 0.0)), drive(("pose", -1.0, 0.5, 1.0), fail=True))
    except Slipped:
        pass
    await drive(("pose", 3.0, 3.0, 0.5))


def record(path) -> list:
    memory = MemorySink()
    writer = McapEventWriter(path, "run-a")
    executor = Executor(tick=0.05, events=EventLog([memory, writer]))
    try:
        executor.run(errands())
    finally:
        executor.events.close()
    return memory.events


def test_events_read_back_are_the_events_written(tmp_path) -> None:
    written = record(tmp_path / "log.mcap")
    run, read = read_events(tmp_path / "log.mcap")
    assert run == "run-a"
    assert read == written
    assert {e[0] for e in read} == {"task_begin", "task_end", "fluent"}
    assert ("failed", "Slipped", "on a wet floor") in [e[3] for e in read if e[0] == "task_end"]


def test_the_file_is_standard_mcap_with_json_schemas_and_a_foxglove_pose(tmp_path) -> None:
    written = record(tmp_path / "log.mcap")
    with open(tmp_path / "log.mcap", "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        topics = {c.topic: c.message_encoding for c in summary.channels.values()}
        batches = [(m.log_time, json.loads(m.data)) for _, c, m in reader.iter_messages(topics=["/roll/events"])]
        poses = [(m.log_time, m.data) for _, c, m in reader.iter_messages(topics=["/pose/robot_pose"])]
    assert schemas["roll.EventBatch"].encoding == "jsonschema"
    # Foxglove's own definition, as the foxglove-sdk package ships it
    shipped = PoseInFrame.get_schema()
    assert (schemas["foxglove.PoseInFrame"].encoding, schemas["foxglove.PoseInFrame"].data) == ("protobuf", shipped.data)
    assert topics == {"/roll/events": "json", "/roll/tasks": "json", "/pose/robot_pose": "protobuf"}
    schema = json.loads(schemas["roll.EventBatch"].data)
    assert schema["title"] == "roll.EventBatch" and schema["description"] and schema["required"] == ["events"]
    assert schema["$defs"]["FluentChange"]["required"] == ["event", "t", "name", "value"]
    first_time, first = batches[0]
    assert first_time == 0 and first["events"][0] == {
        "event": "task_begin", "t": 0.0, "task": 1, "parent": None, "kind": "plan", "name": "main", "args": {}}
    fluent = next(e for e in first["events"] if e["event"] == "fluent")
    assert fluent["value"] == {"functor": "pose", "args": [0.0, 0.0, 0.25]}
    assert sum(len(events["events"]) for _, events in batches) == len(written)
    pose_changes = [e for e in written if e[0] == "fluent" and e[2] == "robot_pose"]
    assert len(poses) == len(pose_changes)
    # the second change, pose(0.5, 1.0, 0.25) at 0.1 s, as the SDK itself encodes it
    assert pose_changes[1][1:] == (0.1, "robot_pose", ("pose", 0.5, 1.0, 0.25))
    expected = PoseInFrame(timestamp=Timestamp(sec=0, nsec=100_000_000), frame_id="map",
                           pose=Pose(position=Vector3(x=0.5, y=1.0, z=0.0),
                                     orientation=Quaternion(x=0.0, y=0.0, z=math.sin(0.125), w=math.cos(0.125))))
    assert poses[1] == (100_000_000, expected.encode())


def test_each_task_that_ends_is_a_message_stamped_with_its_begin(tmp_path) -> None:
    written = record(tmp_path / "log.mcap")
    with open(tmp_path / "log.mcap", "rb") as stream:
        tasks = [(m.log_time, m.publish_time, json.loads(m.data))
                 for _, _, m in make_reader(stream).iter_messages(topics=["/roll/tasks"], log_time_order=False)]
    begins = {e[2]: e for e in written if e[0] == "task_begin"}
    ends = [e for e in written if e[0] == "task_end"]
    assert [task["task"] for _, _, task in tasks] == [e[2] for e in ends]  # in the order they ended
    for (log_time, publish_time, task), end in zip(tasks, ends, strict=True):
        begin = begins[end[2]]
        assert (task["parent"], task["kind"], task["name"]) == begin[3:6]
        assert (task["begin"], task["end"], log_time, publish_time) == (
            begin[1], end[1], round(begin[1] * 1e9), round(end[1] * 1e9))
        assert task["duration"] == pytest.approx(end[1] - begin[1])
    outcomes = [(task["name"], task["outcome"], task["failure"]) for _, _, task in tasks]
    assert outcomes.count(("drive", "failed", {"class": "Slipped", "message": "on a wet floor"})) == 1
    assert outcomes[-1] == ("main", "succeeded", None)


def test_a_batch_is_split_into_messages_each_stamped_with_its_first_event(tmp_path) -> None:
    writer = McapEventWriter(tmp_path / "log.mcap", "split", events_per_message=4)
    writer.write_batch([("fluent", 1.0 + i * 0.25, "counter", i) for i in range(10)])
    writer.close()
    with open(tmp_path / "log.mcap", "rb") as stream:
        messages = [(m.log_time, len(json.loads(m.data)["events"]))
                    for _, _, m in make_reader(stream).iter_messages(topics=["/roll/events"])]
    assert messages == [(1_000_000_000, 4), (2_000_000_000, 4), (3_000_000_000, 2)]
    assert read_events(tmp_path / "log.mcap")[1] == [("fluent", 1.0 + i * 0.25, "counter", i) for i in range(10)]


def killed_writer(path) -> int:
    """Writes 20 batches of 100 counter changes to `path` in a process killed before it
    finishes the file; returns the process's exit status."""
    script = textwrap.dedent(f"""
        import os, signal
        from roll_exec.mcap_log import McapEventWriter
        writer = McapEventWriter({str(path)!r}, "killed")
        for batch in range(20):
            writer.write_batch([("fluent", batch * 0.1 + i * 0.001, "counter", batch * 100 + i)
                                for i in range(100)])
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    return subprocess.run([sys.executable, "-c", script], env={**os.environ}, check=False).returncode


def test_a_killed_writer_leaves_every_flushed_batch_readable(tmp_path) -> None:
    path = tmp_path / "killed.mcap"
    assert killed_writer(path) == -signal.SIGKILL
    run, events = read_events(path)
    values = [e[3] for e in events]
    assert run == "killed"
    assert values == [batch * 100 + i for batch in range(20) for i in range(100)]


# Written by the per-event writer that roll used before event batches (one channel per event
# kind, one message per event), in three batches, so in three chunks.
PER_EVENT_LAYOUT_LOG = Path(__file__).parent / "fixtures" / "per_event_layout.mcap"
PER_EVENT_LAYOUT_EVENTS = [
    ("task_begin", 0.0, 1, None, "plan", "errands", []),
    ("task_begin", 0.0, 2, 1, "routine", "go2pose",
     [("goal", ("pose", 1.0, 2.0, 0.5)), ("speed", 0.4), ("arm", "left"), ("careful", True),
      ("via", [("pose", 0.5, 0.5, 0.0), ("pose", 1.0, 1.0, 0.25)]), ("note", None)]),
    ("fluent", 0.0, "robot_pose", ("pose", 0.0, 0.0, 0.0)),
    ("fluent", 0.0, "door_open", False),
    ("local", 0.0, 2, "attempt", 1),
    ("fluent", 0.05, "robot_pose", ("pose", 0.5, 1.0, 0.25)),
    ("fluent", 0.05, "people", ["alice", ("person", "bob", ("pose", 3.0, 1.0, -1.5))]),
    ("local", 0.05, 2, "attempt", 2),
    ("task_begin", 0.05, 3, 2, "tag", "approach", []),
    ("task_end", 0.1, 3, "aborted"),
    ("task_end", 0.1, 2, ("failed", "Slipped", "on a wet floor")),
    ("task_begin", 0.15, 4, 1, "goal", "table_set", [("table", "kitchen_table"), ("places", 2)]),
    ("fluent", 0.15, "battery", 0.875),
    ("task_end", 0.2, 4, "succeeded"),
    ("task_end", 0.2, 1, "succeeded"),
]


def test_a_log_in_the_per_event_layout_reads_back_as_it_was_written() -> None:
    run, events = read_events(PER_EVENT_LAYOUT_LOG)
    assert run == "old-run"
    assert events == PER_EVENT_LAYOUT_EVENTS


# -- damaged and foreign files ---------------------------------------------------------------------

def counter_batches(count: int = 6, size: int = 40) -> list[list[tuple]]:
    return [[("fluent", round(batch + i * 0.01, 2), "counter", batch * 1000 + i) for i in range(size)]
            for batch in range(count)]


def write_counting_log(path) -> tuple[list[list[tuple]], list[int]]:
    """A log of a few batches, and the file's size after each batch, when that batch is on disk."""
    batches, flushed = counter_batches(), []
    writer = McapEventWriter(path, "counting")
    for batch in batches:
        writer.write_batch(batch)
        flushed.append(path.stat().st_size)
    writer.close()
    return batches, flushed


def cut(source, target, size: int):
    target.write_bytes(source.read_bytes()[:size])
    return target


def damage_warnings(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]


def test_a_log_cut_at_any_byte_yields_every_batch_written_before_the_cut(tmp_path, caplog) -> None:
    batches, flushed = write_counting_log(tmp_path / "log.mcap")
    data = (tmp_path / "log.mcap").read_bytes()
    everything = [e for batch in batches for e in batch]
    # Every 7th byte, and every byte near the end of a batch on disk and near the end of the file.
    near_edges = {size for edge in [*flushed, len(data)] for size in range(edge - 24, edge + 24)}
    for size in sorted({*range(len(_MAGIC), len(data), 7), *near_edges} & set(range(len(_MAGIC), len(data)))):
        caplog.clear()
        (tmp_path / "cut.mcap").write_bytes(data[:size])
        run, events = read_events(tmp_path / "cut.mcap")
        on_disk = sum(len(batch) for batch, end in zip(batches, flushed, strict=True) if end <= size)
        assert events == everything[:len(events)], size
        assert len(events) >= on_disk and len(events) % len(batches[0]) == 0, size
        assert any("cut.mcap is damaged at byte" in w for w in damage_warnings(caplog)), size


@pytest.mark.parametrize("fraction", [0.1, 0.9])
def test_a_log_cut_at_a_fraction_of_its_length_names_where_the_damage_starts(tmp_path, caplog, fraction) -> None:
    batches, flushed = write_counting_log(tmp_path / "log.mcap")
    size = round((tmp_path / "log.mcap").stat().st_size * fraction)
    run, events = read_events(cut(tmp_path / "log.mcap", tmp_path / "cut.mcap", size))
    assert run == "counting"
    assert events == [e for batch, end in zip(batches, flushed, strict=True) if end <= size for e in batch]
    (warning,) = damage_warnings(caplog)
    start = int(re.search(r"damaged at byte (\d+)", warning).group(1))
    assert str(tmp_path / "cut.mcap") in warning and start <= size


def test_a_log_missing_its_last_byte_yields_everything_and_says_the_closing_magic_is_cut(tmp_path, caplog) -> None:
    batches, _ = write_counting_log(tmp_path / "log.mcap")
    size = (tmp_path / "log.mcap").stat().st_size
    run, events = read_events(cut(tmp_path / "log.mcap", tmp_path / "cut.mcap", size - 1))
    assert events == [e for batch in batches for e in batch]
    (warning,) = damage_warnings(caplog)
    assert f"damaged at byte {size - len(_MAGIC)}: the magic bytes that close the file" in warning


def test_a_killed_writer_s_log_cut_by_up_to_100_bytes_loses_at_most_its_last_batch(tmp_path, caplog) -> None:
    path = tmp_path / "killed.mcap"
    killed_writer(path)
    data = path.read_bytes()
    written = list(range(2000))
    for missing in range(1, 101):
        caplog.clear()
        (tmp_path / "cut.mcap").write_bytes(data[:-missing])
        run, events = read_events(tmp_path / "cut.mcap")
        values = [e[3] for e in events]
        assert run == "killed" and values in (written, written[:1900]), missing
        assert len(damage_warnings(caplog)) == 1 and "damaged at byte" in damage_warnings(caplog)[0]


def test_a_file_of_only_the_magic_bytes_holds_no_events_and_says_so(tmp_path, caplog) -> None:
    (tmp_path / "magic.mcap").write_bytes(_MAGIC)
    assert read_events(tmp_path / "magic.mcap") == ("run", [])
    assert damage_warnings(caplog) == [
        f"{tmp_path / 'magic.mcap'} is damaged at byte 8: the file ends before its footer "
        "(its writer did not finish); every event before it was read"]


def write_mcap(path, messages: list[tuple[str, bytes]]) -> None:
    """An MCAP file with the given (topic, payload) messages, one JSON channel per topic."""
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start()
        writer.add_metadata("roll.run", {"run": "crafted"})
        channels: dict[str, int] = {}
        for position, (topic, payload) in enumerate(messages):
            if topic not in channels:
                schema = writer.register_schema(topic, "jsonschema", b"{}")
                channels[topic] = writer.register_channel(topic, "json", schema)
            writer.add_message(channels[topic], position, payload, position)
        writer.finish()


def batch_message(*events: dict) -> tuple[str, bytes]:
    return ("/roll/events", json.dumps({"events": list(events)}).encode())


GOOD_FIRST = {"event": "fluent", "t": 0.5, "name": "door_open", "value": True}
GOOD_LAST = {"event": "local", "t": 1.0, "task": 3, "name": "goal", "value": {"functor": "pose", "args": [1.0, 2.0, 0.5]}}


@pytest.mark.parametrize(("payload", "complaint"), [
    (b'{"events": [{"event": "fluent", "t": 0.7, "name"', "truncated"),
    (json.dumps({"events": [{"event": "fluent", "t": 0.7, "name": "door_open"}]}).encode(),
     "missing required field `value`"),
    (json.dumps({"events": [{"event": "local", "t": 0.7, "task": "3", "name": "n", "value": 1}]}).encode(),
     "Expected `int`, got `str` - at `$.events[0].task`"),
    (json.dumps({"events": [{"event": "fluent", "t": 0.7, "name": "p", "value": {"pose": [1, 2]}}]}).encode(),
     'a compound value is {"functor": name, "args": [...]}'),
])
def test_a_malformed_message_is_named_with_its_position_and_skipped(tmp_path, caplog, payload, complaint) -> None:
    write_mcap(tmp_path / "log.mcap", [batch_message(GOOD_FIRST), ("/roll/events", payload), batch_message(GOOD_LAST)])
    run, events = read_events(tmp_path / "log.mcap")
    assert run == "crafted"
    assert events == [("fluent", 0.5, "door_open", True), ("local", 1.0, 3, "goal", ("pose", 1.0, 2.0, 0.5))]
    (warning,) = damage_warnings(caplog)
    assert warning.startswith(f"{tmp_path / 'log.mcap'}: message 2 of the log (/roll/events, ")
    assert complaint in warning


def test_a_malformed_message_of_the_per_event_layout_is_skipped_too(tmp_path, caplog) -> None:
    write_mcap(tmp_path / "log.mcap", [("/roll/task_end", b'{"t": 1.0, "task": 2, "outcome": 5}'),
                                       ("/roll/task_end", b'{"t": 1.5, "task": 3, "outcome": "aborted"}')])
    assert read_events(tmp_path / "log.mcap") == ("crafted", [("task_end", 1.5, 3, "aborted")])
    (warning,) = damage_warnings(caplog)
    assert "message 1 of the log (/roll/task_end" in warning and "not 5" in warning


@pytest.mark.parametrize("damaged", [0, 2])
def test_a_chunk_whose_records_do_not_match_their_crc_is_skipped_and_the_rest_read(tmp_path, caplog, damaged) -> None:
    batches, flushed = write_counting_log(tmp_path / "log.mcap")
    data = bytearray((tmp_path / "log.mcap").read_bytes())
    # Near the end of the chunk's compressed records, before the index that follows it; the
    # first chunk also declares the channel, which the summary of a finished file lists again.
    data[flushed[damaged] - 40] ^= 0xFF
    (tmp_path / "flipped.mcap").write_bytes(bytes(data))
    run, events = read_events(tmp_path / "flipped.mcap")
    assert events == [e for i, batch in enumerate(batches) if i != damaged for e in batch]
    (warning,) = damage_warnings(caplog)
    assert re.search(r"flipped.mcap is damaged from byte \d+ to byte \d+: the chunk there cannot be read", warning)
    if damaged:
        assert f"from byte {flushed[damaged - 1]} to byte {flushed[damaged]}: " in warning


def test_a_file_that_is_not_mcap_is_refused(tmp_path) -> None:
    (tmp_path / "notes.txt").write_text("not a log\n")
    (tmp_path / "empty.mcap").write_bytes(b"")
    with pytest.raises(NotAnMcapLog, match=r"notes.txt is not an MCAP file \(it does not start with the MCAP magic"):
        read_events(tmp_path / "notes.txt")
    with pytest.raises(NotAnMcapLog, match=r"empty.mcap is not an MCAP file \(it is empty\)"):
        read_events(tmp_path / "empty.mcap")


def test_an_mcap_file_without_roll_events_is_refused_with_what_it_holds(tmp_path) -> None:
    write_mcap(tmp_path / "camera.mcap", [("/camera/info", b'{"width": 640}')])
    with pytest.raises(NoRollEvents, match=r"camera.mcap holds no roll events: it has no /roll/events channel "
                                           r"\(its channels are /camera/info\)"):
        read_events(tmp_path / "camera.mcap")
    assert issubclass(NoRollEvents, NotAnMcapLog)


def test_a_finished_mcap_file_without_roll_events_is_refused_on_opening_from_its_summary(tmp_path) -> None:
    write_mcap(tmp_path / "camera.mcap", [("/camera/info", b'{"width": 640}')] * 3)
    with pytest.raises(NoRollEvents, match="its channels are /camera/info"):
        McapEventReader(tmp_path / "camera.mcap")


# -- streaming ---------------------------------------------------------------------------------

def test_the_reader_knows_the_run_before_any_batch_and_yields_one_batch_a_chunk(tmp_path) -> None:
    batches, _ = write_counting_log(tmp_path / "log.mcap")
    with McapEventReader(tmp_path / "log.mcap") as reader:
        assert reader.run == "counting"
        assert list(reader.batches()) == batches


def test_a_finished_log_s_roll_messages_are_found_through_its_message_indexes(tmp_path, monkeypatch) -> None:
    written = record(tmp_path / "log.mcap")            # poses for viewers beside the events

    def framed(*_):
        raise AssertionError("a chunk's records were read one by one")

    monkeypatch.setattr(McapEventReader, "_framed_events", framed)
    assert read_events(tmp_path / "log.mcap") == ("run-a", written)


def top_level_records(data: bytes) -> list[tuple[int, int, int]]:
    """(offset, opcode, content length) of each record of an MCAP file's bytes."""
    records, offset = [], len(_MAGIC)
    while offset + 9 <= len(data) - len(_MAGIC):
        opcode, length = int(data[offset]), int.from_bytes(data[offset + 1:offset + 9], "little")
        records.append((offset, opcode, length))
        offset += 9 + length
    return records


def test_a_message_index_that_does_not_fit_its_chunk_is_not_trusted(tmp_path, caplog) -> None:
    written = record(tmp_path / "log.mcap")
    data = bytearray((tmp_path / "log.mcap").read_bytes())
    indexes = [(offset, length) for offset, opcode, length in top_level_records(bytes(data))
               if opcode == 0x07 and length > 6 + 16]     # a message index with entries
    for offset, _ in indexes:                              # every entry's offset one byte off
        entries = int.from_bytes(data[offset + 11:offset + 15], "little")
        for entry in range(offset + 15, offset + 15 + entries, 16):
            position = int.from_bytes(data[entry + 8:entry + 16], "little")
            data[entry + 8:entry + 16] = (position + 1).to_bytes(8, "little")
    assert indexes
    (tmp_path / "off.mcap").write_bytes(bytes(data))
    assert read_events(tmp_path / "off.mcap") == ("run-a", written)
    assert not damage_warnings(caplog)


def test_a_chunk_whose_events_index_is_missing_is_read_record_by_record(tmp_path, caplog) -> None:
    written = record(tmp_path / "log.mcap")
    with open(tmp_path / "log.mcap", "rb") as stream:
        channels = make_reader(stream).get_summary().channels
    (events,) = [channel.id for channel in channels.values() if channel.topic == "/roll/events"]
    data = bytearray((tmp_path / "log.mcap").read_bytes())
    for offset, opcode, _ in top_level_records(bytes(data)):
        if opcode == 0x07 and int.from_bytes(data[offset + 9:offset + 11], "little") == events:
            data[offset] = 0x7F                            # a record of no known kind: skipped
    (tmp_path / "unindexed.mcap").write_bytes(bytes(data))
    assert read_events(tmp_path / "unindexed.mcap") == ("run-a", written)
    assert not damage_warnings(caplog)


def rewritten(source, target, **writer_options) -> None:
    """`source`'s schemas, channels and messages written again by the mcap library's Writer."""
    with open(source, "rb") as stream, open(target, "wb") as out:
        reader = make_reader(stream)
        writer = Writer(out, chunk_size=2048, **writer_options)
        writer.start(library="rewritten")
        for metadata in reader.iter_metadata():
            writer.add_metadata(metadata.name, metadata.metadata)
        channels: dict[int, int] = {}
        for schema, channel, message in reader.iter_messages():
            if channel.id not in channels:
                schema_id = writer.register_schema(schema.name, schema.encoding, schema.data)
                channels[channel.id] = writer.register_channel(channel.topic, channel.message_encoding, schema_id)
            writer.add_message(channels[channel.id], message.log_time, message.data, message.publish_time)
        writer.finish()


def test_a_log_written_without_message_indexes_is_read_whole(tmp_path, caplog) -> None:
    # A writer may index its chunks and not their messages (the mcap library's
    # index_types=IndexType.CHUNK): the summary's chunk indexes then name no message index.
    written = record(tmp_path / "log.mcap")
    rewritten(tmp_path / "log.mcap", tmp_path / "chunks-only.mcap", index_types=IndexType.CHUNK)
    with open(tmp_path / "chunks-only.mcap", "rb") as stream:
        chunk_indexes = make_reader(stream).get_summary().chunk_indexes
    assert len(chunk_indexes) > 1 and not any(index.message_index_offsets for index in chunk_indexes)
    assert read_events(tmp_path / "chunks-only.mcap") == ("run-a", written)
    assert not damage_warnings(caplog)


def test_streaming_a_log_holds_one_chunk_whatever_the_log_s_length(tmp_path) -> None:
    def log_of(batches: int):
        path = tmp_path / f"{batches}.mcap"
        writer = McapEventWriter(path, "long")
        for batch in range(batches):
            writer.write_batch([("fluent", batch + i * 1e-3, "robot_pose", ("pose", i * 0.1, batch * 0.1, 0.5))
                                for i in range(1000)])
        writer.close()
        return path

    def peak_while(read) -> int:
        tracemalloc.start()
        try:
            read()
            return tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()

    def stream(path) -> None:
        with McapEventReader(path) as reader:
            for _ in reader.batches():
                pass

    short, long = log_of(5), log_of(20)
    streaming_short, streaming_long = peak_while(lambda: stream(short)), peak_while(lambda: stream(long))
    whole_long = peak_while(lambda: read_events(long))
    assert streaming_long < 1.2 * streaming_short
    assert 4 * streaming_long < whole_long


def test_json_has_no_nan_so_a_nan_value_reads_back_as_none(tmp_path) -> None:
    writer = McapEventWriter(tmp_path / "log.mcap", "nan")
    writer.write_batch([("fluent", 0.0, "distance", float("nan")), ("fluent", 0.5, "distance", 1.5)])
    writer.close()
    assert read_events(tmp_path / "log.mcap")[1] == [("fluent", 0.0, "distance", None), ("fluent", 0.5, "distance", 1.5)]


def test_a_log_of_a_run_without_events_reads_back_empty(tmp_path, caplog) -> None:
    McapEventWriter(tmp_path / "quiet.mcap", "quiet").close()
    assert read_events(tmp_path / "quiet.mcap") == ("quiet", [])
    assert damage_warnings(caplog) == []


# -- the channel of recognised episodes ---------------------------------------------------------

ERRANDS_SPEC = """\
raw_experience(errand_exp,
    anonymous_automaton([ rpl(routine_execution(errand)),
                          begin([ t = time ]), end([ t = time ]),
                          subautomaton(drive, routine_execution(drive), [ begin([ goal = arg(this, goal) ]) ]) ]),
    [ experience_handling([ event(fail) -> discard ]) ]).
"""


@routine
async def errand(legs: int, fail: bool = False) -> None:
    for leg in range(legs):
        await drive(("pose", 1.0 + leg, 0.5, 0.0), fail=fail and leg == legs - 1)


async def three_errands() -> None:
    await errand(2)
    try:
        await errand(1, fail=True)
    except Slipped:
        pass
    await errand(3)


class EpisodeList:
    """An episode sink that keeps what the observer hands it."""

    def __init__(self) -> None:
        self.episodes: list = []

    def write_episodes(self, episodes: list) -> None:
        self.episodes += episodes


@pytest.fixture(scope="module")
def observed_errands(tmp_path_factory):
    """A run observed live into an MCAP log: its events, the episodes the observer handed
    out, and the log's path."""
    from roll_exec import pursue
    from roll_exec.prolog import PrologEventStore
    from roll_exec.specs import load_spec
    from roll_learn.acquisition import ExperienceStore, Observer, acquire_experiences

    folder = tmp_path_factory.mktemp("errands")
    (folder / "errands.pl").write_text(ERRANDS_SPEC)
    load_spec(folder / "errands.pl")
    memory, handed = MemorySink(), EpisodeList()
    events = EventLog([PrologEventStore("errands"), McapEventWriter(folder / "log.mcap", "errands"), memory])
    executor = Executor(tick=0.05, events=events)
    observer = Observer("errands", ["errand_exp"], ExperienceStore(folder), episode_sinks=[handed])
    try:
        executor.run(pursue(acquire_experiences(observer, 0.25), three_errands()))
    finally:
        events.close()
    return memory.events, handed.episodes, folder / "log.mcap"


def test_the_episodes_channel_holds_what_the_observer_recognised(observed_errands) -> None:
    from roll_exec.mcap_log import RecognisedEpisode

    events, handed, path = observed_errands
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        messages = [(m.log_time, m.publish_time, m.data) for _, _, m in reader.iter_messages(topics=["/roll/episodes"])]
        lines = [m.data for _, _, m in reader.iter_messages(topics=["/roll/episodes/log"])]
    logged = [msgspec.json.decode(data, type=RecognisedEpisode) for _, _, data in messages]
    assert logged == handed and len(handed) == 3
    # against the events themselves: each errand task, its span, its outcome, its drives
    begins = {e[2]: e for e in events if e[0] == "task_begin"}
    ends = {e[2]: e for e in events if e[0] == "task_end"}
    errands = [task for task, e in begins.items() if e[5] == "errand"]
    assert [e.episode for e in logged] == errands
    for episode in logged:
        assert (episode.begin, episode.end) == (begins[episode.episode][1], ends[episode.episode][1])
        drives = [task for task, e in begins.items() if e[5] == "drive" and e[3] == episode.episode]
        assert [sub.task for sub in episode.sub_episodes] == drives
        assert all(sub.automaton == "drive" for sub in episode.sub_episodes)
    assert [(e.outcome, e.reaction, len(e.sub_episodes)) for e in logged] == [
        ("succeeded", "keep", 2), ("failed", "discard", 1), ("succeeded", "keep", 3)]
    failed = logged[1]
    assert (failed.failure.failure_class, failed.failure.message) == ("Slipped", "on a wet floor")
    assert failed.sub_episodes[0].outcome == "failed"
    # stamped with the episode's begin, so a viewer's timeline shows it beside the pose and the tasks
    assert [(log_time, publish_time) for log_time, publish_time, _ in messages] == [
        (round(e.begin * 1e9), round(e.end * 1e9)) for e in logged]
    assert len(lines) == 3 and b"Slipped: on a wet floor" in lines[1]
    schemas = {s.name: s for s in summary.schemas.values()}
    assert (schemas["foxglove.Log"].encoding, schemas["foxglove.Log"].data) == ("protobuf", Log.get_schema().data)


def test_roll_s_schemas_have_a_title_and_required_fields(observed_errands) -> None:
    _, _, path = observed_errands
    with open(path, "rb") as stream:
        summary = make_reader(stream).get_summary()
    roll_schemas = {s.name: json.loads(s.data) for s in summary.schemas.values() if s.name.startswith("roll.")}
    assert set(roll_schemas) == {"roll.EventBatch", "roll.Episode", "roll.Task"}
    for name, schema in roll_schemas.items():
        assert schema["title"] == name and schema["required"], name
        for definition in schema["$defs"].values():
            if definition.get("type") == "object":
                assert definition["required"], (name, definition)
    episode = roll_schemas["roll.Episode"]
    assert set(episode["required"]) == {"run", "experience", "episode", "begin", "end", "duration", "outcome",
                                        "failure", "reaction", "sub_episodes"}
    assert episode["$defs"]["Failure"]["required"] == ["class", "message"]


def test_a_log_with_episodes_reads_back_its_events_unchanged_and_its_episodes(observed_errands) -> None:
    from roll_exec.mcap_log import read_run

    events, handed, path = observed_errands
    assert read_events(path) == ("errands", events)  # the episodes channels are skipped
    recorded = read_run(path)
    assert (recorded.run, recorded.events, recorded.episodes) == ("errands", events, handed)


def test_a_log_without_an_episodes_channel_says_so(tmp_path) -> None:
    from roll_exec.mcap_log import read_run

    record(tmp_path / "log.mcap")
    assert read_run(tmp_path / "log.mcap").episodes is None
    assert read_run(PER_EVENT_LAYOUT_LOG).events == PER_EVENT_LAYOUT_EVENTS


def test_a_malformed_episode_message_is_named_and_skipped_and_the_events_read(tmp_path, caplog) -> None:
    from roll_exec.mcap_log import read_run

    write_mcap(tmp_path / "log.mcap", [batch_message(GOOD_FIRST), ("/roll/episodes", b'{"experience": 3}'),
                                       batch_message(GOOD_LAST)])
    recorded = read_run(tmp_path / "log.mcap")
    assert recorded.events == [("fluent", 0.5, "door_open", True), ("local", 1.0, 3, "goal", ("pose", 1.0, 2.0, 0.5))]
    assert recorded.episodes == []  # the channel is there, its one message is not an episode
    (warning,) = damage_warnings(caplog)
    assert warning.startswith(f"{tmp_path / 'log.mcap'}: an episode message (/roll/episodes, in the record at byte ")
    assert "Expected `str`, got `int` - at `$.experience`" in warning
