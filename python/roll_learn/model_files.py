"""Model files: a learned model and what it was learned from, in one skops file; their history.

A model file is the skops file of a plain dict, so it loads without executing code and with
no type trusted beyond `roll_learn.learners.TRUSTED_TYPES`:

    {"format": "roll-model", "format_version": 1,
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
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from skops.io.exceptions import UntrustedTypesFoundException

from roll_exec.specs import content_hash

from .errors import ModelFileError
from .learners import load_model, save_model

log = logging.getLogger(__name__)

MODEL_FORMAT = "roll-model"
RULE_FORMAT = "roll-decision-rule"
FORMAT_VERSION = 1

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


def save_model_file(estimator: Any, record: ModelRecord, path: str | os.PathLike[str]) -> None:
    """Writes the model file `path`: the estimator with its record, replaced whole."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    save_model({"format": MODEL_FORMAT, "format_version": FORMAT_VERSION,
                "estimator": estimator, "record": record.to_dict()}, path)


def read_model_file(path: str | os.PathLike[str], *,
                    extra_trusted: Sequence[str] = ()) -> tuple[Any, ModelRecord]:
    """The estimator and record of a model file, loaded without executing code.

    Raises ModelFileError for a missing or corrupt file, a type that is not trusted, or a
    file that is not a roll model (a bare estimator has no record). Whether the model fits
    a loaded learning problem is `roll_learn.problems.read_model`'s question.
    """
    path = Path(path)
    return _model_of(path, _load(path, extra_trusted))


def _load(path: Path, extra_trusted: Sequence[str]) -> Any:
    if not path.is_file():
        raise ModelFileError(path, "no such file")
    try:
        return load_model(path, extra_trusted=extra_trusted)
    except UntrustedTypesFoundException as error:
        raise ModelFileError(path, f"holds types roll does not trust, so it is not loaded: {error}") from None
    except Exception as error:  # skops reports a damaged zip or schema by many exception types
        raise ModelFileError(path, f"is not a readable model file ({type(error).__name__}: {error})") from None


def _model_of(path: Path, content: Any) -> tuple[Any, ModelRecord]:
    _check_format(path, content, MODEL_FORMAT)
    try:
        record = ModelRecord.from_dict(content["record"])
        estimator = content["estimator"]
    except (KeyError, TypeError, ValueError) as error:
        raise ModelFileError(path, f"has a damaged record ({type(error).__name__}: {error})") from None
    return estimator, record


_WHAT = {MODEL_FORMAT: "a roll model", RULE_FORMAT: "a roll decision rule"}


def _check_format(path: Path, content: Any, expected: str) -> None:
    found = content.get("format") if isinstance(content, dict) else None
    if found != expected:
        holds = _WHAT.get(found, f"a {type(content).__name__}, with no record of what it was learned from")
        raise ModelFileError(path, f"is not {_WHAT[expected]} file: it holds {holds}")
    if content.get("format_version") != FORMAT_VERSION:
        raise ModelFileError(path, f"is {_WHAT[expected]} file of format version {content.get('format_version')!r}; "
                                   f"this roll reads version {FORMAT_VERSION}")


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
    save_model({"format": RULE_FORMAT, "format_version": FORMAT_VERSION, "record": record.to_dict()}, path)


def read_rule_file(path: str | os.PathLike[str]) -> RuleRecord:
    """The record of a decision rule file, loaded without executing code and trusting no type.

    Raises ModelFileError for a missing or corrupt file, or one that is not a rule file (a
    model file is named as such)."""
    path = Path(path)
    content = _load(path, ())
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
        """The attempts, oldest first; of one problem if given. A damaged line is skipped."""
        if not self.path.exists():
            return []
        entries = []
        for number, line in enumerate(self.path.read_text(encoding="utf-8").splitlines(), start=1):
            try:
                entry = HistoryEntry(**json.loads(line))
            except (ValueError, TypeError) as error:
                log.warning("%s:%d: a damaged history entry is skipped: %s", self.path, number, error)
                continue
            if problem is None or entry.problem == problem:
                entries.append(entry)
        return entries

    def current_file(self, problem: str) -> Path:
        """Where the model in use of `problem` is kept, the file `load_models` reads."""
        return self.folder / f"{problem}.skops"

    def next_file(self, problem: str) -> Path:
        """A new file in history/ for the next learned model of `problem`."""
        numbers = [int(p.stem.rsplit("-", 1)[1]) for p in (self.folder / "history").glob(f"{problem}-*.skops")
                   if p.stem.rsplit("-", 1)[1].isdigit()]
        return self.folder / "history" / f"{problem}-{max(numbers, default=0) + 1:04d}.skops"
