"""Learning systems (RoLL paper, 5.2): the spec's words for scikit-learn estimators; model files.

`learning_system(model_tree, [smoothing(false)])` becomes
`make_learner("model_tree", {"smoothing": False})`: the system's estimator with those options,
its estimator's parameters. The systems are the plain dict `LEARNING_SYSTEMS`:

| system | learns | estimator |
|---|---|---|
| `regression_tree` | numeric outputs | `DecisionTreeRegressor(random_state=0)` |
| `model_tree` | one numeric output | `ModelTreeRegressor()`, M5' as WEKA's M5P |
| `neural_network` | numeric outputs | `StandardScaler` then `MLPRegressor(random_state=0, max_iter=2000)` |
| `mean` | numeric outputs | `DummyRegressor(strategy="mean")`, no options |
| `classification_tree` | one nominal output | `DecisionTreeClassifier(random_state=0)` |
| `neural_network_classifier` | one nominal output | `StandardScaler` then `MLPClassifier(random_state=0, max_iter=2000)` |
| `majority_class` | one nominal output | `DummyClassifier(strategy="prior")`, no options |

The model tree is our own (roll_learn.model_tree): m5py 0.3.3 and linear-tree 0.3.5 both fail
with scikit-learn 1.9 unless patched and fail 9 and 4 of its estimator checks; patched, m5py
predicts up to 3.6 away from WEKA's M5P (test MAE 1.12 against 0.72 on 200 piecewise-linear
rows) and takes 2-3 s on 2,000 rows, and linear-tree is another algorithm (linear fits at every
candidate split, no M5 pruning or smoothing). Ours passes all 52 checks, equals WEKA 3.8.7's
M5P to 1e-13 and fits 2,000 rows in 0.25-0.45 s.

Each system states the experience structure it can learn from (`Needs`): a flat experience,
which kinds of inputs, the kind of its outputs and how many. `check_structure` refuses any
other with a `StructureMismatch` saying what the system needs and what it got. Nominal inputs
are one-hot encoded in a pipeline before the estimator, so the symbols it learned travel with
the model (`input_categories`); a symbol it never saw is found by `unseen_values` and refused
with an `UnseenNominalValue` naming the input and the value. A classifier's `predict_proba`
is a probability model: `class_probability(model, X, True)` is the probability of success.

Users add any scikit-learn-compatible estimator with `register_learning_system(name, factory,
kind=...)`. Models are saved with skops and loaded trusting only the types the systems name
as those of their models that skops does not trust by itself (`TRUSTED_TYPES` for the systems
above, a registered system's `trusted_types`). A decision tree is saved as plain arrays, never
as scikit-learn's `Tree` (whose loading and use a damaged file can crash), and checked before
it is built again; so are the other parts roll's systems make (roll_learn.model_checks).
"""

from __future__ import annotations

import logging
import os
import re
import zipfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from typing import TYPE_CHECKING

import numpy as np

from roll_learn.errors import ConfigError, DamagedModel, NotEnoughExperiences, RollError, UninformativeExperiences

# scikit-learn and skops (seconds of imports) are imported where an estimator is built, fitted,
# saved or loaded: the table of systems, their options and what they learn from are known
# without them, so that checking a spec or observing a log never waits for them.
if TYPE_CHECKING:
    from sklearn.pipeline import Pipeline

logger = logging.getLogger(__name__)

DEFAULT_MIN_EXAMPLES = 10

NUMERIC, NOMINAL = "numeric", "nominal"
REGRESSOR, CLASSIFIER = "regressor", "classifier"


# -- what a system learns from ---------------------------------------------------------------

@dataclass(frozen=True)
class ExperienceStructure:
    """A learning problem's experiences as a learning system sees them.

    `inputs` and `outputs` map each variable, in order, to "numeric" or "nominal", or to None
    where the kind is not known (a spec read before any experience); `flat` is False for an
    experience with sub-automata.
    """

    inputs: Mapping[str, str | None]
    outputs: Mapping[str, str | None]
    flat: bool = True


@dataclass(frozen=True)
class Needs:
    """The experience structure a learning system can learn from.

    `output` is the kind of every output ("numeric" for a regressor, "nominal" for a
    classifier), `inputs` the kinds of input it takes, `max_outputs` how many outputs it
    learns at once (None: any number), `flat` whether it needs a flat experience.
    """

    output: str
    inputs: frozenset[str] = frozenset({NUMERIC, NOMINAL})
    max_outputs: int | None = 1
    flat: bool = True

    def mismatch(self, structure: ExperienceStructure) -> tuple[str, str, str] | None:
        """(what it needs, what it got, what to change) for the first thing that does not fit."""
        return self._shape_mismatch(structure) or self._kind_mismatch(structure)

    def _shape_mismatch(self, structure: ExperienceStructure) -> tuple[str, str, str] | None:
        if self.flat and not structure.flat:
            return ("a flat experience (begin and end data, no sub-automata)", "one with sub-automata",
                    "write what it needs from the sub-automata in the abstraction, "
                    "e.g. count(Sub) or first(var(X, Sub, end))")
        if not structure.inputs:
            return ("at least one input", "none", "write the inputs in the begin data of the problem's experience")
        if not structure.outputs:
            return ("an output", "none", "write the output in the end data of the problem's experience")
        if self.max_outputs is not None and len(structure.outputs) > self.max_outputs:
            return (_count(self.max_outputs, "output"), f"{len(structure.outputs)} ({', '.join(structure.outputs)})",
                    "write a learning problem for each output")
        return None

    def _kind_mismatch(self, structure: ExperienceStructure) -> tuple[str, str, str] | None:
        """A variable of kind None (not known yet, as in a spec before any experience) fits."""
        for name, kind in structure.outputs.items():
            if kind is not None and kind != self.output:
                return (f"{self.output} outputs", f"{kind} output {name}", f"write {name} {_kind_advice(self.output)}")
        for name, kind in structure.inputs.items():
            if kind is not None and kind not in self.inputs:
                return (f"{' or '.join(sorted(self.inputs))} inputs", f"{kind} input {name}",
                        f"write {name} {_kind_advice(min(self.inputs))}")
        return None


def _count(n: int, noun: str) -> str:
    return f"one {noun}" if n == 1 else f"at most {n} {noun}s"


def _kind_advice(kind: str) -> str:
    if kind == NUMERIC:
        return "as a number in the abstraction"
    return 'as a symbol in the abstraction, e.g. if(X > 10, "long", "short")'


class StructureMismatch(ConfigError):
    """A learning system cannot learn from experiences of this structure.

    `system` is the system, `needs` what it needs, `got` what the experiences have; the
    message also says what to change. Callers add where the spec is (file:line).
    """

    def __init__(self, system: str, needs: str, got: str, advice: str) -> None:
        self.system, self.needs, self.got = system, needs, got
        super().__init__(f"learning system {system} needs {needs}; got {got}: {advice}")


# -- the systems -----------------------------------------------------------------------------

@dataclass(frozen=True)
class LearningSystem:
    """How to build a system's estimator and what it learns from.

    Its options are the estimator's parameters named `option_prefix + option` (a prefix
    selects a pipeline step), all of them or only those in `options`. `trusted_types` are
    the types of its fitted models that skops does not trust by itself. `stated_options`
    are its option names as `option_names` finds them, written out for a system whose
    estimator need not be built (and scikit-learn imported) to check a spec's options.
    """

    build: Callable[[], Any]
    kind: str
    needs: Needs
    option_prefix: str = ""
    options: tuple[str, ...] | None = None
    trusted_types: tuple[str, ...] = field(default=())
    stated_options: tuple[str, ...] | None = None

    def option_names(self, estimator: Any | None = None) -> list[str]:
        """The options of `estimator` (by default one the system builds), sorted."""
        if estimator is None:
            if self.stated_options is not None:
                return list(self.stated_options)
            estimator = self.build()
        names = (name.removeprefix(self.option_prefix) for name in estimator.get_params()
                 if name.startswith(self.option_prefix))
        known = sorted(name for name in names if "__" not in name)
        return known if self.options is None else [name for name in known if name in self.options]


def _scaled(network: Any) -> Pipeline:
    """A neural network learns well only on inputs of similar scale.

    max_iter 2000, not scikit-learn's 200: 200 epochs of 300 experiences are 400 steps, too
    few (the roof of tests/test_learners.py: MAE 2.26 against the mean's 2.76; with 2000,
    0.28 in 0.7 s). It stops earlier once the loss stops improving.
    """
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import StandardScaler

    return Pipeline([("scale", StandardScaler()), ("mlp", network.set_params(max_iter=2000))])


def _regression_tree() -> Any:
    from sklearn.tree import DecisionTreeRegressor

    return DecisionTreeRegressor(random_state=0)


def _model_tree() -> Any:
    from roll_learn.model_tree import ModelTreeRegressor

    return ModelTreeRegressor()


def _neural_network() -> Any:
    from sklearn.neural_network import MLPRegressor

    return _scaled(MLPRegressor(random_state=0))


def _mean() -> Any:
    from sklearn.dummy import DummyRegressor

    return DummyRegressor(strategy="mean")


def _classification_tree() -> Any:
    from sklearn.tree import DecisionTreeClassifier

    return DecisionTreeClassifier(random_state=0)


def _neural_network_classifier() -> Any:
    from sklearn.neural_network import MLPClassifier

    return _scaled(MLPClassifier(random_state=0))


def _majority_class() -> Any:
    # "prior": predicts the most frequent class, and the classes' frequencies as probabilities
    from sklearn.dummy import DummyClassifier

    return DummyClassifier(strategy="prior")


# The options of the estimators below as scikit-learn 1.9 names them (tests/test_imports.py
# checks them against the estimators built).
_TREE_OPTIONS = ("ccp_alpha", "criterion", "max_depth", "max_features", "max_leaf_nodes", "min_impurity_decrease",
                 "min_samples_leaf", "min_samples_split", "min_weight_fraction_leaf", "monotonic_cst",
                 "random_state", "splitter")
_NETWORK_OPTIONS = ("activation", "alpha", "batch_size", "beta_1", "beta_2", "early_stopping", "epsilon",
                    "hidden_layer_sizes", "learning_rate", "learning_rate_init", "max_fun", "max_iter", "momentum",
                    "n_iter_no_change", "nesterovs_momentum", "power_t", "random_state", "shuffle", "solver", "tol",
                    "validation_fraction", "verbose", "warm_start")


_OPTIMIZERS = ("sklearn.neural_network._stochastic_optimizers.AdamOptimizer",
               "sklearn.neural_network._stochastic_optimizers.SGDOptimizer")
_ANY_NUMBER = Needs(NUMERIC, max_outputs=None)
_ONE_CLASS = Needs(NOMINAL)

LEARNING_SYSTEMS: dict[str, LearningSystem] = {
    "regression_tree": LearningSystem(_regression_tree, REGRESSOR, _ANY_NUMBER,
                                      stated_options=_TREE_OPTIONS),
    "model_tree": LearningSystem(_model_tree, REGRESSOR, Needs(NUMERIC),
                                 trusted_types=("roll_learn.model_tree.ModelTreeRegressor",),
                                 stated_options=("min_samples_split", "pruning", "regression_tree", "smoothing",
                                                 "smoothing_constant")),
    "neural_network": LearningSystem(_neural_network, REGRESSOR, _ANY_NUMBER, option_prefix="mlp__",
                                     trusted_types=_OPTIMIZERS,
                                     stated_options=tuple(sorted((*_NETWORK_OPTIONS, "loss")))),
    "mean": LearningSystem(_mean, REGRESSOR, _ANY_NUMBER, options=(), stated_options=()),
    "classification_tree": LearningSystem(_classification_tree, CLASSIFIER, _ONE_CLASS,
                                          stated_options=tuple(sorted((*_TREE_OPTIONS, "class_weight")))),
    "neural_network_classifier": LearningSystem(_neural_network_classifier, CLASSIFIER, _ONE_CLASS,
                                                option_prefix="mlp__", trusted_types=_OPTIMIZERS,
                                                stated_options=_NETWORK_OPTIONS),
    "majority_class": LearningSystem(_majority_class, CLASSIFIER, _ONE_CLASS, options=(), stated_options=()),
}

# Every type in a model file of the systems above that skops does not trust by itself.
TRUSTED_TYPES: tuple[str, ...] = tuple(sorted({t for s in LEARNING_SYSTEMS.values() for t in s.trusted_types}))

_SPEC_NAME = re.compile(r"[a-z][A-Za-z0-9_]*")


def register_learning_system(name: str, factory: Callable[[], Any], *, kind: str = REGRESSOR,
                             inputs: Iterable[str] = (NUMERIC, NOMINAL), max_outputs: int | None = 1,
                             option_prefix: str = "", options: Sequence[str] | None = None,
                             trusted_types: Sequence[str] = (), replace: bool = False) -> LearningSystem:
    """Makes the estimators `factory()` builds the learning system `name` of specs.

    `learning_system(name, [Option(Value), ...])` then builds `factory()` and sets each
    Option as its parameter `option_prefix + Option` (only those in `options`, if given).
    `kind` "regressor" learns numeric outputs, "classifier" nominal ones (its predict_proba
    serves as a probability model); `inputs` are the kinds of input it takes (nominal ones
    reach it one-hot encoded), `max_outputs` how many outputs it learns at once (None: any).
    `trusted_types` are the types of its fitted models skops does not trust by itself
    (`skops.io.get_untrusted_types(file=...)` of a saved model lists them); `load_model`
    trusts them. Raises ConfigError for a name a spec cannot write, a name taken (unless
    `replace`), or a factory that does not build an estimator of that kind.
    """
    if not _SPEC_NAME.fullmatch(name):
        raise ConfigError(f"learning system name {name!r} is not a Prolog atom a spec can write: "
                          "use lower-case letters, digits and _, starting with a letter")
    if name in LEARNING_SYSTEMS and not replace:
        raise ConfigError(f"learning system {name} exists; pass replace=True to replace it")
    needs = Needs(_output_kind(kind), frozenset(_input_kinds(inputs)), max_outputs)
    system = LearningSystem(factory, kind, needs, option_prefix, None if options is None else tuple(options),
                            tuple(trusted_types))
    _check_estimator_kind(name, system.build(), kind)
    LEARNING_SYSTEMS[name] = system
    return system


def _output_kind(kind: str) -> str:
    if kind not in (REGRESSOR, CLASSIFIER):
        raise ConfigError(f"a learning system's kind is {REGRESSOR!r} or {CLASSIFIER!r}, not {kind!r}")
    return NUMERIC if kind == REGRESSOR else NOMINAL


def _input_kinds(inputs: Iterable[str]) -> set[str]:
    kinds = set(inputs)
    if not kinds or not kinds <= {NUMERIC, NOMINAL}:
        raise ConfigError(f"a learning system's inputs are {NUMERIC!r}, {NOMINAL!r} or both, not {sorted(kinds)}")
    return kinds


def _check_estimator_kind(name: str, estimator: Any, kind: str) -> None:
    from sklearn.base import BaseEstimator
    from sklearn.utils import get_tags

    missing = [m for m in ("fit", "predict", "get_params", "set_params") if not callable(getattr(estimator, m, None))]
    if missing:
        raise ConfigError(f"learning system {name}: its factory builds a {type(estimator).__name__}, "
                          f"which has no {', '.join(missing)}: not a scikit-learn estimator")
    declared = get_tags(estimator).estimator_type if isinstance(estimator, BaseEstimator) else None
    if declared in (REGRESSOR, CLASSIFIER) and declared != kind:
        raise ConfigError(f"learning system {name}: its factory builds a {declared} "
                          f"({type(estimator).__name__}); register it with kind={declared!r}")


def learning_system(name: str) -> LearningSystem:
    """The learning system `name`; ConfigError naming the known ones if there is none."""
    system = LEARNING_SYSTEMS.get(name)
    if system is None:
        raise ConfigError(f"unknown learning system {name!r}; known: {', '.join(sorted(LEARNING_SYSTEMS))}")
    return system


def check_structure(name: str, structure: ExperienceStructure) -> None:
    """Raises StructureMismatch when the system `name` cannot learn from `structure`."""
    found = learning_system(name).needs.mismatch(structure)
    if found is None:
        return
    needs, got, advice = found
    others = fitting_systems(structure)
    raise StructureMismatch(name, needs, got, advice + (f", or {systems_instead(others)}" if others else ""))


def systems_instead(names: list[str]) -> str:
    """What to write instead of a system that does not fit: the first of `names`, which fit,
    and the others that would."""
    text = f"learning_system({names[0]}, []) instead"
    return text + (f" ({_or_list(names[1:])} would do too)" if names[1:] else "")


def fitting_systems(structure: ExperienceStructure) -> list[str]:
    """The names of the systems that can learn from `structure`, in table order."""
    return [name for name, system in LEARNING_SYSTEMS.items() if system.needs.mismatch(structure) is None]


def _or_list(names: list[str]) -> str:
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} or {names[-1]}"


def structure_of(X: Any, y: Any, inputs: Sequence[str] | None = None,
                 outputs: Sequence[str] | None = None, *, flat: bool = True) -> ExperienceStructure:
    """The structure of the training data (X, y): a column holding a string or a boolean is
    nominal, any other numeric. `inputs` and `outputs` name the columns (else x1, ..., y1, ...)."""
    X, y = _table(X), _table(y)
    input_names = list(inputs) if inputs is not None else [f"x{i + 1}" for i in range(X.shape[1])]
    output_names = list(outputs) if outputs is not None else [f"y{i + 1}" for i in range(y.shape[1])]
    return ExperienceStructure(dict(zip(input_names, map(_column_kind, X.T), strict=True)),
                               dict(zip(output_names, map(_column_kind, y.T), strict=True)), flat)


def _table(values: Any) -> np.ndarray:
    """Rows by columns; a list becomes an object array, so numbers and symbols stay apart."""
    array = values if isinstance(values, np.ndarray) else np.array(values, dtype=object)
    return array.reshape(len(array), -1) if array.size else array.reshape(len(array), 0)


def _column_kind(column: np.ndarray) -> str:
    if column.dtype.kind in "iuf":
        return NUMERIC
    if column.dtype.kind in "bUS":
        return NOMINAL
    return NOMINAL if any(isinstance(value, str | bool | np.bool_) for value in column) else NUMERIC


# -- building and fitting --------------------------------------------------------------------

def make_learner(system: str, options: Mapping[str, Any]) -> Any:
    """An unfitted estimator for the spec's `learning_system(system, options)`.

    Raises ConfigError for an unknown system or option; option values are checked by fit.
    """
    chosen = learning_system(system)
    estimator = chosen.build()
    known = chosen.option_names(estimator)
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise ConfigError(f"learning system {system} has no option {', '.join(unknown)}; "
                          f"its options: {', '.join(known) or 'none'}")
    return estimator.set_params(**{chosen.option_prefix + name: value for name, value in options.items()})


def fit_learner(system: str, options: Mapping[str, Any], X: Any, y: Any, *, problem_id: str,
                min_examples: int = DEFAULT_MIN_EXAMPLES, structure: ExperienceStructure | None = None) -> Any:
    """The estimator of `system` fitted to (X, y) for the learning problem `problem_id`.

    `structure` is the experiences' (by default read off X and y, see `structure_of`);
    nominal inputs are one-hot encoded before the estimator, which the returned model
    then includes. Raises ConfigError for an unknown system or option, a bad option value
    or a StructureMismatch; NotEnoughExperiences when y has fewer than `min_examples`
    rows; UninformativeExperiences when every output is the same in all of them.
    """
    learner = make_learner(system, options)
    if structure is not None:
        check_structure(system, structure)
    if len(y) < min_examples:
        raise NotEnoughExperiences(f"learning {problem_id} needs at least {min_examples} "
                                   f"experiences, has {len(y)}")
    if structure is None:
        structure = structure_of(X, y)
        check_structure(system, structure)
    _check_informative(problem_id, structure, y)
    learner = _encoding_nominal_inputs(learner, structure)
    logger.info("learning %s with %s on %d experiences", problem_id, system, len(y))
    try:  # the error scikit-learn raises for a bad parameter value; private, so guarded
        from sklearn.utils._param_validation import InvalidParameterError
    except ImportError:  # pragma: no cover
        InvalidParameterError = ()  # type: ignore[assignment,misc]
    try:
        return learner.fit(X, y)
    except InvalidParameterError as error:
        raise ConfigError(f"learning system {system} refused its options: {error}") from None


def _check_informative(problem_id: str, structure: ExperienceStructure, y: Any) -> None:
    """Outputs that are the same in every experience leave nothing to learn."""
    columns = _table(y).T
    if len(y) and all(len(set(column.tolist())) == 1 for column in columns):
        values = ", ".join(f"{name} = {column[0]!r}" for name, column in
                           zip(structure.outputs, (c.tolist() for c in columns), strict=True))
        raise UninformativeExperiences(f"learning {problem_id}: all {len(columns[0])} experiences to learn "
                                       f"from have {values}; there is nothing to learn")


def _encoding_nominal_inputs(learner: Any, structure: ExperienceStructure) -> Any:
    nominal = [i for i, kind in enumerate(structure.inputs.values()) if kind == NOMINAL]
    if not nominal:
        return learner
    from sklearn.compose import ColumnTransformer
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import OneHotEncoder

    # handle_unknown="error": a symbol never seen in learning has no meaning for the model;
    # callers check with unseen_values first, to say which input and value
    encoder = OneHotEncoder(handle_unknown="error", sparse_output=False)
    return Pipeline([(ENCODE_STEP, ColumnTransformer([("nominal", encoder, nominal)], remainder="passthrough")),
                     ("learn", learner)])


ENCODE_STEP = "encode"


def input_categories(model: Any) -> dict[int, list[Any]]:
    """The symbols a fitted model knows for each nominal input: column index to its values, in
    the encoder's order; {} for a model of numeric inputs only (or one roll did not encode)."""
    from sklearn.compose import ColumnTransformer
    from sklearn.pipeline import Pipeline

    if not isinstance(model, Pipeline) or ENCODE_STEP not in model.named_steps:
        return {}
    encoding = model.named_steps[ENCODE_STEP]
    if not isinstance(encoding, ColumnTransformer) or not hasattr(encoding, "named_transformers_"):
        return {}
    encoder = encoding.named_transformers_["nominal"]
    columns = next(columns for name, _, columns in encoding.transformers_ if name == "nominal")
    return {int(column): [_plain_symbol(v) for v in values]
            for column, values in zip(columns, encoder.categories_, strict=True)}


def _plain_symbol(value: Any) -> Any:
    return value.item() if isinstance(value, np.generic) else value


def unseen_values(model: Any, X: Any) -> list[tuple[int, int, Any]]:
    """(row, column, value) for every nominal input value in X that `model` never saw in learning."""
    categories = input_categories(model)
    if not categories:
        return []
    table = _table(X)
    return [(row, column, table[row, column]) for row in range(len(table))
            for column, known in categories.items() if table[row, column] not in known]


class UnseenNominalValue(RollError, ValueError):
    """A nominal input has a value the model never saw in learning, so it cannot answer.

    `problem` is the learning problem, `name` the input, `value` the symbol, `known` the
    symbols the model knows."""

    def __init__(self, problem: str, name: str, value: Any, known: Sequence[Any], *, where: str = "",
                 advice: str | None = None) -> None:
        self.problem, self.name, self.value, self.known = problem, name, value, list(known)
        advice = advice or f"learn {problem} again from experiences with {name} = {value!r}"
        super().__init__(f"{problem}: input {name} is {value!r}{where}, a value never seen in learning "
                         f"(it knows {', '.join(map(repr, known))}): {advice}")


def class_probability(model: Any, X: Any, value: Any) -> np.ndarray:
    """The probability the fitted classifier `model` gives each row of X for the class `value`
    (e.g. True or "succeeded"): a success probability model. Raises ValueError for a class
    the model never saw."""
    classes = np.asarray(model.classes_).tolist()
    if value not in classes:
        raise ValueError(f"the model knows the classes {classes}, not {value!r}")
    return model.predict_proba(X)[:, classes.index(value)]


# -- model files -----------------------------------------------------------------------------

def trusted_types() -> list[str]:
    """The types `load_model` trusts: those of every system in LEARNING_SYSTEMS, sorted."""
    return sorted({t for system in LEARNING_SYSTEMS.values() for t in system.trusted_types})


# A model file unpacking to more than this is refused before skops builds anything of it: a
# zip of a few kilobytes can hold gigabytes of zeros. A regression tree of a million experiences
# takes about 150 MB.
MAX_MODEL_BYTES = 1 << 30


def save_model(estimator: Any, path: str | os.PathLike[str]) -> None:
    """Write `estimator` to the skops file `path` (replaced whole, never left half written);
    its decision trees as plain arrays (roll_learn.model_checks.packed_trees)."""
    import skops.io

    from roll_learn.model_checks import packed_trees

    path = Path(path)
    temporary = path.with_name(path.name + ".tmp")
    skops.io.dump(packed_trees(estimator), temporary)
    os.replace(temporary, path)


def load_model(path: str | os.PathLike[str], *, extra_trusted: Sequence[str] = ()) -> Any:
    """Read a model saved by `save_model`, trusting `trusted_types()` and `extra_trusted` only,
    and checked before it is returned (`checked_model`).

    A file with another type raises skops' UntrustedTypesFoundException: register the
    learning system with its `trusted_types`, or pass them as `extra_trusted`. A damaged
    estimator raises roll_learn.model_checks.DamagedModel.
    """
    return checked_model(read_skops(path, extra_trusted=extra_trusted))


def read_skops(path: str | os.PathLike[str], *, extra_trusted: Sequence[str] = ()) -> Any:
    """What the skops file `path` holds, built trusting `trusted_types()` and `extra_trusted`
    only; a file unpacking to more than MAX_MODEL_BYTES raises DamagedModel unread."""
    with zipfile.ZipFile(path) as archive:
        size = sum(member.file_size for member in archive.infolist())
    if size > MAX_MODEL_BYTES:
        raise DamagedModel(f"it unpacks to {size} bytes, more than the {MAX_MODEL_BYTES} a model file may")
    import skops.io

    return skops.io.load(path, trusted=[*trusted_types(), *extra_trusted])


def checked_model(estimator: Any) -> Any:
    """`estimator` as read from a file, its decision trees checked and built again and its other
    parts checked (roll_learn.model_checks); DamagedModel says what is wrong."""
    from roll_learn.model_checks import check_parts, unpacked_trees

    check_parts(unpacked_trees(estimator))
    return estimator
