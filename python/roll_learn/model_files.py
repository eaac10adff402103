"""Model files: a learned model and what it was learned from, in one skops file; their history.

A model file is the skops file of a plain dict, so it loads without executing code and with
no type trusted beyond `roll_learn.learners.TRUSTED_TYPES`:

    {"format": "roll-model", "format_version": 2,
     "estimator": <the fitted estimator>,
     "record": {problem, routine, kind, inputs, outputs, spec_file, spec_sha256,
                experience_specs, system, system_options, experiences, held_out,
                validation_error, metric, learned_at, input_kinds, categories,
                output_errors, baseline_errors, fit_scores, cross_validation}}

A decision rule (`decision_function`, which learns nothing of its own) is kept the same way,
in a skops file of `{"format": "roll-decision-rule", "format_version": 1, "record": {rule,
routine, parameter, alternatives, goal, model_routine, model_kind, model_problem, spec_file,
spec_sha256, saved_at}}`, so an executor starting again uses the rules the last one used.

The history of a models folder is `history.jsonl`, one JSON object a learning attempt,
appended, so a run killed while writing loses at most its last line.

What a model file holds is checked before the estimator is used, since the file may have been
damaged or tampered with: its decision trees and other parts (roll_learn.model_checks), its
record's fields, and that the estimator is what the record's learning system makes, of the
record's inputs and outputs and nominal symbols, and answers a call. Format version 2 keeps
decision trees as plain arrays; version 1 kept scikit-learn's `Tree`, which roll no longer
trusts, so a version-1 file of a tree is refused (learn its problem again), any other read.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from roll_exec.specs import content_hash

from .errors import ConfigError, DamagedModel, DamagedModelFile, ModelFileError
from .learners import (ENCODE_STEP, NOMINAL, checked_model, input_categories, learning_system, read_skops,
                       save_model)

log = logging.getLogger(__name__)

MODEL_FORMAT = "roll-model"
RULE_FORMAT = "roll-decision-rule"
FORMAT_VERSION = 2  # of model files: their trees as plain arrays
RULE_FORMAT_VERSION = 1
READ_VERSIONS = {MODEL_FORMAT: (1, 2), RULE_FORMAT: (1,)}

Key = tuple[str, int | str]  # an experience's (run, episode), as its provenance names it


@dataclass(frozen=True)
class ModelRecord:
    """What a learned model was made from and how well it did, kept with it in its file.

    `experiences` are the keys of the experiences it was fit on, `held_out` those it was
    validated on and never fit on (`validation_error`, by `metric`); a later model of the
    problem is validated on the same held-out experiences, so the two errors compare.
    `experience_specs` are the (name, spec file, sha256) of the experiences the problem
    is computed from, from the raw one down, as their provenance names them. `input_kinds`
    says which inputs are numeric and which nominal, `categories` the symbols the model knows
    for each nominal input (the one-hot encoding inside the estimator); a call with another
    symbol is refused.
    """

    problem: str
    routine: str
    kind: str
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    spec_file: str
    spec_sha256: str
    experience_specs: tuple[tuple[str, str, str], ...]
    system: str
    system_options: dict[str, Any]
    experiences: tuple[Key, ...]
    held_out: tuple[Key, ...]
    validation_error: float
    metric: str
    learned_at: str  # ISO 8601, UTC
    input_kinds: dict[str, str] = field(default_factory=dict)  # input to "numeric" or "nominal"
    categories: dict[str, list[Any]] = field(default_factory=dict)  # nominal input to the symbols it knows
    # per output, in its own unit: the held-out error, the baseline's on the same rows, R² or accuracy
    output_errors: dict[str, float] = field(default_factory=dict)
    baseline_errors: dict[str, float] = field(default_factory=dict)
    fit_scores: dict[str, float | None] = field(default_factory=dict)
    cross_validation: dict[str, Any] | None = None  # roll_learn.evaluation.CrossValidation.to_dict()

    def spec_versions(self) -> dict[str, tuple[str, str]]:
        """Name to (spec file, sha256) of every spec the model depends on, its problem's too."""
        return {self.problem: (self.spec_file, self.spec_sha256),
                **{name: (file, sha) for name, file, sha in self.experience_specs}}

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ModelRecord:
        """The record of `data`; ValueError naming the first field of the wrong type."""
        _check_record_fields(data)
        return cls(problem=data["problem"], routine=data["routine"], kind=data["kind"],
                   inputs=tuple(data["inputs"]), outputs=tuple(data["outputs"]),
                   spec_file=data["spec_file"], spec_sha256=data["spec_sha256"],
                   experience_specs=tuple(tuple(spec) for spec in data["experience_specs"]),
                   system=data["system"], system_options=dict(data["system_options"]),
                   experiences=tuple(tuple(key) for key in data["experiences"]),
                   held_out=tuple(tuple(key) for key in data["held_out"]),
                   validation_error=float(data["validation_error"]), metric=data["metric"],
                   learned_at=data["learned_at"], input_kinds=dict(data.get("input_kinds", {})),
                   categories={name: list(values) for name, values in data.get("categories", {}).items()},
                   output_errors=dict(data.get("output_errors", {})),
                   baseline_errors=dict(data.get("baseline_errors", {})),
                   fit_scores=dict(data.get("fit_scores", {})), cross_validation=data.get("cross_validation"))


_TEXT_FIELDS = ("problem", "routine", "kind", "spec_file", "spec_sha256", "system", "metric", "learned_at")


def _check_record_fields(data: Any) -> None:
    """Each field of a record is of its type, so that nothing using the record can fail on it."""
    if not isinstance(data, dict):
        raise ValueError(f"the record is a {type(data).__name__}, not a dict")
    for name in _TEXT_FIELDS:
        if not isinstance(data.get(name), str):
            raise ValueError(f"its {name} is {data.get(name)!r}, not a text")
    for name in ("inputs", "outputs"):
        value = data.get(name)
        if not (isinstance(value, list | tuple) and value and all(isinstance(v, str) for v in value)):
            raise ValueError(f"its {name} are {value!r}, not a list of names")
    specs = data.get("experience_specs")
    if not (isinstance(specs, list | tuple) and all(_texts(spec, 3) for spec in specs)):
        raise ValueError(f"its experience_specs are {specs!r}, not a list of (name, file, sha256)")
    for name in ("experiences", "held_out"):
        keys = data.get(name)
        if not (isinstance(keys, list | tuple) and all(_key(key) for key in keys)):
            raise ValueError(f"its {name} are not a list of (run, episode) keys")
    if not isinstance(data.get("system_options"), dict):
        raise ValueError(f"its system_options are {data.get('system_options')!r}, not a dict")
    error = data.get("validation_error")
    if isinstance(error, bool) or not isinstance(error, int | float):
        raise ValueError(f"its validation_error is {error!r}, not a number")
    kinds, categories = data.get("input_kinds", {}), data.get("categories", {})
    if not (isinstance(kinds, dict) and all(kinds.get(name) in ("numeric", "nominal") for name in kinds)
            and set(kinds) <= set(data["inputs"])):
        raise ValueError(f"its input_kinds are {kinds!r}, not each input's \"numeric\" or \"nominal\"")
    if not (isinstance(categories, dict) and all(kinds.get(name) == "nominal" and isinstance(symbols, list | tuple)
                                                 for name, symbols in categories.items())):
        raise ValueError("its categories are not a list of symbols for each nominal input")


def _texts(value: Any, length: int) -> bool:
    return isinstance(value, list | tuple) and len(value) == length and all(isinstance(v, str) for v in value)


def _key(value: Any) -> bool:
    return (isinstance(value, list | tuple) and len(value) == 2 and isinstance(value[0], str)
            and isinstance(value[1], int | str) and not isinstance(value[1], bool))


def save_model_file(estimator: Any, record: ModelRecord, path: str | os.PathLike[str]) -> None:
    """Writes the model file `path`: the estimator with its record, replaced whole."""
    from .model_checks import packed_trees

    Path(path).parent.mkdir(parents=True, exist_ok=True)
    save_model({"format": MODEL_FORMAT, "format_version": FORMAT_VERSION,
                "estimator": packed_trees(estimator), "record": record.to_dict()}, path)


def read_model_file(path: str | os.PathLike[str], *,
                    extra_trusted: Sequence[str] = ()) -> tuple[Any, ModelRecord]:
    """The estimator and record of a model file, loaded without executing code.

    Raises ModelFileError for a missing or corrupt file, a type that is not trusted, or a
    file that is not a roll model (a bare estimator has no record). Whether the model fits
    a loaded learning problem is `roll_learn.problems.read_model`'s question.
    """
    path = Path(path)
    estimator, record = _model_of(path, _load(path, extra_trusted))
    try:
        check_against_record(checked_model(estimator), record)
    except DamagedModel as error:
        raise DamagedModelFile(path, f"is damaged: {error}", _relearn(record.problem)) from None
    return estimator, record


def _relearn(problem: str) -> str:
    return f"learn {problem} again (roll learn {problem}) to replace it"


def _problem_of_file(path: Path) -> str:
    """The problem a model file is of, by its name: PROBLEM.skops or history/PROBLEM-0001.skops."""
    stem = path.stem
    return stem.rsplit("-", 1)[0] if path.parent.name == "history" and "-" in stem else stem


def _load(path: Path, extra_trusted: Sequence[str], remedy: str | None = None) -> Any:
    """What the file holds; `remedy` says how to make it anew (by default: learn its problem again)."""
    remedy = remedy or _relearn(_problem_of_file(path))
    if not path.is_file():
        raise ModelFileError(path, "no such file")
    from skops.io.exceptions import UntrustedTypesFoundException  # skops brings scikit-learn: only to load

    try:
        return read_skops(path, extra_trusted=extra_trusted)
    except UntrustedTypesFoundException as error:
        found = str(error).rstrip(".")
        raise DamagedModelFile(path, f"holds types roll does not trust, so it is not loaded: {found}", remedy) from None
    except Exception as error:  # skops reports a damaged zip or schema by many exception types
        raise DamagedModelFile(path, f"is not a readable model file ({type(error).__name__}: {error})",
                               remedy) from None


def _model_of(path: Path, content: Any) -> tuple[Any, ModelRecord]:
    _check_format(path, content, MODEL_FORMAT)
    try:
        record = ModelRecord.from_dict(content["record"])
        estimator = content["estimator"]
    except (KeyError, TypeError, ValueError) as error:
        raise DamagedModelFile(path, f"has a damaged record ({type(error).__name__}: {error})",
                               _relearn(_problem_of_file(path))) from None
    return estimator, record


def check_against_record(estimator: Any, record: ModelRecord) -> None:
    """The estimator is what the record's learning system makes, of the record's inputs,
    outputs and nominal symbols, and it answers a call; DamagedModel says what is not."""
    try:
        system = learning_system(record.system)
    except ConfigError:
        raise DamagedModel(f"its record names the learning system {record.system!r}, which is not registered "
                           "(register it before loading a model of it)") from None
    nominal = [i for i, name in enumerate(record.inputs) if record.input_kinds.get(name) == NOMINAL]
    learner = _encoded_learner(estimator, nominal)
    _check_form(learner, system.build(), f"learning system {record.system}")
    known = {i: list(record.categories.get(record.inputs[i], [])) for i in nominal}
    try:
        categories = input_categories(estimator)
    except Exception as error:  # a tampered column transformer fails in many ways
        raise DamagedModel(f"its one-hot encoding cannot be read ({type(error).__name__}: {error})") from None
    if categories != known:
        raise DamagedModel(f"its one-hot encoder knows the symbols {categories}, its record {known}")
    width = getattr(estimator, "n_features_in_", len(record.inputs))
    if width != len(record.inputs):
        raise DamagedModel(f"its estimator takes {width!r} inputs, its record names {len(record.inputs)} "
                           f"({', '.join(record.inputs)})")
    _check_answers(estimator, record, known)


def _encoded_learner(estimator: Any, nominal: list[int]) -> Any:
    """The learner inside roll's one-hot encoding pipeline, if the record has nominal inputs."""
    from sklearn.compose import ColumnTransformer
    from sklearn.pipeline import Pipeline

    encoded = isinstance(estimator, Pipeline) and [name for name, _ in estimator.steps][:1] == [ENCODE_STEP]
    if bool(nominal) != encoded:
        raise DamagedModel("its estimator " + ("encodes nominal inputs its record does not have" if encoded else
                                               "does not encode the nominal inputs its record has"))
    if not encoded:
        return estimator
    steps = estimator.steps
    if len(steps) != 2 or steps[1][0] != "learn" or not isinstance(steps[0][1], ColumnTransformer):
        raise DamagedModel(f"its pipeline has the steps {[name for name, _ in steps]}, "
                           f"not [{ENCODE_STEP!r}, 'learn'] of a column transformer and the learner")
    return steps[1][1]


def _check_form(fitted: Any, template: Any, system: str) -> None:
    """`fitted` is of the type `template` is, and so is each of its pipeline's steps."""
    from sklearn.pipeline import Pipeline

    if type(fitted) is not type(template):
        raise DamagedModel(f"it holds a {type(fitted).__name__} where {system} makes a {type(template).__name__}")
    if isinstance(template, Pipeline):
        names = [name for name, _ in fitted.steps]
        if names != [name for name, _ in template.steps]:
            raise DamagedModel(f"its pipeline has the steps {names}, {system} makes "
                               f"{[name for name, _ in template.steps]}")
        for (_, step), (_, expected) in zip(fitted.steps, template.steps, strict=True):
            _check_form(step, expected, system)


def _check_answers(estimator: Any, record: ModelRecord, known: dict[int, list[Any]]) -> None:
    """One call with a row of the record's inputs (a nominal one its first symbol) answers as
    many values as the record has outputs; every part being checked, a failure here is an
    inconsistency between them."""
    row = np.array([[known[i][0] if i in known else 0.0 for i in range(len(record.inputs))]],
                   dtype=object if known else float)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            answer = np.asarray(estimator.predict(row))
    except Exception as error:
        raise DamagedModel(f"its estimator fails to answer ({type(error).__name__}: {error})") from None
    if answer.size != len(record.outputs):
        raise DamagedModel(f"its estimator answers {answer.size} values, its record names {len(record.outputs)} "
                           f"outputs ({', '.join(record.outputs)})")
    if answer.dtype.kind == "f" and not np.isfinite(answer).all():
        raise DamagedModel(f"its estimator answers {answer.reshape(-1).tolist()}")


_WHAT = {MODEL_FORMAT: "a roll model", RULE_FORMAT: "a roll decision rule"}


def _check_format(path: Path, content: Any, expected: str) -> None:
    def refused(reason: str) -> ModelFileError:  # a model file can be learned anew; a rule file is said as it is
        if expected == MODEL_FORMAT:
            return DamagedModelFile(path, reason, _relearn(_problem_of_file(path)))
        return ModelFileError(path, reason)

    found = content.get("format") if isinstance(content, dict) else None
    if not isinstance(found, str) or found != expected:
        holds = _WHAT.get(found, "") if isinstance(found, str) else ""
        if holds:  # a roll file of the other kind: not damaged, only not this kind
            raise ModelFileError(path, f"is not {_WHAT[expected]} file: it holds {holds}")
        raise refused(f"is not {_WHAT[expected]} file: it holds a {type(content).__name__}, with no record of "
                      "what it was learned from")
    version = content.get("format_version")
    if type(version) is not int or version not in READ_VERSIONS[expected]:
        raise refused(f"is {_WHAT[expected]} file of format version {version!r}; this roll reads "
                      f"version {' and '.join(map(str, READ_VERSIONS[expected]))}")


# -- decision rules ---------------------------------------------------------------------------


@dataclass(frozen=True)
class RuleRecord:
    """A decision rule as it was put in use: `decision_function(function(decision(routine,
    parameter, alternatives)), goal(model(model_routine, model_kind)))`, the id `rule`, from
    the spec file with that sha256, saved at `saved_at` (ISO 8601, UTC). It learns nothing of
    its own: its file says which rule the executor used, so the next one uses it again, and
    the rule's model is the problem `model_problem`'s."""

    rule: str
    routine: str
    parameter: str
    alternatives: tuple[Any, ...]
    goal: str
    model_routine: str
    model_kind: str
    model_problem: str
    spec_file: str
    spec_sha256: str
    saved_at: str

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RuleRecord:
        return cls(**{**data, "alternatives": tuple(data["alternatives"])})


def save_rule_file(record: RuleRecord, path: str | os.PathLike[str]) -> None:
    """Writes the decision rule file `path`, a skops file of a plain dict like a model file's."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    save_model({"format": RULE_FORMAT, "format_version": RULE_FORMAT_VERSION, "record": record.to_dict()}, path)


def read_rule_file(path: str | os.PathLike[str]) -> RuleRecord:
    """The record of a decision rule file, loaded without executing code and trusting no type.

    Raises ModelFileError for a missing or corrupt file, or one that is not a rule file (a
    model file is named as such)."""
    path = Path(path)
    content = _load(path, (), "use the decision rule again (use_decision_rule) to save it anew")
    _check_format(path, content, RULE_FORMAT)
    try:
        return RuleRecord.from_dict(content["record"])
    except (KeyError, TypeError, ValueError) as error:
        raise ModelFileError(path, f"has a damaged record ({type(error).__name__}: {error})") from None


def spec_hash(spec_file: str) -> str:
    """The sha256 of a spec file as it was loaded, which records name; a file loaded around
    roll_exec.specs is hashed as it is now."""
    try:
        return content_hash(spec_file)
    except KeyError:
        return hashlib.sha256(Path(spec_file).read_bytes()).hexdigest()


# -- history --------------------------------------------------------------------------------

@dataclass(frozen=True)
class HistoryEntry:
    """One learning attempt of a problem.

    `outcome` is "registered" (the new model is in use), "kept" (it was not better beyond
    noise than the model in use, which stays), "refused" (no better than its baseline, so not
    put in use) or "failed" (no model; `reason` says why). `file` is the new model's file,
    relative to the models folder. `errors` and `baseline_errors` are per output, in its unit;
    `validation_error` is the first output's.
    """

    problem: str
    learned_at: str
    outcome: str
    reason: str
    validation_error: float | None = None
    previous_error: float | None = None
    training: int = 0
    held_out: int = 0
    file: str | None = None
    executor_time: float | None = None
    errors: dict[str, float] | None = None
    baseline_errors: dict[str, float] | None = None


_ENTRY_TYPES: dict[str, tuple[type, ...]] = {
    "problem": (str,), "learned_at": (str,), "outcome": (str,), "reason": (str,),
    "validation_error": (int, float, type(None)), "previous_error": (int, float, type(None)), "training": (int,),
    "held_out": (int,), "file": (str, type(None)), "executor_time": (int, float, type(None)),
    "errors": (dict, type(None)), "baseline_errors": (dict, type(None))}
OUTCOMES = ("registered", "kept", "refused", "failed")


def _history_entry(data: Any) -> HistoryEntry:
    """The entry of a history line's JSON; TypeError or ValueError naming what is wrong."""
    if not isinstance(data, dict):
        raise TypeError(f"a {type(data).__name__}, not an object")
    for name, value in data.items():
        if name not in _ENTRY_TYPES:
            raise ValueError(f"an unknown field {name!r}")
        if isinstance(value, bool) or not isinstance(value, _ENTRY_TYPES[name]) or (
                isinstance(value, dict) and not all(isinstance(v, int | float) and not isinstance(v, bool)
                                                    for v in value.values())):
            raise TypeError(f"its {name} is {value!r}")
    entry = HistoryEntry(**data)  # a missing field is a TypeError
    if not entry.problem or "/" in entry.problem or entry.problem.startswith("."):
        raise ValueError(f"its problem is {entry.problem!r}, not the name of a learning problem")
    if entry.outcome not in OUTCOMES:
        raise ValueError(f"its outcome is {entry.outcome!r}, not one of {', '.join(OUTCOMES)}")
    return entry


class ModelHistory:
    """The history of a models folder: every learning attempt, in order, in history.jsonl.

    Each learned model is also kept in `history/<problem>-<n>.skops`, so an earlier one can
    be loaded again; `<problem>.skops` beside the history is the model in use.
    """

    def __init__(self, folder: str | os.PathLike[str]) -> None:
        self.folder = Path(folder)
        self.path = self.folder / "history.jsonl"

    def append(self, entry: HistoryEntry) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        with self.path.open("a", encoding="utf-8") as file:
            file.write(json.dumps(asdict(entry)) + "\n")

    def entries(self, problem: str | None = None) -> list[HistoryEntry]:
        """The attempts, oldest first; of one problem if given. A damaged line is skipped with a
        warning naming its line (`read` says which were)."""
        entries, damaged = self.read()
        for message in damaged:
            log.warning("%s", message)
        return [entry for entry in entries if problem is None or entry.problem == problem]

    def read(self) -> tuple[list[HistoryEntry], list[str]]:
        """(every attempt, oldest first; a message `file:line: ...` for each line that is not one)."""
        if not self.path.exists():
            return [], []
        entries, damaged = [], []
        for number, raw in enumerate(self.path.read_bytes().splitlines(), start=1):
            try:
                entries.append(_history_entry(json.loads(raw.decode("utf-8"))))
            except (ValueError, TypeError) as error:  # UnicodeDecodeError is a ValueError
                damaged.append(f"{self.path}:{number}: a damaged history entry is skipped: {error}")
        return entries, damaged

    def current_file(self, problem: str) -> Path:
        """Where the model in use of `problem` is kept, the file `load_models` reads."""
        return self.folder / f"{problem}.skops"

    def next_file(self, problem: str) -> Path:
        """A new file in history/ for the next learned model of `problem`."""
        numbers = [int(p.stem.rsplit("-", 1)[1]) for p in (self.folder / "history").glob(f"{problem}-*.skops")
                   if p.stem.rsplit("-", 1)[1].isdigit()]
        return self.folder / "history" / f"{problem}-{max(numbers, default=0) + 1:04d}.skops"
