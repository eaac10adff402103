"""Learned functions registered in the executor, where plans find them.

Each learning problem class (RoLL paper, 5.1) joins the plan in its own way, so the registry
keeps a function under its class, its routine and a name:

| class | registered as | a plan asks |
|---|---|---|
| prediction model | `("model", routine, kind)` | `models.get("go2pose", "time")(goal=pose)` |
| decision | `("decision", routine, parameter)` | `models.decide("pick_up", "arm", **situation)` |
| parameterisation | `("parameterisation", routine, "")` | `models.parameters("approach", **situation)` |
| control routine | `("control", routine, "")` | `models.controller("drive")`, called every tick |
| a user's class | `(class, routine, name)` | `models.function(class, routine, name)` |
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

LearnedFunction = Callable[..., Any]

MODEL, DECISION, PARAMETERISATION, CONTROL = "model", "decision", "parameterisation", "control"


class NoLearnedFunction(LookupError):
    """A plan asked for a learned function nothing has registered (yet)."""


class ModelRegistry:
    """Learned functions of routines, e.g. the time model of go2pose: `models.get("go2pose", "time")`.

    A function is called with the routine's own arguments (a goal pose), not with the
    features it was learned on; the learning problem's input conversion makes those.

    `register` replaces the function of that class, routine and name at once: a plan's next
    call uses the new one. Whether a new model should replace the one in use is decided
    before, by `roll_learn.problems.learn` (only when it validates at least as well).
    """

    def __init__(self) -> None:
        self._functions: dict[tuple[str, str, str], LearnedFunction] = {}

    # prediction models, by routine and kind
    def register(self, routine: str, kind: str, function: LearnedFunction) -> None:
        self.register_function(MODEL, routine, kind, function)

    def get(self, routine: str, kind: str) -> LearnedFunction | None:
        return self.function(MODEL, routine, kind)

    def __contains__(self, key: tuple[str, str]) -> bool:
        return (MODEL, *key) in self._functions

    def keys(self) -> list[tuple[str, str]]:
        """The (routine, kind) of every registered prediction model."""
        return [(routine, kind) for problem_class, routine, kind in self._functions if problem_class == MODEL]

    # any class
    def register_function(self, problem_class: str, routine: str, name: str, function: LearnedFunction) -> None:
        """Makes `function` the `problem_class` function of `routine` called `name`."""
        self._functions[(problem_class, routine, name)] = function

    def function(self, problem_class: str, routine: str, name: str = "") -> LearnedFunction | None:
        return self._functions.get((problem_class, routine, name))

    def functions(self) -> list[tuple[str, str, str]]:
        """The (class, routine, name) of every registered function."""
        return list(self._functions)

    def required(self, problem_class: str, routine: str, name: str = "") -> LearnedFunction:
        """The function, or NoLearnedFunction saying which one is missing."""
        function = self.function(problem_class, routine, name)
        if function is None:
            what = f"{problem_class} {name} of {routine}" if name else f"{problem_class} of {routine}"
            raise NoLearnedFunction(f"no {what} is registered: learn it first "
                                    f"(roll_learn.problems.learn, or use_decision_rule for a decision_function)")
        return function

    # what each class answers
    def decide(self, routine: str, parameter: str, **situation: Any) -> Any:
        """The alternative the decision function of `routine`'s `parameter` chooses."""
        return self.required(DECISION, routine, parameter)(**situation)

    def parameters(self, routine: str, **situation: Any) -> dict[str, Any]:
        """The parameters to call `routine` with, by name, as its parameterisation gives them."""
        return self.required(PARAMETERISATION, routine)(**situation)

    def controller(self, routine: str) -> LearnedFunction:
        """The learned control routine: called every tick, it returns the commands by name."""
        return self.required(CONTROL, routine)
