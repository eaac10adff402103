"""The MCAP log: written by the executor, read back by the mcap library, in the same order."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

from mcap.reader import make_reader

from roll_exec import EventLog, Executor, MemorySink, PlanFailure, par, routine, sleep
from roll_exec.mcap_log import McapEventWriter, read_events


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
        poses = [json.loads(m.data) for _, c, m in reader.iter_messages(topics=["/pose/robot_pose"])]
    assert schemas["roll.EventBatch"].encoding == "jsonschema" and schemas["foxglove.PoseInFrame"].encoding == "jsonschema"
    assert topics == {"/roll/events": "json", "/pose/robot_pose": "json"}
    schema = json.loads(schemas["roll.EventBatch"].data)
    assert schema["title"] == "roll.EventBatch" and schema["description"] and schema["required"] == ["events"]
    assert schema["$defs"]["FluentChange"]["required"] == ["event", "t", "name", "value"]
    first_time, first = batches[0]
    assert first_time == 0 and first["events"][0] == {
        "event": "task_begin", "t": 0.0, "task": 1, "parent": None, "kind": "plan", "name": "main", "args": {}}
    fluent = next(e for e in first["events"] if e["event"] == "fluent")
    assert fluent["value"] == {"functor": "pose", "args": [0.0, 0.0, 0.25]}
    assert sum(len(events["events"]) for _, events in batches) == len(written)
    assert poses[1]["pose"]["position"] == {"x": 0.5, "y": 1.0, "z": 0.0}
    assert set(poses[1]["timestamp"]) == {"sec", "nsec"} and poses[1]["frame_id"] == "map"


def test_a_batch_is_split_into_messages_each_stamped_with_its_first_event(tmp_path) -> None:
    writer = McapEventWriter(tmp_path / "log.mcap", "split", events_per_message=4)
    writer.write_batch([("fluent", 1.0 + i * 0.25, "counter", i) for i in range(10)])
    writer.close()
    with open(tmp_path / "log.mcap", "rb") as stream:
        messages = [(m.log_time, len(json.loads(m.data)["events"]))
                    for _, _, m in make_reader(stream).iter_messages(topics=["/roll/events"])]
    assert messages == [(1_000_000_000, 4), (2_000_000_000, 4), (3_000_000_000, 2)]
    assert read_events(tmp_path / "log.mcap")[1] == [("fluent", 1.0 + i * 0.25, "counter", i) for i in range(10)]


def test_a_killed_writer_leaves_every_flushed_batch_readable(tmp_path) -> None:
    path = tmp_path / "killed.mcap"
    script = textwrap.dedent(f"""
        import os, signal
        from roll_exec.mcap_log import McapEventWriter
        writer = McapEventWriter({str(path)!r}, "killed")
        for batch in range(20):
            writer.write_batch([("fluent", batch * 0.1 + i * 0.001, "counter", batch * 100 + i)
                                for i in range(100)])
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    result = subprocess.run([sys.executable, "-c", script], env={**os.environ}, check=False)
    assert result.returncode == -signal.SIGKILL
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
