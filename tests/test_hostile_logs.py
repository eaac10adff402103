"""Hostile, damaged and foreign logs given to `roll observe`, `roll episodes` and `roll query`.

Each command must end with a message of its own (never a traceback or a signal) and write
nothing outside its output folder; where a log's intact part can be used, the episodes
recovered are those its intact chunks hold, counted here with the mcap library alone.

The logs are made by roll's own writer (`McapEventWriter`) and, for foreign ones, the mcap
library's Writer; damage is done to their bytes afterwards.
"""

from __future__ import annotations

import json
import random
import re
import sqlite3
import struct
from collections.abc import Callable
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path

import pytest
import zstandard
from mcap.exceptions import EndOfFile
from mcap.reader import make_reader
from mcap.records import Channel, Message
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from hostile import _CRASH_MARKS, Outcome, refused_cleanly, run_roll
from roll_exec import EventLog, Executor, pursue, routine, sleep
from roll_exec.mcap_log import McapEventWriter, NotAnMcapLog, encode_event_batch, read_run
from roll_exec.prolog import PrologEventStore
from roll_exec.specs import load_spec
from roll_learn.acquisition import ExperienceStore, Observer, acquire_experiences

EPISODES = 10
PADDING_CHUNKS = 4  # chunks of other fluents between an episode's begin and its end
EXPERIENCE = "navigation_time_exp"  # of the bundled spec, which every command uses by default


def pose(i: int) -> tuple:
    return ("pose", 1.0 + i, -0.5 * i, 0.25)


def log_batches() -> list[list[tuple]]:
    """A plan running go2pose EPISODES times, each begin and end in a chunk of its own, with
    chunks of a battery fluent between them."""
    batches = [[("task_begin", 0.0, 1, None, "plan", "main", [])]]
    for i in range(EPISODES):
        task, begin = 2 + i, 10.0 * i + 1
        batches.append([("task_begin", begin, task, 1, "routine", "go2pose", [("goal", pose(i + 1))]),
                        ("fluent", begin, "robot_pose", pose(i))])
        for k in range(PADDING_CHUNKS):
            batches.append([("fluent", begin + k + 0.5 + j * 0.01, "battery", 100.0 - i - j / 100) for j in range(30)])
        batches.append([("task_end", begin + 6, task, "succeeded")])
    batches.append([("task_end", 10.0 * EPISODES + 1, 1, "succeeded")])
    return batches


def write_log(path: Path, run: str = "hostile") -> bytes:
    writer = McapEventWriter(path, run)
    try:
        for batch in log_batches():
            writer.write_batch(batch)
    finally:
        writer.close()
    return path.read_bytes()


def write_foreign(path: Path, payloads: list[bytes], metadata: dict[str, str] | None = None,
                  compression: CompressionType = CompressionType.ZSTD, topic: str = "/roll/events") -> bytes:
    """A log written by the mcap library's Writer: each payload a message of its own chunk."""
    with open(path, "wb") as stream:
        writer = Writer(stream, compression=compression)
        writer.start(library="elsewhere")
        if metadata is not None:
            writer.add_metadata("roll.run", metadata)
        schema = writer.register_schema("roll.EventBatch", "jsonschema", b"{}")
        channel = writer.register_channel(topic, "json", schema)
        for position, payload in enumerate(payloads):
            writer.add_message(channel, position, payload, position)
            writer.flush()
        writer.finish()
    return path.read_bytes()


def payloads() -> list[bytes]:
    return [encode_event_batch(batch) for batch in log_batches()]


def with_padding_payload(hostile: bytes) -> list[bytes]:
    """The log's messages with one battery message replaced by a hostile one (no episode needs it)."""
    messages = payloads()
    messages[3] = hostile
    return messages


def fluent_message(value_json: bytes) -> bytes:
    return b'{"events": [{"event": "fluent", "t": 1.6, "name": "battery", "value": ' + value_json + b"}]}"


# -- what the intact chunks hold, read with the mcap library alone --------------------------------

def chunk_spans(data: bytes) -> list[tuple[int, int]]:
    """(start, end) of every chunk record the summary of an undamaged log lists."""
    summary = make_reader(BytesIO(data)).get_summary()
    return [(index.chunk_start_offset, index.chunk_start_offset + index.chunk_length)
            for index in summary.chunk_indexes]


def episodes_in_chunks(data: bytes, spans: list[tuple[int, int]]) -> int:
    """go2pose runs whose begin and successful end are both in these chunks of `data`."""
    channels: dict[int, str] = {}
    events = []
    for start, end in spans:
        for record in chunk_contents(data[start:end]):
            if isinstance(record, Channel):
                channels[record.id] = record.topic
            elif isinstance(record, Message) and channels.get(record.channel_id) == "/roll/events":
                try:
                    events += json.loads(record.data)["events"]
                except (ValueError, RecursionError):  # the hostile message itself, which holds no episode
                    continue
    begun = {e["task"] for e in events if e["event"] == "task_begin" and e["name"] == "go2pose"}
    return len({e["task"] for e in events if e["event"] == "task_end" and e["outcome"] == "succeeded"} & begun)


def chunk_contents(chunk: bytes) -> list:
    """The records of one chunk record, decompressed by the mcap library (which then expects a footer)."""
    records = []
    try:
        for record in StreamReader(BytesIO(chunk), skip_magic=True, validate_crcs=True).records:
            records.append(record)
    except EndOfFile:
        pass
    return records


def intact(spans: list[tuple[int, int]], damaged: tuple[int, int]) -> list[tuple[int, int]]:
    return [(start, end) for start, end in spans if end <= damaged[0] or start >= damaged[1]]


def data_section(data: bytes) -> bytes:
    """The log up to its DataEnd record: a log whose writer never finished."""
    footer = len(data) - 8 - 29  # opcode, length, summary start, summary offset start, CRC; the magic
    summary_start = struct.unpack_from("<Q", data, footer + 9)[0]
    return data[:summary_start - 13]  # DataEnd: opcode, length, crc (4 bytes)


def chunk_record(size: int, compression: str, compressed: bytes, crc: int = 0) -> bytes:
    """A chunk record as MCAP frames one, of records already compressed."""
    name = compression.encode()
    content = struct.pack("<QQQI", 0, 0, size, crc) + struct.pack("<I", len(name)) + name \
        + struct.pack("<Q", len(compressed)) + compressed
    return bytes([0x06]) + struct.pack("<Q", len(content)) + content


def zstd_bomb(size: int = 2_270_000_000) -> bytes:
    """A chunk record of a few tens of kilobytes whose zstd frame decompresses to `size` bytes."""
    compressor = zstandard.ZstdCompressor(level=3).compressobj(size=size)
    block = bytes(1 << 22)
    parts = [compressor.compress(block) for _ in range(size // len(block))]
    parts += [compressor.compress(bytes(size % len(block))), compressor.flush()]
    return chunk_record(size, "zstd", b"".join(parts))


# -- the corpus --------------------------------------------------------------------------------

@dataclass(frozen=True)
class Case:
    """A hostile log: `make(folder)` writes it and returns (its path, episodes its intact part
    holds, or None when the file is to be refused as no roll log)."""

    name: str
    make: Callable[[Path], tuple[Path, int | None]]
    says: str | None = None  # what the warning or refusal must say


def _all(path: Path, data: bytes) -> tuple[Path, int]:
    return path, episodes_in_chunks(data, chunk_spans(data))


def nested(depth: int) -> Callable[[Path], tuple[Path, int]]:
    def make(folder: Path) -> tuple[Path, int]:
        value = b"[" * depth + b"1" + b"]" * depth
        return _all(folder / "log.mcap", write_foreign(folder / "log.mcap", with_padding_payload(fluent_message(value)),
                                                       {"run": "hostile"}))
    return make


def padded(hostile: bytes) -> Callable[[Path], tuple[Path, int]]:
    def make(folder: Path) -> tuple[Path, int]:
        return _all(folder / "log.mcap", write_foreign(folder / "log.mcap", with_padding_payload(hostile),
                                                       {"run": "hostile"}))
    return make


def zeroed(size: int, summary: bool = True) -> Callable[[Path], tuple[Path, int]]:
    def make(folder: Path) -> tuple[Path, int]:
        data = write_log(folder / "original.mcap")
        spans = chunk_spans(data)
        start = len(data) // 2
        damaged = bytearray(data if summary else data_section(data))
        damaged[start:start + size] = bytes(size)
        (folder / "log.mcap").write_bytes(bytes(damaged))
        return folder / "log.mcap", episodes_in_chunks(data, intact(spans, (start, start + size)))
    return make


def flipped(count: int) -> Callable[[Path], tuple[Path, int]]:
    def make(folder: Path) -> tuple[Path, int]:
        data = write_log(folder / "original.mcap")
        spans = chunk_spans(data)
        first, last = spans[1 + 3 * (PADDING_CHUNKS + 2)]  # the chunk of the fourth episode's begin
        start = (first + last) // 2 - count // 2
        damaged = bytearray(data)
        for position in range(start, start + count):
            damaged[position] ^= 0xA5
        (folder / "log.mcap").write_bytes(bytes(damaged))
        return folder / "log.mcap", episodes_in_chunks(data, intact(spans, (start, start + count)))
    return make


def truncated(fraction: float) -> Callable[[Path], tuple[Path, int]]:
    def make(folder: Path) -> tuple[Path, int]:
        data = write_log(folder / "original.mcap")
        size = round(len(data) * fraction)
        (folder / "log.mcap").write_bytes(data[:size])
        return folder / "log.mcap", episodes_in_chunks(data, intact(chunk_spans(data), (size, len(data))))
    return make


def spliced(insert: Callable[[], bytes]) -> Callable[[Path], tuple[Path, int]]:
    """The log cut before its summary, with `insert()` put between two of its chunks."""
    def make(folder: Path) -> tuple[Path, int]:
        data = write_log(folder / "original.mcap")
        spans = chunk_spans(data)
        at = spans[len(spans) // 2][0]
        section = data_section(data)
        (folder / "log.mcap").write_bytes(section[:at] + insert() + section[at:])
        return folder / "log.mcap", episodes_in_chunks(data, spans)
    return make


def lz4_log(folder: Path) -> tuple[Path, int]:
    return _all(folder / "log.mcap", write_foreign(folder / "log.mcap", payloads(), {"run": "hostile"},
                                                   compression=CompressionType.LZ4))


def trailing(folder: Path) -> tuple[Path, int]:
    data = write_log(folder / "log.mcap")
    (folder / "log.mcap").write_bytes(data + b"appended by something else\n" * 40)
    return _all(folder / "log.mcap", data)


def run_metadata(metadata: dict[str, str] | None) -> Callable[[Path], tuple[Path, int]]:
    def make(folder: Path) -> tuple[Path, int]:
        return _all(folder / "log.mcap", write_foreign(folder / "log.mcap", payloads(), metadata))
    return make


def fixed_file(content: bytes, episodes: int | None = None) -> Callable[[Path], tuple[Path, int | None]]:
    def make(folder: Path) -> tuple[Path, int | None]:
        (folder / "log.mcap").write_bytes(content)
        return folder / "log.mcap", episodes
    return make


def no_roll_channel(folder: Path) -> tuple[Path, None]:
    write_foreign(folder / "log.mcap", [b'{"x": 1}'], {"run": "hostile"}, topic="/camera/info")
    return folder / "log.mcap", None


def big_value(folder: Path) -> tuple[Path, int]:
    # a compound that is no compound, holding 2 MB of text: the warning quotes little of it
    hostile = fluent_message(b'{"functor": 7, "args": ["' + b"x" * 2_000_000 + b'"]}')
    return _all(folder / "log.mcap", write_foreign(folder / "log.mcap", with_padding_payload(hostile),
                                                   {"run": "hostile"}))


def out_of_order_big_name(folder: Path) -> tuple[Path, int]:
    # an event earlier than the one before it, which the store refuses quoting it: its 1 MB name is cut
    messages = payloads()
    messages.insert(3, encode_event_batch([("fluent", 0.5, "n" * 1_000_000, 1.0)]))
    return _all(folder / "log.mcap", write_foreign(folder / "log.mcap", messages, {"run": "hostile"}))


CORPUS = [
    Case("nested-500", nested(500), "more than 100 deep"),
    Case("nested-50000", nested(50_000), "more than 100 deep"),
    Case("huge-int-literal", padded(fluent_message(b"9" * 5000)), "out of range"),
    Case("huge-float-literal", padded(fluent_message(b"1e999")), "out of range"),
    Case("nan-literal", padded(fluent_message(b"NaN")), "malformed"),
    Case("not-utf8-json", padded(b'{"events": [{"event": "fluent", "t": 1.6, "name": "\xff\xfe", "value": 1}]}'),
         "malformed"),
    Case("wrong-schema", padded(b'{"events": [{"event": "teleport", "t": 1.6}]}'), "malformed"),
    Case("big-value", big_value, "malformed"),
    Case("out-of-order-big-name", out_of_order_big_name, "is earlier than the one before it"),
    Case("zeroed-4k", zeroed(4096), "to byte"),
    Case("zeroed-4k-no-summary", zeroed(4096, summary=False), "to byte"),
    Case("flipped-64", flipped(64), "to byte"),
    Case("truncated-30%", truncated(0.3), "damaged at byte"),
    Case("truncated-61%", truncated(0.61), "damaged at byte"),
    Case("zstd-bomb", spliced(zstd_bomb), "more than the 268435456"),
    Case("zero-byte-chunk", spliced(lambda: bytes([0x06]) + bytes(8)), "to byte"),
    Case("empty-records-chunk", spliced(lambda: chunk_record(0, "", b"")), "ends before its footer"),
    Case("record-past-eof", spliced(lambda: bytes([0x05]) + struct.pack("<Q", 1 << 60)), "cut short by the end"),
    Case("unknown-compression", spliced(lambda: chunk_record(3, "brotli", b"abc")), "'brotli' is not supported"),
    Case("lz4-chunks", lz4_log),
    Case("trailing-data", trailing, "bytes after its end"),
    Case("run-metadata-without-run", run_metadata({"name": "elsewhere"}), "has no \"run\" key"),
    Case("no-run-metadata", run_metadata(None), "records no run id"),
    Case("empty-run-id", run_metadata({"run": ""}), "records no run id"),
    Case("empty-file", fixed_file(b""), "is not an MCAP file (it is empty)"),
    Case("not-mcap", fixed_file(b"\x89PNG\r\n\x1a\n" + bytes(200)), "is not an MCAP file"),
    Case("magic-only", fixed_file(b"\x89MCAP0\r\n", episodes=0), "the file ends before its footer"),
    Case("no-roll-channel", no_roll_channel, "holds no roll events"),
]


@pytest.fixture(scope="module", params=CORPUS, ids=[case.name for case in CORPUS])
def hostile_log(request, tmp_path_factory) -> tuple[Case, Path, int | None]:
    folder = tmp_path_factory.mktemp(re.sub(r"\W", "_", request.param.name))
    path, episodes = request.param.make(folder)
    (folder / "original.mcap").unlink(missing_ok=True)
    return request.param, path, episodes


def ended_cleanly(outcome: Outcome, case: Case, expected: int | None) -> None:
    """Refused as no roll log (exit 2), or done (exit 0, or 1 after a warning): never a crash,
    never a file written outside the output folder, and what the case must say said."""
    text = outcome.stdout + outcome.stderr
    if expected is None or outcome.returncode != 0:
        refused_cleanly(outcome, says=case.says)
        assert outcome.returncode == (2 if expected is None else 1), text[-3000:]
    else:
        for mark in _CRASH_MARKS:
            assert mark not in text, f"{mark!r} in the output:\n{text[-3000:]}"
        assert outcome.written_outside == []
        assert case.says is None or case.says.lower() in text.lower(), text[-3000:]
    assert max(map(len, text.splitlines() or [""])) < 2000, "a line of more than 2000 characters"


def test_roll_observe(hostile_log, tmp_path) -> None:
    case, log, expected = hostile_log
    outcome = run_roll("observe", log, "--out", tmp_path / "out", cwd=log.parent, out=tmp_path / "out")
    ended_cleanly(outcome, case, expected)
    if expected is not None:
        kept = re.search(rf"{EXPERIENCE}: (\d+) episodes? kept", outcome.stdout)
        assert kept is not None and int(kept.group(1)) == expected, outcome.stdout + outcome.stderr


def test_roll_episodes(hostile_log) -> None:
    case, log, expected = hostile_log
    outcome = run_roll("episodes", log, "--format", "json", cwd=log.parent)
    ended_cleanly(outcome, case, expected)
    if expected is not None:
        assert len(json.loads(outcome.stdout)) == expected, outcome.stderr


def test_roll_query(hostile_log) -> None:
    case, log, expected = hostile_log
    outcome = run_roll("query", log, f"aggregate_all(count, episode({EXPERIENCE}, _), N)", cwd=log.parent)
    if expected is None:
        ended_cleanly(outcome, case, expected)
    else:  # a damaged log is only a warning here: the status says whether the goal had a solution
        assert outcome.returncode == 0, outcome.stdout + outcome.stderr
        ended_cleanly(outcome, case, expected)
        assert outcome.stdout.strip() == f"N = {expected}", outcome.stdout + outcome.stderr


@pytest.mark.parametrize("make", [zeroed(4096), zeroed(4096, summary=False), flipped(64), truncated(0.61)])
def test_the_damage_of_the_corpus_costs_some_episodes_not_all(make, tmp_path) -> None:
    """The recovery cases test something: their damage loses some episodes, and intact chunks follow it."""
    _, expected = make(tmp_path)
    assert 0 < expected < EPISODES


# -- numbers a store cannot hold -----------------------------------------------------------------

HUGE_SPEC = """\
raw_experience(hostile_lift_exp,
    anonymous_automaton([ rpl(routine_execution(lift)),
                          begin([ t = time, bits = local(this, bits) ]), end([ t = time ]) ]),
    []).

abstract_experience(hostile_lift_abstract_exp,
    parent_experience(hostile_lift_exp),
    anonymous_automaton([ end([ weight = 2 ** var(bits, begin), took = var(t, end) - var(t, begin) ]) ]),
    [ experience_class(database_experience, [database('lifts.sqlite')]) ]).
"""


@routine
async def lift(bits: int) -> None:
    await sleep(0.5)


def test_an_abstraction_computing_a_huge_integer_leaves_its_episode_out_and_the_plan_runs_on(tmp_path) -> None:
    (tmp_path / "lift.pl").write_text(HUGE_SPEC)
    load_spec(tmp_path / "lift.pl")
    events = EventLog([PrologEventStore("lifting"), McapEventWriter(tmp_path / "lifting.mcap", "lifting")])
    executor = Executor(tick=0.1, events=events)
    observer = Observer("lifting", ["hostile_lift_exp"], ExperienceStore(tmp_path))
    done = []

    async def plan() -> None:
        for bits in (10, 100_000_000, 20, 60_000):
            await lift(bits)
        done.append(True)

    try:
        executor.run(pursue(acquire_experiences(observer, 1.0), plan()))
    finally:
        events.close()
    counts = observer.counts["hostile_lift_exp"]
    assert done == [True] and counts.kept == 4
    assert counts.stored == {"hostile_lift_abstract_exp": 2} and counts.failed == 2
    reasons = {task: reason for _, task, reason in counts.failures}
    assert set(reasons) == {3, 5} and all("digits, more than the 4300 a stored value may have" in r
                                          for r in reasons.values())
    with sqlite3.connect(tmp_path / "lifts.sqlite") as connection:
        stored = sorted(connection.execute("SELECT task, end_weight FROM hostile_lift_abstract_exp"))
    assert stored == [(2, 1024), (4, 2 ** 20)]


def test_roll_observe_of_a_spec_whose_every_row_holds_a_huge_literal_says_so(tmp_path) -> None:
    spec = HUGE_SPEC.replace("hostile_lift", "hostile_literal").replace("2 ** var(bits, begin)", "1" + "0" * 5000)
    (tmp_path / "literal.pl").write_text(spec)
    log = tmp_path / "log.mcap"
    writer = McapEventWriter(log, "literal")
    writer.write_batch([("task_begin", 0.0, 1, None, "plan", "main", []),
                        ("task_begin", 0.0, 2, 1, "routine", "lift", [("bits", 3)]),
                        ("task_end", 1.0, 2, "succeeded"), ("task_end", 1.0, 1, "succeeded")])
    writer.close()
    outcome = run_roll("observe", log, "--spec", tmp_path / "literal.pl", "--out", tmp_path / "out",
                       cwd=tmp_path, out=tmp_path / "out")
    refused_cleanly(outcome, says="every abstraction failed (1 episode; the first, task 2 of "
                                  "hostile_literal_abstract_exp: its weight at end is an integer of about 5001 digits")


def test_one_event_far_in_the_future_makes_twenty_warnings_and_a_count_not_thousands(tmp_path) -> None:
    # every later event is then out of time order: each is not stored, and the first are said
    messages = payloads()
    messages.insert(2, encode_event_batch([("fluent", 1e308, "battery", 1.0)]))
    write_foreign(tmp_path / "log.mcap", messages, {"run": "future"})
    outcome = run_roll("query", tmp_path / "log.mcap", "true", cwd=tmp_path)
    assert outcome.returncode == 0 and not outcome.written_outside, outcome.stderr[-3000:]
    not_stored = [line for line in outcome.stderr.splitlines() if line.endswith(": not stored")]
    assert len(not_stored) == 20 and "(1.0e+308)" in not_stored[0]
    assert outcome.stderr.strip().endswith("run future: more events than the 20 above are not stored; "
                                           "they are counted, not shown")


def test_a_log_damaged_at_random_is_read_or_refused_as_no_mcap_never_raising_else(tmp_path, caplog) -> None:
    data = write_log(tmp_path / "original.mcap")
    rng = random.Random(1)
    for trial in range(1000):
        damaged = bytearray(data)
        if trial % 3 == 0:  # a few bytes anywhere
            for _ in range(rng.randint(1, 8)):
                damaged[rng.randrange(len(damaged))] = rng.randrange(256)
        elif trial % 3 == 1:  # a zeroed stretch
            start, size = rng.randrange(len(damaged)), rng.randint(1, 600)
            damaged[start:start + size] = bytes(len(damaged[start:start + size]))
        else:  # eight random bytes: a length, an offset
            start = rng.randrange(len(damaged))
            damaged[start:start + 8] = rng.randbytes(8)
        (tmp_path / "log.mcap").write_bytes(bytes(damaged))
        caplog.clear()
        try:
            read_run(tmp_path / "log.mcap")
        except NotAnMcapLog:
            continue
