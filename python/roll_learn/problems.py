"""Learning problems: from stored experiences to a function registered in the executor.

`learn(problem_id, store, executor)` reads the problem from its spec, retrieves the parent
experiences from their experience class, converts them with the problem's own abstraction,
writes them through the problem's experience class (the form its learning system reads),
fits the learning system on all but a held-out part of them, and saves the model with its
record (roll_learn.model_files), with its error per output beside its baseline's (the mean,
the majority class) and, for few experiences, k-fold cross-validation. The new model is put
in use only when it is better than its baseline and better beyond noise than the models in
use (the executor's and the models folder's) on the same held-out experiences; every
attempt is kept in the models folder's history. `load_models(folder, executor, problems)` registers the
saved models of an earlier run when the executor starts.
"""

from __future__ import annotations

import logging
import math
import numbers
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from roll_exec.executor import Executor
from roll_exec.prolog import bridge
from roll_exec.values import encode

from .acquisition import ExperienceStore
from . import learners
from .errors import ConfigError, DamagedModelFile, ModelFileError, NotEnoughExperiences
from .evaluation import (BASELINE_SYSTEMS, CROSS_VALIDATION_BELOW, FEW_HELD_OUT, SIGNIFICANCE, CrossValidation,
                         HeldOutScores, PairedComparison, baseline_name, cross_validate, held_out_scores,
                         paired_comparison, row_losses)
from .experience import Experience
from .learners import (NOMINAL, NUMERIC, UnseenNominalValue, fit_learner, input_categories, structure_of,
                       unseen_values)
from .locks import locked
from .model_files import (HistoryEntry, Key, ModelHistory, ModelRecord, read_model_file, save_model_file,
                          spec_hash)
from .problem_classes import DecisionRule, ProblemClass, is_decision_rule, load_decision_rule, problem_class
from .spec_checks import class_error, problem_mistakes, refuse

log = logging.getLogger(__name__)

DEFAULT_MIN_EXAMPLES = 10
DEFAULT_HELD_OUT_FRACTION = 0.25


@dataclass(frozen=True)
class LearningProblem:
    """A learning problem as its spec declares it, with where and in which version.

    `spec_sha256` is the content hash of its spec file as loaded; `experience_specs` are
    the (name, spec file, sha256) of the experiences it is computed from, raw one first.
    """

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
    spec_file: str = ""
    spec_line: int = 0
    spec_sha256: str = ""
    experience_specs: tuple[tuple[str, str, str], ...] = ()
    problem_class: str = "model"
    arguments: tuple[Any, ...] = ()
    results: tuple[str, ...] = ()
    converted: bool = False

    @property
    def where(self) -> str:
        """file:line of the spec term, for errors the spec is at fault for."""
        return f"{self.spec_file}:{self.spec_line}"

    @property
    def alternatives(self) -> list[Any]:
        """The alternatives of a decision(Routine, Parameter, Alternatives), else []."""
        return list(self.arguments[1]) if self.problem_class == "decision" else []

    def spec_versions(self) -> dict[str, tuple[str, str]]:
        """Name to (spec file, sha256) of every spec the problem depends on, its own too."""
        return {self.id: (self.spec_file, self.spec_sha256),
                **{name: (file, sha) for name, file, sha in self.experience_specs}}


def learning_problem(problem_id: str) -> LearningProblem:
    """The learning problem `problem_id` (e.g. go2pose_time_model) of the loaded specs."""
    (signature, routine, arguments, parent, inputs, outputs, system, system_options, class_name, class_options,
     results, converted) = prolog_problem(problem_id)
    spec_file, spec_line = bridge("py_spec_source", problem_id)
    chain = tuple((name, file, spec_hash(file)) for name, file in bridge("py_experience_chain", parent))
    problem = LearningProblem(problem_id, routine, "", parent, list(inputs), list(outputs), system,
                              dict(system_options), class_name, dict(class_options),
                              spec_file, int(spec_line), spec_hash(spec_file), chain,
                              signature, tuple(arguments), tuple(results), bool(converted))
    # the kind is the name the function is registered under: a model's Kind, a decision's Parameter
    kind = problem_class(signature).name_of(replace(problem, kind=_first_name(arguments)))
    return replace(problem, kind=kind)


def _first_name(arguments: Sequence[Any]) -> str:
    return arguments[0] if arguments and isinstance(arguments[0], str) else ""


def prolog_problem(problem_id: str) -> tuple:
    info = bridge("py_learning_problem", problem_id, fail=None)
    if info is None:
        raise ConfigError(f"no learning problem {problem_id!r} is loaded: load its spec first")
    return info


# -- training sets --------------------------------------------------------------------------

@dataclass(frozen=True)
class TrainingSet:
    """The problem's inputs X and outputs y, a row an experience; `left_out` the stored
    experiences that gave no row, each with why (a missing or NaN value, a failed abstraction)."""

    X: np.ndarray
    y: np.ndarray
    experiences: list[Experience]
    left_out: list[tuple[Key, str]] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.experiences)

    def keys(self) -> list[Key]:
        return [experience.key for experience in self.experiences]

    def subset(self, keys: Iterable[Key]) -> TrainingSet:
        """The rows of these experiences, in this set's order."""
        wanted = set(keys)
        rows = [i for i, experience in enumerate(self.experiences) if experience.key in wanted]
        return TrainingSet(self.X[rows], self.y[rows], [self.experiences[i] for i in rows])


def training_set(problem: LearningProblem, experiences: Sequence[Experience]) -> TrainingSet:
    """The problem's inputs and outputs for stored parent experiences, through its abstraction.

    An input is nominal when most experiences have a symbol there (true and false are the
    symbols "true" and "false"), else numeric. An experience whose abstraction fails, or that
    lacks an input or output, has NaN or infinity there, or has a number where the input is
    nominal or a symbol where it is numeric, gives no row; it is listed in `left_out` with the
    reason. X is an object array when some input is nominal, else floats.
    """
    rows = [(list(e.begin.items()), list(e.end.items())) for e in experiences]
    converted = bridge("py_problem_rows", problem.id, rows)
    computed, left_out = [], []
    for experience, row in zip(experiences, converted, strict=True):
        if not isinstance(row, list):  # error-Message: its abstraction failed
            left_out.append((experience.key, f"its abstraction failed: {_error_text(row)}"))
        else:
            computed.append((experience, dict(row[0]), dict(row[1])))
    kinds = _input_kinds(problem, [{**begin, **end} for _, begin, end in computed])
    kept, X, y = [], [], []
    for experience, begin, end in computed:
        values = {**begin, **end}
        fault = _row_fault(problem, values, kinds)
        if fault is not None:
            left_out.append((experience.key, fault))
            continue
        X.append([_symbol(values[name]) if kinds[name] == NOMINAL else values[name] for name in problem.inputs])
        y.append([values[name] for name in problem.outputs])
        kept.append(Experience(experience.key, experience.begin_time, experience.end_time, begin, end,
                               experience.provenance))
    if left_out:
        log.warning("%s: %d of %d experiences left out, e.g. %s: %s", problem.id, len(left_out),
                    len(experiences), *left_out[0])
    dtype = object if NOMINAL in kinds.values() else float
    return TrainingSet(np.array(X, dtype=dtype).reshape(len(X), len(problem.inputs)),
                       _targets(y, len(problem.outputs)), kept, left_out)


def _input_kinds(problem: LearningProblem, rows: list[dict[str, Any]]) -> dict[str, str]:
    """Each input's kind: nominal where most of the values present are symbols."""
    def kind(name: str) -> str:
        present = [row[name] for row in rows if row.get(name) is not None]
        symbols = sum(isinstance(value, str | bool) for value in present)
        return NOMINAL if symbols > len(present) - symbols else NUMERIC
    return {name: kind(name) for name in problem.inputs}


def _error_text(row: Any) -> str:
    if isinstance(row, tuple) and len(row) == 2 and row[0] == "error":
        return str(row[1])
    return repr(row)


def _row_fault(problem: LearningProblem, values: dict[str, Any], kinds: dict[str, str]) -> str | None:
    """Why these values cannot be a training row, or None: a numeric input must be a finite
    number, a nominal one a symbol; outputs finite numbers or symbols (the classes of a
    classifier), a decision's one of its alternatives."""
    alternatives = problem.alternatives
    if alternatives and values.get(problem.outputs[0]) not in [*alternatives, None]:
        return f"{problem.outputs[0]} is {values[problem.outputs[0]]!r}, not one of the alternatives {alternatives}"
    for name in [*problem.inputs, *problem.outputs]:
        value = values.get(name)
        if value is None:
            return f"{name} is missing"
        if kinds.get(name) == NOMINAL:
            if not isinstance(value, str | bool):
                return f"{name} is {value!r}, not a symbol as in the other experiences"
        elif isinstance(value, str):
            if name in problem.inputs:
                return f"{name} is {value!r}, not a number"
        elif not isinstance(value, int | float):
            return f"{name} is {value!r}, not a number"
        elif not math.isfinite(value):
            return f"{name} is {value}"
    return None


def _targets(y: list[list[Any]], outputs: int) -> np.ndarray:
    # true and false are classes (a success), not the numbers 1 and 0
    values = [v for row in y for v in row]
    if all(not isinstance(v, str | bool) for v in values):
        dtype: Any = float
    elif all(isinstance(v, bool) for v in values):
        dtype = bool  # scikit-learn takes booleans as two classes, not as objects of unknown type
    else:
        dtype, y = object, [[_symbol(v) for v in row] for row in y]
    array = np.array(y, dtype=dtype).reshape(len(y), outputs)
    return array[:, 0] if outputs == 1 else array


def _symbol(value: Any) -> Any:
    """true and false among symbols are the symbols, as Prolog writes them."""
    return ("true" if value else "false") if isinstance(value, bool) else value


# -- learned functions ----------------------------------------------------------------------

class LearnedFunction:
    """The learned model called as the routine's function: with the routine's arguments.

    The inputs are computed by the learning problem's input conversion in Prolog, from the
    sources it names: the call's arguments, the executor's fluents and its clock. What a
    call returns is the problem class's answer (roll_learn.problem_classes): a prediction, a
    success probability, an alternative, parameters or commands. `record` says what the
    model was learned from (None for a model registered by hand), `path` the file it is
    kept in.
    """

    def __init__(self, problem: LearningProblem, model: Any, executor: Executor,
                 record: ModelRecord | None = None, path: Path | None = None) -> None:
        self.problem = problem
        self.model = model
        self.executor = executor
        self.record = record
        self.path = path
        self.problem_class: ProblemClass = problem_class(problem.problem_class)
        self.sources = list(bridge("py_model_input_sources", problem.id))

    def features(self, **arguments: Any) -> list[Any]:
        values = [(var, self._source_value(source, arguments)) for var, source in self.sources]
        return list(bridge("py_model_input", self.problem.id, values))

    def __call__(self, **arguments: Any) -> Any:
        return self.problem_class.answer(self, self.feature_row(self.features(**arguments)))

    def feature_row(self, features: Sequence[Any]) -> np.ndarray:
        """The features as the model learned them: a nominal input as the symbol (true and false
        as "true" and "false"), one it never saw refused with UnseenNominalValue naming it."""
        categories = input_categories(self.model)
        if not categories:
            return np.array([self._number(i, value) for i, value in enumerate(features)], dtype=float)
        row = np.array([_symbol(value) if i in categories else self._number(i, value)
                        for i, value in enumerate(features)], dtype=object)
        unseen = unseen_values(self.model, row.reshape(1, -1))
        if unseen:
            _, column, value = unseen[0]
            raise UnseenNominalValue(self.problem.id, self.problem.inputs[column], value, categories[column])
        return row

    def _number(self, column: int, value: Any) -> float:
        if isinstance(value, numbers.Real) and not isinstance(value, bool):
            return float(value)
        raise ConfigError(f"{self.problem.id}: input {self.problem.inputs[column]} is {value!r}, "
                          "but the model learned it as a number")

    def outputs(self, features: np.ndarray) -> dict[str, Any]:
        """The results for one row of features by name, in the order of the output conversion:
        the model's outputs, through the conversion's expressions where the spec has them."""
        prediction = np.asarray(self.model.predict(features.reshape(1, -1))).reshape(-1)
        learned = {name: _plain(value) for name, value in zip(self.problem.outputs, prediction, strict=True)}
        if not self.problem.converted:
            return learned
        return dict(bridge("py_model_output", self.problem.id, list(learned.items())))

    def _source_value(self, source: Any, arguments: dict[str, Any]) -> Any:
        if source == "time":
            return self.executor.now
        kind, name = source
        if kind == "arg":
            if name not in arguments:
                raise TypeError(f"the {self.problem.id} needs the argument {name!r}")
            return encode(arguments[name])
        if kind == "fluent":
            if name not in self.executor.fluents:
                raise ConfigError(f"{self.problem.id} reads the fluent {name}, which the executor does not have")
            return encode(self.executor.fluents[name].value)
        raise ConfigError(f"{self.problem.id}: cannot compute an input from {source!r}")


def _plain(value: Any) -> Any:
    """A number as a float, a symbol as it is."""
    return float(value) if isinstance(value, int | float | np.number) and not isinstance(value, bool) else value


def register(problem: LearningProblem, model: Any, executor: Executor, record: ModelRecord | None = None,
             path: Path | None = None) -> LearnedFunction:
    """Makes a learned model the routine's function in an executor, where plans find it: under
    its class, routine and kind (a model's Kind, a decision's Parameter), then wherever the
    class integrates it."""
    function = LearnedFunction(problem, model, executor, record, path)
    executor.models.register_function(problem.problem_class, problem.routine, problem.kind, function)
    if function.problem_class.integrate is not None:
        function.problem_class.integrate(function, executor)
    return function


def registered_function(problem: LearningProblem, executor: Executor) -> LearnedFunction | None:
    """The function registered for the problem's class, routine and kind, if it is this problem's."""
    function = executor.models.function(problem.problem_class, problem.routine, problem.kind)
    if isinstance(function, LearnedFunction) and function.problem.id == problem.id:
        return function
    return None


# -- learning -------------------------------------------------------------------------------

@dataclass(frozen=True)
class LearningResult:
    """What `learn` did. `model` and `record` are the new model's; `function` is the one
    registered after learning: the new model if `replaced`, else the model in use that stays
    (None when there is none: a first model refused as no better than its baseline).
    `reason` says why; `model_path` is the file of the model in use. `scores` are the new
    model's and its baseline's on the held-out experiences, per output; `cross_validation`
    the k-fold figures over every experience when there are few (else None); `refused` says
    the model was not put in use because it is no better than its baseline."""

    problem: LearningProblem
    function: LearnedFunction | None
    training: TrainingSet
    validation: TrainingSet
    model_path: Path | None
    model: Any
    record: ModelRecord
    replaced: bool
    previous_error: float | None
    reason: str
    scores: HeldOutScores | None = None
    cross_validation: CrossValidation | None = None
    refused: bool = False

    @property
    def validation_error(self) -> float:
        """The held-out error of the first output (each output's is in `errors`)."""
        return self.record.validation_error

    @property
    def errors(self) -> dict[str, float]:
        """Each output's held-out error, in the output's unit."""
        return dict(self.record.output_errors)

    def describe(self) -> list[str]:
        """What was learned, how well against the baseline, and whether it is in use, as lines."""
        lines = [f"learned {self.problem.id} ({self.problem.system}) from {len(self.training)} experiences, "
                 f"{len(self.validation)} held out"]
        if self.scores is not None:
            scores = self.scores
            lines += [f"  held out ({len(self.validation)}): {name}: {_metric_words(scores.metric)} "
                      f"{number_text(scores.errors[name])} (predicting {scores.baseline}: "
                      f"{number_text(scores.baseline_errors[name])}), {scores.fit_name} {number_text(scores.fit[name])}" for name in self.problem.outputs]
        if (cv := self.cross_validation) is not None:
            lines += [f"  cross-validation ({cv.folds} folds over {cv.rows}): {name}: "
                      f"{_metric_words(self.record.metric)} {number_text(cv.errors[name])} "
                      f"(predicting {baseline_name(self.validation.y)}: {number_text(cv.baseline_errors[name])})"
                      for name in self.problem.outputs]
        verdict = "now in use" if self.replaced else "not in use"
        in_use = f"; model in use: {self.model_path}" if self.model_path is not None else "; no model in use"
        return [*lines, f"  {self.reason}; {verdict}{in_use}"]


def _metric_words(metric: str) -> str:
    return {"mean_absolute_error": "mean absolute error", "error_rate": "error rate"}.get(metric, metric)


def number_text(value: float | None) -> str:
    """A figure as roll prints it: four significant digits, no float noise."""
    return "n/a" if value is None else f"{value:.4g}"


def learn(problem_id: str, store: ExperienceStore, executor: Executor, min_examples: int = DEFAULT_MIN_EXAMPLES,
          *, models_dir: str | os.PathLike[str] | None = None,
          held_out_fraction: float = DEFAULT_HELD_OUT_FRACTION, force: bool = False) -> LearningResult:
    """Learns the problem from the stored experiences; puts it in use if it is better than its
    baseline and better beyond noise than the model in use.

    `min_examples` is how many usable experiences (training and held-out) it needs;
    `held_out_fraction` of the experiences the models in use have not seen are held out to
    validate them all. The models in use are the executor's and the models folder's
    (`<problem>.skops`); the new model replaces them only when a one-sided paired t-test on
    the per-row errors of the same held-out experiences finds it better at the 5 % level
    (roll_learn.evaluation.paired_comparison), and it is put in use only when its error is
    below its baseline's (the training mean, the majority class) on every output.
    `force=True` puts it in use whatever the comparisons say. Models and their history go to
    `models_dir`, by default the store's folder's `models/`. Raises a RollError naming the
    problem (NotEnoughExperiences, UninformativeExperiences, UnseenNominalValue, ConfigError
    with the spec's file:line, first the mistakes roll_learn.spec_checks finds in its spec);
    the model in use then stays, and the failure is in the history.
    """
    if not 0.0 < held_out_fraction < 1.0:
        raise ValueError(f"held_out_fraction must lie between 0 and 1, not {held_out_fraction}")
    history = ModelHistory(Path(models_dir) if models_dir is not None else store.base_dir / "models")
    try:
        refuse(problem_mistakes(problem_id, probe=False))  # the experience class is opened next
        problem = learning_problem(problem_id)
        return _learn(problem, store, executor, min_examples, history, held_out_fraction, force)
    except Exception as error:
        _record_failure(history, problem_id, executor, error)
        raise


def _learn(problem: LearningProblem, store: ExperienceStore, executor: Executor, min_examples: int,
           history: ModelHistory, held_out_fraction: float, force: bool) -> LearningResult:
    everything = training_set(problem, store[problem.parent].retrieve())
    _check_enough(problem, everything, min_examples)
    incumbents = _models_in_use(problem, executor, history)
    comparable = [incumbent.record for incumbent in incumbents if incumbent.comparable]
    training, validation = split_held_out(everything, comparable, held_out_fraction, problem.id)
    model = _fit(problem, training)
    if (check := problem_class(problem.problem_class).check) is not None:
        check(problem, model)
    _check_answerable(problem, model, validation)
    scores = held_out_scores(model, problem.outputs, training.X, training.y, validation.X, validation.y)
    cross_validation = _cross_validation(problem, everything)
    _warn_if_few(problem, validation, cross_validation)
    _problem_class(problem, store).store(everything.experiences)
    record = _record(problem, model, training, validation, scores, cross_validation)
    verdict = _verdict(problem, incumbents, validation, scores, force)
    history.folder.mkdir(parents=True, exist_ok=True)
    with locked(history.path):  # a learner in another process would take the same history/ number
        kept_file = history.next_file(problem.id)
        save_model_file(model, record, kept_file)
        if verdict.replace:
            function: LearnedFunction | None = _put_in_use(problem, model, record, executor, history)
        else:
            function = _staying_in_use(problem, incumbents, executor)
        history.append(HistoryEntry(problem.id, record.learned_at, verdict.outcome, verdict.reason,
                                    record.validation_error, verdict.previous_error, len(training), len(validation),
                                    str(kept_file.relative_to(history.folder)), executor.now,
                                    errors=scores.errors, baseline_errors=scores.baseline_errors))
    log.info("%s: %s", problem.id, verdict.reason)
    return LearningResult(problem, function, training, validation, function.path if function else None, model,
                          record, verdict.replace, verdict.previous_error, verdict.reason, scores,
                          cross_validation, verdict.outcome == "refused")


@dataclass(frozen=True)
class _InUse:
    """A model in use that a new one must beat: the executor's or the models folder's.
    `comparable` is whether it was learned with the problem's present specs and maps the same
    inputs to the same outputs; `why_not` says why not."""

    name: str
    model: Any
    record: ModelRecord | None
    path: Path | None
    function: LearnedFunction | None
    comparable: bool
    why_not: str = ""


def _models_in_use(problem: LearningProblem, executor: Executor, history: ModelHistory) -> list[_InUse]:
    """The executor's model of the problem, and the models folder's model in use if it is
    another (a plan's executor may not have loaded it)."""
    found = []
    function = registered_function(problem, executor)
    if function is not None:
        comparable = _comparable_record(problem, function)
        why = "has no record" if function.record is None else "was learned with another version of the specs"
        found.append(_InUse("the model in use", function.model, function.record, function.path, function,
                            comparable is not None, "" if comparable else why))
    path = history.current_file(problem.id)
    if not path.exists() or (function is not None and function.path is not None and function.path == path):
        return found
    try:
        estimator, record = read_model_file(path)
    except ModelFileError as error:
        log.warning("the model in use is not compared with: %s", error)
        return found
    if function is not None and function.record == record:
        return found
    try:
        _check_fits(path, record, problem)
        why = ""
    except ModelFileError as error:
        why = str(error).removeprefix(f"{path}: ").removeprefix(str(path)).strip()
    found.append(_InUse(f"the model in use in {path}", estimator, record, path, None, not why, why))
    return found


def _staying_in_use(problem: LearningProblem, incumbents: Sequence[_InUse], executor: Executor
                    ) -> LearnedFunction | None:
    """The model that stays in use when the new one is not put in use: the executor's, else
    the models folder's, registered in the executor, so the plan uses what was kept."""
    for incumbent in incumbents:
        if incumbent.function is not None:
            return incumbent.function
    for incumbent in incumbents:
        if incumbent.comparable:
            return register(problem, incumbent.model, executor, incumbent.record, incumbent.path)
    return None


def _cross_validation(problem: LearningProblem, data: TrainingSet) -> CrossValidation | None:
    """k-fold figures over every experience, when there are too few for one held-out set to say much."""
    if len(data) >= CROSS_VALIDATION_BELOW:
        return None

    def fit(X: np.ndarray, y: np.ndarray) -> Any:
        return learners.fit_learner(problem.system, problem.system_options, X, y, problem_id=problem.id,
                                    min_examples=1, structure=structure_of(X, y, problem.inputs, problem.outputs))

    return cross_validate(fit, data.X, data.y, problem.outputs)


def _warn_if_few(problem: LearningProblem, validation: TrainingSet, cross_validation: CrossValidation | None) -> None:
    if len(validation) >= FEW_HELD_OUT:
        return
    steadier = (f"; the {cross_validation.folds}-fold cross-validation over {cross_validation.rows} is steadier"
                if cross_validation is not None else "")
    log.warning("%s: only %d held-out experiences, so its validation figures are rough%s", problem.id,
                len(validation), steadier)


def _put_in_use(problem: LearningProblem, model: Any, record: ModelRecord, executor: Executor,
                history: ModelHistory) -> LearnedFunction:
    """Saves the model as the problem's model in use, then registers it: a model that could
    not be saved is never in use, so the next start loads what the plan used."""
    current = history.current_file(problem.id)
    save_model_file(model, record, current)
    return register(problem, model, executor, record, current)


def _problem_class(problem: LearningProblem, store: ExperienceStore) -> Any:
    """The problem's own experience class, the form its learning system reads."""
    try:
        return store.open_class(problem.id, problem.experience_class, problem.class_options)
    except ConfigError as error:
        raise ConfigError(class_error(f"{problem.where}: learning problem {problem.id}", problem.experience_class,
                                      error)) from None


def _check_enough(problem: LearningProblem, data: TrainingSet, min_examples: int) -> None:
    if len(data) >= max(min_examples, 2):  # one to fit on, one to validate on, at least
        return
    message = f"learning {problem.id} needs at least {max(min_examples, 2)} experiences, has {len(data)}"
    if data.left_out:
        shown = "; ".join(f"{key}: {why}" for key, why in data.left_out[:3])
        message += f" ({len(data.left_out)} more left out: {shown}{'; ...' if len(data.left_out) > 3 else ''})"
    raise NotEnoughExperiences(message)


def _check_answerable(problem: LearningProblem, model: Any, validation: TrainingSet) -> None:
    """A held-out experience with a symbol the training ones never had cannot validate the model."""
    unseen = unseen_values(model, validation.X)
    if unseen:
        row, column, value = unseen[0]
        name = problem.inputs[column]
        raise UnseenNominalValue(f"learning {problem.id}", name, value, input_categories(model)[column],
                                 where=f" in the held-out experience {validation.experiences[row].key}",
                                 advice=f"it needs more experiences with {name} = {value!r}, to learn from "
                                        "as well as to validate on")


def _fit(problem: LearningProblem, training: TrainingSet) -> Any:
    try:
        # how many experiences are enough was checked before the held-out ones were set apart
        return fit_learner(problem.system, problem.system_options, training.X, training.y,
                           problem_id=problem.id, min_examples=1,
                           structure=structure_of(training.X, training.y, problem.inputs, problem.outputs))
    except ConfigError as error:
        raise ConfigError(f"{problem.where}: learning problem {problem.id}: {error}") from None
    except (ValueError, TypeError) as error:  # the data is checked: what is left are the options
        raise ConfigError(f"{problem.where}: learning problem {problem.id}: learning system "
                          f"{problem.system} refused its options: {error}") from error


def split_held_out(data: TrainingSet, in_use: ModelRecord | Sequence[ModelRecord] | None, fraction: float,
                   problem_id: str) -> tuple[TrainingSet, TrainingSet]:
    """Training and held-out experiences for a new model, fair to the models in use.

    The held-out set is the models in use's (those still stored) and, of the experiences none
    of them has seen, every 1/fraction-th in time order: so no model was fit on any held-out
    experience and all are validated on the same ones.
    """
    records = [in_use] if isinstance(in_use, ModelRecord) else list(in_use or ())
    available = set(data.keys())
    held = {key for record in records for key in record.held_out} & available
    seen = {key for record in records for key in (*record.experiences, *record.held_out)}
    unseen = sorted((e for e in data.experiences if e.key not in seen), key=lambda e: (e.begin_time, str(e.key)))
    step = max(2, round(1.0 / fraction))
    held |= {e.key for i, e in enumerate(unseen) if i % step == step - 1}
    if not held and unseen:
        held.add(unseen[-1].key)
    training = data.subset(available - held)
    if not held or not len(training):
        raise NotEnoughExperiences(f"learning {problem_id}: no experience is left to "
                                   f"{'validate on' if not held else 'fit on'}")
    return training, data.subset(held)


def _comparable_record(problem: LearningProblem, in_use: LearnedFunction | None) -> ModelRecord | None:
    """The record of the model in use if it was learned with the problem's present specs."""
    if in_use is None or in_use.record is None:
        return None
    return in_use.record if in_use.record.spec_versions() == problem.spec_versions() else None


@dataclass(frozen=True)
class _Verdict:
    replace: bool
    outcome: str  # a HistoryEntry's
    reason: str
    previous_error: float | None = None


def _verdict(problem: LearningProblem, incumbents: Sequence[_InUse], validation: TrainingSet,
             scores: HeldOutScores, force: bool) -> _Verdict:
    """Whether to put the new model in use, why, and the error of the model in use on the same
    held-out experiences: against the models in use first, then against the baseline."""
    against_in_use = _against_models_in_use(problem, incumbents, validation, scores)
    if not against_in_use.replace:
        if not force:
            return against_in_use
        against_in_use = replace(against_in_use, reason=f"{against_in_use.reason}; put in use all the same, as forced")
    if scores.beats_baseline() or problem.system in BASELINE_SYSTEMS:
        return replace(against_in_use, replace=True, outcome="registered")
    figures = ", ".join(f"{name} {number_text(scores.errors[name])} against {number_text(scores.baseline_errors[name])}"
                        for name in problem.outputs)
    against = f"no better than predicting {scores.baseline}: {figures} on the same {len(validation)} held-out experiences"
    if force:
        return replace(against_in_use, replace=True, outcome="registered",
                       reason=f"{against_in_use.reason}; {against}, put in use as forced")
    return replace(against_in_use, replace=False, outcome="refused",
                   reason=f"{against_in_use.reason}; but {against}: refused, the model is kept in the history only "
                          "(--force, or force=True, puts it in use)")


def _against_models_in_use(problem: LearningProblem, incumbents: Sequence[_InUse], validation: TrainingSet,
                           scores: HeldOutScores) -> _Verdict:
    first = problem.outputs[0]
    error = scores.errors[first]
    if not incumbents:
        return _Verdict(True, "registered", f"the first model, validation error {number_text(error)}")
    comparable = [incumbent for incumbent in incumbents if incumbent.comparable]
    if not comparable:
        incumbent = incumbents[0]
        return _Verdict(True, "registered", f"{incumbent.name} {incumbent.why_not}; the new one validates "
                                            f"{number_text(error)}")
    previous_error, unanswering, beaten = None, [], []
    for incumbent in comparable:
        unanswerable = unseen_values(incumbent.model, validation.X)
        if unanswerable:  # it cannot be validated on them, so it cannot stay
            _, column, value = unanswerable[0]
            unanswering.append(f"{incumbent.name} never saw {problem.inputs[column]} = {value!r} of the held-out "
                               "experiences")
            continue
        losses = row_losses(incumbent.model.predict(validation.X), validation.y)
        previous = float(losses[:, 0].mean())
        previous_error = previous if previous_error is None else previous_error
        comparison = paired_comparison(scores.losses, losses, problem.outputs)
        if not comparison.better_beyond_noise():
            return _Verdict(False, "kept", _not_better(problem, incumbent.name, error, previous, comparison), previous)
        beaten.append(f"{incumbent.name} {number_text(previous)} (paired t-test p = {comparison.p_value():.2g})")
    if beaten:
        tested = (f"validates {number_text(error)}; {'; '.join(beaten)} on the same {len(validation)} held-out "
                  "experiences: better beyond noise, replaced")
    else:
        tested = f"the new one validates {number_text(error)}: replaced"
    return _Verdict(True, "registered", "; ".join([*unanswering, tested]), previous_error)


def _not_better(problem: LearningProblem, name: str, error: float, previous: float,
                comparison: PairedComparison) -> str:
    worse = error > previous and not math.isclose(error, previous, rel_tol=1e-9, abs_tol=1e-12)
    how = f"worse than {name}'s {number_text(previous)}" if worse else f"{name} {number_text(previous)}"
    if comparison.rows < 2:
        noise = "one held-out experience cannot show a difference beyond noise"
    else:
        noise = (f"not better beyond noise on the same {comparison.rows} held-out experiences "
                 f"(paired t-test p = {comparison.p_value():.2g}, {SIGNIFICANCE:g} needed)")
    return f"validates {number_text(error)}, {how}: {noise}; kept the latter"


def _record(problem: LearningProblem, model: Any, training: TrainingSet, validation: TrainingSet,
            scores: HeldOutScores, cross_validation: CrossValidation | None) -> ModelRecord:
    categories = input_categories(model)
    return ModelRecord(problem=problem.id, routine=problem.routine, kind=problem.kind,
                       inputs=tuple(problem.inputs), outputs=tuple(problem.outputs),
                       input_kinds={name: NOMINAL if i in categories else NUMERIC
                                    for i, name in enumerate(problem.inputs)},
                       categories={problem.inputs[i]: list(values) for i, values in categories.items()},
                       spec_file=problem.spec_file, spec_sha256=problem.spec_sha256,
                       experience_specs=problem.experience_specs, system=problem.system,
                       system_options=dict(problem.system_options),
                       experiences=tuple(training.keys()), held_out=tuple(validation.keys()),
                       validation_error=scores.errors[problem.outputs[0]], metric=scores.metric,
                       learned_at=datetime.now(UTC).isoformat(timespec="seconds"),
                       output_errors=dict(scores.errors), baseline_errors=dict(scores.baseline_errors),
                       fit_scores=dict(scores.fit),
                       cross_validation=cross_validation.to_dict() if cross_validation else None)


def _record_failure(history: ModelHistory, problem_id: str, executor: Executor, error: Exception) -> None:
    try:
        history.append(HistoryEntry(problem_id, datetime.now(UTC).isoformat(timespec="seconds"), "failed",
                                    f"{type(error).__name__}: {error}", executor_time=executor.now))
    except OSError as unwritable:  # the learning error matters more than its history
        log.warning("%s: the failure could not be written to %s: %s", problem_id, history.path, unwritable)


# -- model files ----------------------------------------------------------------------------

def read_model(path: str | os.PathLike[str], problem: LearningProblem | str, *,
               extra_trusted: Sequence[str] = ()) -> tuple[Any, ModelRecord]:
    """The estimator and record of a model file, checked against the loaded learning problem.

    Raises ModelFileError (naming the file and what is wrong) for a corrupt file or one that
    is not a model, a model of another problem, or one learned with another version of the
    problem's specs (a content hash differs) or other inputs.
    """
    problem = learning_problem(problem) if isinstance(problem, str) else problem
    estimator, record = read_model_file(path, extra_trusted=extra_trusted)
    _check_fits(Path(path), record, problem)
    return estimator, record


def _check_fits(path: Path, record: ModelRecord, problem: LearningProblem) -> None:
    if record.problem != problem.id:
        raise ModelFileError(path, f"is a model of {record.problem}, not of {problem.id}")
    learned, loaded = record.spec_versions(), problem.spec_versions()
    for name, (file, sha) in learned.items():
        if name not in loaded:
            raise ModelFileError(path, f"was learned from {name} ({file}), which {problem.id} no longer uses: "
                                       f"learn {problem.id} again")
        if loaded[name][1] != sha:
            raise ModelFileError(path, f"was learned with another version of the spec of {name}: {file} had "
                                       f"sha256 {sha[:12]}..., {loaded[name][0]} as loaded has "
                                       f"{loaded[name][1][:12]}...: learn {problem.id} again")
    if set(loaded) != set(learned):
        raise ModelFileError(path, f"was learned from {', '.join(sorted(learned))}; {problem.id} now uses "
                                   f"{', '.join(sorted(loaded))}: learn it again")
    if list(record.inputs) != problem.inputs or list(record.outputs) != problem.outputs:
        raise ModelFileError(path, f"maps {list(record.inputs)} to {list(record.outputs)}; {problem.id} maps "
                                   f"{problem.inputs} to {problem.outputs}")


@dataclass
class LoadedModels:
    """What `load_models` did: the functions it registered (learned functions, and decision
    rules), the files it refused and why (each message names the file), of those the damaged
    ones (not what roll saved: learning again replaces them), and the problems that had no file."""

    registered: dict[str, LearnedFunction | DecisionRule] = field(default_factory=dict)
    refused: dict[str, str] = field(default_factory=dict)
    missing: list[str] = field(default_factory=list)
    damaged: dict[str, DamagedModelFile] = field(default_factory=dict)


def load_models(folder: str | os.PathLike[str], executor: Executor, problems: Iterable[str], *,
                extra_trusted: Sequence[str] = ()) -> LoadedModels:
    """Registers in `executor` the saved model of each learning problem in `problems`.

    The model of a problem is `<folder>/<problem>.skops`, the model `learn` put in use there;
    an id may also be a decision_function's, whose rule file `use_decision_rule(...,
    models_dir=folder)` saved there.
    A file that cannot be used (corrupt, of another problem, learned with another version of
    the specs) is refused, logged and reported, and the others are still loaded; a problem
    without a file is reported as missing. The specs must be loaded first.
    """
    report = LoadedModels()
    history = ModelHistory(folder)
    for problem_id in problems:
        path = history.current_file(problem_id)
        try:
            if is_decision_rule(problem_id):
                if path.exists():
                    report.registered[problem_id] = load_decision_rule(path, problem_id, executor)
                else:
                    report.missing.append(problem_id)
                continue
            problem = learning_problem(problem_id)
            if not path.exists():
                report.missing.append(problem_id)
                continue
            estimator, record = read_model(path, problem, extra_trusted=extra_trusted)
        except ConfigError as error:
            message = str(error) if isinstance(error, ModelFileError) else f"{path}: {error}"
            log.warning("model not loaded: %s", message)
            report.refused[problem_id] = message
            if isinstance(error, DamagedModelFile):
                report.damaged[problem_id] = error
            continue
        report.registered[problem_id] = register(problem, estimator, executor, record, path)
    return report
