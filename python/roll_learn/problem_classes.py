"""Learning problem classes (RoLL paper, 5.1): the signature of a learned function and how its
result joins the plan.

A spec names the class in `function(Signature)`; the class decides what a call of the learned
function returns (`answer`), which is its signature's result, and where plans find it (the
registry key in `executor.models`, then `integrate`):

| spec | the function returns | a plan asks |
|---|---|---|
| `function(model(go2pose, time))` | the prediction (several: a dict) | `models.get("go2pose", "time")(goal=...)` |
| `function(model(pick_up, success))` | the probability of the class true | `models.get("pick_up", "success")(...)` |
| `function(decision(pick_up, arm, [left, right]))` | the likeliest alternative | `models.decide("pick_up", "arm", ...)` |
| `function(parameterisation(approach))` | the parameters, a dict | `models.parameters("approach", ...)` |
| `function(control(drive))` | the commands, a dict, every tick | `models.controller("drive")` |

`decision_function(function(decision(R, P, Alts)), minimise(model(R, K)))` learns nothing of
its own: `use_decision_rule(id, executor)` registers a `DecisionRule`, which calls the
registered prediction model once for each alternative and returns the best; with
`models_dir=` it is saved beside the models, and `load_models` registers it again on start.

A user adds a class with `register_problem_class(name, arity, answer, ...)`; specs may then
write `function(name(Routine, Arg, ...))` (docs/specs.md has an example).
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from roll_exec.models import CONTROL, DECISION, MODEL, PARAMETERISATION
from roll_exec.prolog import bridge

from .errors import ConfigError, ModelFileError
from .learners import class_probability
from .model_files import ModelHistory, RuleRecord, read_rule_file, save_rule_file, spec_hash

if TYPE_CHECKING:
    from roll_exec.executor import Executor

    from .problems import LearnedFunction, LearningProblem

SUCCESS = "success"
TRUE_CLASSES = (True, "true")
"""The class a success probability is of: true as Prolog gives it to Python, or the symbol."""

Answer = Callable[["LearnedFunction", np.ndarray], Any]


@dataclass(frozen=True)
class ProblemClass:
    """A learning problem class: `function(name(Routine, ...))` of `arity` arguments in specs.

    `answer(function, features)` is what a call of the learned function returns, from one
    row of features (`function.model` is the fitted estimator, `function.outputs(features)`
    its predicted outputs through the spec's output conversion, by name). `name_of(problem)`
    is the name it is registered under beside its class and routine (`executor.models.
    function(class, routine, name)`); `integrate(function, executor)`, if given, is called
    after registering, to put it anywhere else a plan looks. `check(problem, model)` may
    refuse a fitted model the class cannot answer with (raise ConfigError).
    """

    name: str
    arity: int
    answer: Answer
    name_of: Callable[[LearningProblem], str] = lambda problem: ""
    integrate: Callable[[LearnedFunction, Executor], None] | None = None
    check: Callable[[LearningProblem, Any], None] | None = None


# -- the built-in classes --------------------------------------------------------------------

def predicted(function: LearnedFunction, features: np.ndarray) -> Any:
    """The outputs: one value alone, several as a dict in the order of the output conversion."""
    outputs = function.outputs(features)
    return next(iter(outputs.values())) if len(outputs) == 1 else outputs


def model_answer(function: LearnedFunction, features: np.ndarray) -> Any:
    if function.problem.kind == SUCCESS:
        return success_probability(function.model, features)
    return predicted(function, features)


def success_probability(model: Any, features: np.ndarray) -> float:
    classes = np.asarray(model.classes_).tolist()
    value = next((c for c in TRUE_CLASSES if c in classes), None)
    if value is None:  # it learned from failures only; the check at learning refuses that
        return 0.0
    return float(class_probability(model, features.reshape(1, -1), value)[0])


def check_model(problem: LearningProblem, model: Any) -> None:
    """A success model must give the probability of true."""
    if problem.kind != SUCCESS:
        return
    if not callable(getattr(model, "predict_proba", None)):
        raise ConfigError(f"{problem.where}: {problem.id} is a success probability: learn it with a classifier "
                          f"(classification_tree, neural_network_classifier or majority_class), not {problem.system}")
    if not any(c in TRUE_CLASSES for c in np.asarray(model.classes_).tolist()):
        raise ConfigError(f"{problem.where}: {problem.id} is a success probability, but its output "
                          f"{problem.outputs[0]} is never true: make it true or false in the abstraction")


def decision_answer(function: LearnedFunction, features: np.ndarray) -> Any:
    """The alternative the classifier finds likeliest, among the spec's alternatives only."""
    alternatives = function.problem.alternatives
    model = function.model
    if callable(getattr(model, "predict_proba", None)):
        classes = np.asarray(model.classes_).tolist()
        probabilities = model.predict_proba(features.reshape(1, -1))[0]
        known = [(p, c) for p, c in zip(probabilities, classes, strict=True) if c in alternatives]
        if known:
            return max(known, key=lambda pair: pair[0])[1]
    return predicted(function, features)


def check_decision(problem: LearningProblem, model: Any) -> None:
    if not hasattr(model, "classes_"):
        raise ConfigError(f"{problem.where}: {problem.id} chooses among {problem.alternatives}: learn it with a "
                          f"classifier (classification_tree, neural_network_classifier or majority_class), "
                          f"not {problem.system}")


def named_outputs(function: LearnedFunction, features: np.ndarray) -> dict[str, Any]:
    """Every result by name, in the order of the output conversion, even a single one."""
    return function.outputs(features)


PROBLEM_CLASSES: dict[str, ProblemClass] = {
    MODEL: ProblemClass(MODEL, 2, model_answer, name_of=lambda problem: problem.kind, check=check_model),
    DECISION: ProblemClass(DECISION, 3, decision_answer, name_of=lambda problem: problem.kind,
                           check=check_decision),
    PARAMETERISATION: ProblemClass(PARAMETERISATION, 1, named_outputs),
    CONTROL: ProblemClass(CONTROL, 1, named_outputs),
}

_SPEC_NAME = re.compile(r"[a-z][A-Za-z0-9_]*")


def register_problem_class(name: str, arity: int, answer: Answer, *,
                           name_of: Callable[[LearningProblem], str] | None = None,
                           integrate: Callable[[LearnedFunction, Executor], None] | None = None,
                           check: Callable[[LearningProblem, Any], None] | None = None,
                           replace: bool = False) -> ProblemClass:
    """Adds the learning problem class `name`: specs may write `function(name(Routine, ...))`
    with `arity` arguments (Routine first, then names), and the learned function answers a
    call with `answer(function, features)`.

    It is registered as `executor.models.function(name, routine, name_of(problem))` (by
    default the signature's second argument, else ""), then `integrate(function, executor)`
    runs. Raises ConfigError for a name specs cannot write or that is taken (unless `replace`;
    the built-in classes cannot be replaced).
    """
    if not _SPEC_NAME.fullmatch(name):
        raise ConfigError(f"problem class name {name!r} is not a Prolog atom a spec can write: "
                          "use lower-case letters, digits and _, starting with a letter")
    if name in (MODEL, DECISION, PARAMETERISATION, CONTROL) or (name in PROBLEM_CLASSES and not replace):
        raise ConfigError(f"the learning problem class {name} exists"
                          f"{'' if name in (MODEL, DECISION, PARAMETERISATION, CONTROL) else '; pass replace=True'}")
    if arity < 1:
        raise ConfigError(f"a learning problem class takes the routine and maybe more: arity >= 1, not {arity}")
    chosen = ProblemClass(name, arity, answer, name_of or _second_argument, integrate, check)
    bridge("py_register_problem_class", name, arity)
    PROBLEM_CLASSES[name] = chosen
    return chosen


def _second_argument(problem: LearningProblem) -> str:
    first = problem.arguments[0] if problem.arguments else ""
    return first if isinstance(first, str) else ""


def problem_class(name: str) -> ProblemClass:
    """The class `name`; ConfigError if Python has none (a spec's class added in Prolog only)."""
    chosen = PROBLEM_CLASSES.get(name)
    if chosen is None:
        raise ConfigError(f"no learning problem class {name!r} is registered in Python: "
                          f"add it with roll_learn.problem_classes.register_problem_class")
    return chosen


# -- decisions without learning of their own --------------------------------------------------

class DecisionRule:
    """`decision_function(function(decision(Routine, Parameter, Alternatives)),
    minimise(model(ModelRoutine, Kind)))`: the alternative for which the registered prediction
    model gives the least (maximise: the most), the parameter set to each in turn.

    The model is looked up at every call, so a re-learned one is used at once. `record` is
    what its rule file keeps (roll_learn.model_files.RuleRecord), `path` that file if saved.
    """

    def __init__(self, rule_id: str, executor: Executor) -> None:
        found = bridge("py_decision_rule", rule_id, fail=None)
        if found is None:
            raise ConfigError(f"no decision_function {rule_id!r} is loaded: load its spec first")
        self.id = rule_id
        self.routine, self.parameter, alternatives, self.goal, self.model_routine, self.kind = found
        self.alternatives = list(alternatives)
        self.executor = executor
        self.path: Path | None = None
        spec_file, _ = bridge("py_spec_source", rule_id)
        self.record = RuleRecord(rule_id, self.routine, self.parameter, tuple(self.alternatives), self.goal,
                                 self.model_routine, self.kind, f"{self.model_routine}_{self.kind}_model",
                                 spec_file, spec_hash(spec_file), datetime.now(UTC).isoformat(timespec="seconds"))

    def values(self, **situation: Any) -> dict[Any, float]:
        """The model's value for each alternative."""
        model = self.executor.models.get(self.model_routine, self.kind)
        if model is None:
            raise ConfigError(f"{self.id} compares the {self.kind} model of {self.model_routine}, which is not "
                              f"registered: learn {self.record.model_problem} first")
        return {alternative: float(model(**{**situation, self.parameter: alternative}))
                for alternative in self.alternatives}

    def __call__(self, **situation: Any) -> Any:
        values = self.values(**situation)
        best = min if self.goal == "minimise" else max
        return best(values, key=values.__getitem__)  # ties: the first alternative of the spec


def is_decision_rule(rule_id: str) -> bool:
    """Whether `rule_id` is a loaded decision_function (not a learning problem)."""
    return bridge("py_decision_rule", rule_id, fail=None) is not None


def use_decision_rule(rule_id: str, executor: Executor, *,
                      models_dir: str | os.PathLike[str] | None = None) -> DecisionRule:
    """Registers the decision_function `rule_id` in the executor: `models.decide(routine,
    parameter, **situation)` then answers with it. With `models_dir` it is also saved there as
    `<rule_id>.skops`, beside the models, so `load_models` registers it when an executor starts."""
    rule = DecisionRule(rule_id, executor)
    if models_dir is not None:
        rule.path = ModelHistory(models_dir).current_file(rule_id)
        save_rule_file(rule.record, rule.path)
    executor.models.register_function(DECISION, rule.routine, rule.parameter, rule)
    return rule


def load_decision_rule(path: str | os.PathLike[str], rule_id: str, executor: Executor) -> DecisionRule:
    """Registers the decision rule saved in `path` once its record fits the loaded rule `rule_id`.

    Raises ModelFileError naming the file for a corrupt file, a model file, the rule of
    another id, or a rule saved from another version of its spec (its decision or
    criterion may have changed); ConfigError when `rule_id` is not loaded."""
    saved = read_rule_file(path)
    rule = DecisionRule(rule_id, executor)
    if saved.rule != rule_id:
        raise ModelFileError(path, f"is the decision rule {saved.rule}, not {rule_id}")
    if saved.spec_sha256 != rule.record.spec_sha256:
        raise ModelFileError(path, f"was saved from another version of the spec of {rule_id}: {saved.spec_file} "
                                   f"had sha256 {saved.spec_sha256[:12]}..., {rule.record.spec_file} as loaded has "
                                   f"{rule.record.spec_sha256[:12]}...: use the rule again with use_decision_rule")
    rule.record, rule.path = saved, Path(path)
    executor.models.register_function(DECISION, rule.routine, rule.parameter, rule)
    return rule
