"""A recorded log replayed as it is read: the batches are cut as if the whole log were one list."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from roll_learn.acquisition import observed_batches


def batches_of_the_whole_list(events: list[tuple], size: int) -> list[list[tuple]]:
    """The cutting rule: about `size` events, then on to where the time changes."""
    batches, start = [], 0
    while start < len(events):
        end = min(start + size, len(events))
        while end < len(events) and events[end][1] == events[end - 1][1]:
            end += 1
        batches.append(events[start:end])
        start = end
    return batches


@st.composite
def chunked_logs(draw) -> tuple[list[tuple], list[list[tuple]]]:
    steps = draw(st.lists(st.sampled_from([0, 0, 0, 1, 2]), max_size=60))
    times = [sum(steps[:i + 1]) * 0.05 for i in range(len(steps))]
    events = [("fluent", t, "counter", i) for i, t in enumerate(times)]
    cuts = sorted(draw(st.sets(st.integers(1, max(1, len(events) - 1)), max_size=10)))
    bounds = [0, *[c for c in cuts if c < len(events)], len(events)]
    return events, [events[a:b] for a, b in zip(bounds, bounds[1:]) if b > a]


@given(log=chunked_logs(), size=st.integers(1, 12))
def test_batches_cut_from_chunks_are_those_cut_from_the_whole_log(log, size) -> None:
    events, chunks = log
    assert list(observed_batches(iter(chunks), size)) == batches_of_the_whole_list(events, size)


def test_a_batch_waits_for_the_next_chunk_when_its_instant_may_go_on_there() -> None:
    first = [("fluent", 0.0, "a", 1), ("fluent", 0.1, "a", 2), ("fluent", 0.1, "b", 3)]
    second = [("fluent", 0.1, "c", 4), ("fluent", 0.2, "a", 5)]
    read: list[str] = []

    def chunks():
        for name, chunk in (("first", first), ("second", second)):
            read.append(name)
            yield chunk

    batches = observed_batches(chunks(), 2)
    assert next(batches) == first + second[:1] and read == ["first", "second"]
    assert list(batches) == [second[1:]]


def test_reading_ahead_keeps_the_order_hands_on_errors_and_stops_with_its_reader() -> None:
    import threading

    from roll_learn.acquisition import _read_ahead

    chunks = [[("fluent", float(i), "f", i)] for i in range(50)]
    assert list(_read_ahead(iter(chunks), depth=2)) == chunks

    def broken():
        yield chunks[0]
        raise ValueError("a damaged chunk")

    got = []
    try:
        for chunk in _read_ahead(broken()):
            got.append(chunk)
    except ValueError as error:
        assert str(error) == "a damaged chunk"
    else:
        raise AssertionError("the reader's error was lost")
    assert got == chunks[:1]

    before = threading.active_count()
    reading = _read_ahead(iter(chunks), depth=1)
    next(reading)
    reading.close()  # the consumer stops early: the reader thread ends too
    assert threading.active_count() == before
