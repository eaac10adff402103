"""Learning problems: from stored experiences to a function registered in the executor.

`learn(problem_id, store, executor)` reads the problem from its spec, retrieves the parent
experiences from their experience class, converts them with the problem's own abstraction,
writes them through the problem's experience class (the form its learning system reads),
fits the learning system and registers the result as the routine's model.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from roll_exec.executor import Executor
from roll_exec.prolog import bridge
from roll_exec.values import encode

from .acquisition import ExperienceStore
from .errors import ConfigError
from .experience import Experience
from .learners import fit_learner, save_model


@dataclass(frozen=True)
class LearningProblem:
    """A learning problem as its spec declares it."""

    id: str
    routine: str
    kind: str
    parent: str
    inputs: list[str]
    outputs: list[str]
    system: str
    system_options: dict[str, Any]
    experience_class: str
    class_options: dict[str, Any]


def learning_problem(problem_id: str) -> LearningProblem:
    """The learning problem `problem_id` (e.g. go2pose_time_model) of the loaded specs."""
    routine, kind, parent, inputs, outputs, system, system_options, class_name, class_options = prolog_problem(problem_id)
    return LearningProblem(problem_id, routine, kind, parent, list(inputs), list(outputs), system,
                           dict(system_options), class_name, dict(class_options))


def prolog_problem(problem_id: str) -> tuple:
    info = bridge("py_problem_info", problem_id, fail=None)
    if info is None:
        raise ConfigError(f"no learning problem {problem_id!r} is loaded: load its spec first")
    return info


@dataclass(frozen=True)
class TrainingSet:
    X: np.ndarray
    y: np.ndarray
    experiences: list[Experience]


def training_set(problem: LearningProblem, experiences: Sequence[Experience]) -> TrainingSet:
    """The problem's inputs and outputs for stored parent experiences, through its abstraction."""
    rows = [(list(e.begin.items()), list(e.end.items())) for e in experiences]
    converted = bridge("py_problem_rows", problem.id, rows)
    kept, X, y = [], [], []
    for experience, row in zip(experiences, converted, strict=True):
        if not isinstance(row, tuple) or len(row) != 2:
            continue
        begin, end = dict(row[0]), dict(row[1])
        values = {**begin, **end}
        X.append([values[name] for name in problem.inputs])
        y.append([values[name] for name in problem.outputs])
        kept.append(Experience(experience.key, experience.begin_time, experience.end_time, begin, end))
    y_array = np.array(y, dtype=float).reshape(len(y), len(problem.outputs))
    return TrainingSet(np.array(X, dtype=float).reshape(len(X), len(problem.inputs)),
                       y_array[:, 0] if len(problem.outputs) == 1 else y_array, kept)


class LearnedFunction:
    """The learned model called as the routine's function: with the routine's arguments.

    The inputs are computed by the learning problem's input conversion in Prolog, from the
    sources it names: the call's arguments, the executor's fluents and its clock.
    """

    def __init__(self, problem: LearningProblem, model: Any, executor: Executor) -> None:
        self.problem = problem
        self.model = model
        self.executor = executor
        self.sources = list(bridge("py_model_input_sources", problem.id))

    def features(self, **arguments: Any) -> list[float]:
        values = [(var, self._source_value(source, arguments)) for var, source in self.sources]
        return list(bridge("py_model_input", self.problem.id, values))

    def __call__(self, **arguments: Any) -> float:
        return float(self.model.predict(np.array([self.features(**arguments)]))[0])

    def _source_value(self, source: Any, arguments: dict[str, Any]) -> Any:
        if source == "time":
            return self.executor.now
        kind, name = source
        if kind == "arg":
            if name not in arguments:
                raise TypeError(f"the {self.problem.id} needs the argument {name!r}")
            return encode(arguments[name])
        if kind == "fluent":
            return encode(self.executor.fluents[name].value)
        raise ConfigError(f"{self.problem.id}: cannot compute an input from {source!r}")


@dataclass(frozen=True)
class LearningResult:
    problem: LearningProblem
    function: LearnedFunction
    training: TrainingSet
    model_path: Path


def learn(problem_id: str, store: ExperienceStore, executor: Executor,
          min_examples: int = 10) -> LearningResult:
    """Learns the problem from the stored experiences and registers it in the executor."""
    problem = learning_problem(problem_id)
    training = training_set(problem, store[problem.parent].retrieve())
    model = fit_learner(problem.system, problem.system_options, training.X, training.y,
                        problem_id=problem.id, min_examples=min_examples)
    store.open_class(problem.id, problem.experience_class, problem.class_options).store(training.experiences)
    model_path = store.base_dir / f"{problem.id}.skops"
    save_model(model, model_path)
    return LearningResult(problem, register(problem, model, executor), training, model_path)


def register(problem: LearningProblem, model: Any, executor: Executor) -> LearnedFunction:
    """Makes a learned model the routine's function in an executor, where plans find it."""
    function = LearnedFunction(problem, model, executor)
    executor.models.register(problem.routine, problem.kind, function)
    return function
