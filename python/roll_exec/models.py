"""Learned functions registered in the executor, where plans find them by routine and kind."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

LearnedFunction = Callable[..., Any]


class ModelRegistry:
    """Models of routines, e.g. the time model of go2pose: `models.get("go2pose", "time")`.

    A model is called with the routine's own arguments (a goal pose), not with the features it
    was learned on; the learning problem's input conversion makes those.

    `register` replaces the model of that routine and kind at once: a plan's next call uses
    the new one. Whether a new model should replace the one in use is decided before, by
    `roll_learn.problems.learn` (only when it validates at least as well).
    """

    def __init__(self) -> None:
        self._models: dict[tuple[str, str], LearnedFunction] = {}

    def register(self, routine: str, kind: str, function: LearnedFunction) -> None:
        self._models[(routine, kind)] = function

    def get(self, routine: str, kind: str) -> LearnedFunction | None:
        return self._models.get((routine, kind))

    def __contains__(self, key: tuple[str, str]) -> bool:
        return key in self._models

    def keys(self) -> list[tuple[str, str]]:
        """The (routine, kind) of every registered model."""
        return list(self._models)
