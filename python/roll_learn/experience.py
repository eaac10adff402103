"""An abstract experience: one episode's begin and end data, keyed by its anchor."""

from __future__ import annotations

from dataclasses import dataclass

Value = float | int | str


@dataclass(frozen=True)
class Experience:
    """One episode of an abstract automaton.

    `key` is (run id, task id of the episode's anchor) and identifies the episode: storing two
    experiences with the same key keeps one. `begin` and `end` map variable names to values.
    """

    key: tuple[str, int]
    begin_time: float
    end_time: float
    begin: dict[str, Value]
    end: dict[str, Value]
