"""`roll learn` and `roll models`: fit a learning problem from a store's experiences; list its models.

A store is a folder of experience classes (`roll run`'s run folder, `roll observe --out`);
its models and their history are in `<store>/models/` (roll_learn.model_files).
"""

from __future__ import annotations

import json
import logging
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import typer


from .common import (PROBLEMS_FOUND, database_option, default_spec, fail, require_spec_files, use_database,
                     user_mistakes, warnings_to_stderr, wide_console)

if TYPE_CHECKING:
    from roll_learn.model_files import HistoryEntry, ModelHistory

# roll_learn.problems.DEFAULT_MIN_EXAMPLES, written out so that --help need not import scikit-learn
DEFAULT_MIN_EXAMPLES = 10

log = logging.getLogger(__name__)


def models_folder(store: Path) -> Path:
    return store / "models"


def store_hint() -> str:
    """What to give --store, naming the run folders of `roll run`'s default --out if there are any."""
    runs = sorted(folder for folder in Path("runs").glob("*/") if (folder / "summary.json").is_file())
    named = f" such as {', '.join(map(str, runs[-3:]))}" if runs else ""
    return f"; give --store a folder of stored experiences: a run folder of roll run{named}, or roll observe's --out"


def learn_problem(problem: str, specs: list[Path], store_dir: Path, min_examples: int,
                  force: bool = False) -> tuple[str, bool, list[str]]:
    """Learns `problem` from the store: lines saying what was learned, how well against its
    baseline, and whether it is now in use; whether it was refused as no better than its
    baseline; and what was wrong with a damaged model in use (which the new one then replaced).

    `learn` compares the new model with the store's model in use on the same held-out
    experiences, so it replaces it only when it is better beyond noise."""
    from roll_exec import Executor
    from roll_exec.prolog import bridge
    from roll_learn.acquisition import ExperienceStore
    from roll_learn.errors import NotEnoughExperiences, RollError, UninformativeExperiences
    from roll_learn.observe import load_specs
    from roll_learn.problems import learn, load_models

    problems = [name for name in load_specs(specs) if bridge("py_learning_problem", name, fail=None) is not None]
    if problem not in problems:
        raise RollError(f"no learning problem {problem} in the specs; learn one of: {', '.join(problems)}"
                        if problems else f"no learning problem {problem} in the specs: they define none")
    executor = Executor()
    loaded = load_models(models_folder(store_dir), executor, [problem])  # a damaged one is said at the end
    store = ExperienceStore(store_dir)
    try:
        result = learn(problem, store, executor, min_examples=min_examples, models_dir=models_folder(store_dir),
                       force=force)
    except NotEnoughExperiences as error:
        if isinstance(error, UninformativeExperiences):  # more of the same would not help
            raise
        raise RollError(f"{error}: observe more runs into the store (roll observe LOG... --out {store_dir}), "
                        "or lower --min-examples") from None
    finally:
        store.close()
    return ("\n".join(result.describe()), result.refused,
            [f"{error.path} {error.damage}" for error in loaded.damaged.values()])


def learn_command(
    problem: str = typer.Argument(..., help="the learning problem's id, e.g. go2pose_time_model", show_default=False,
                                metavar="PROBLEM"),
    spec: list[Path] = typer.Option(None, "--spec", help="a spec file (.pl); repeatable [default: the specs the "
                                                         "store's experiences were made with]", show_default=False),
    store: Path = typer.Option(Path("experiences"), "--store", help="the folder of the stored experiences "
                                                                    "(a run folder, or observe's --out)"),
    min_examples: int = typer.Option(DEFAULT_MIN_EXAMPLES, "--min-examples", min=2,
                                     help="experiences needed to learn, training and held out"),
    force: bool = typer.Option(False, "--force", help="put the new model in use even if it is no better than "
                                                      "its baseline or the model in use"),
    database: str = database_option(),
) -> None:
    """Fits a learning problem's model from the stored experiences.

    Prints its error per output beside predicting the mean (or the majority class) on the same held-out
    experiences, R² or accuracy, and k-fold cross-validation for fewer than 50 experiences. The new model
    is put in use only if it beats that baseline and, by a paired t-test on the same held-out experiences,
    the model in use. Model files and the history are written to STORE/models/.
    """
    warnings_to_stderr("learn")
    use_database(database)
    if database:  # the rows are in the database; the store folder holds the models (and the problem's own class)
        store.mkdir(parents=True, exist_ok=True)
    if not store.is_dir():
        raise fail("learn", f"no such store folder: {store}{store_hint()}")
    if not spec:
        spec = _store_specs(store)
    require_spec_files("learn", spec)
    with user_mistakes("learn"):
        text, refused, damaged = learn_problem(problem, spec, store, min_examples, force)
    print(text)
    if damaged:  # replaced now, but something damaged the file: said, and the exit status says so
        raise fail("learn", f"the model in use {damaged[0]}: it was not compared with, and the new model "
                            "replaced it", PROBLEMS_FOUND)
    if refused:  # a CI job that learns should notice a model no better than its baseline
        raise typer.Exit(PROBLEMS_FOUND)


def _store_specs(store: Path) -> list[Path]:
    """The spec files the store's experiences were made with, said on stderr; exits naming the
    file when one is gone or has changed since."""
    from roll_learn.store_specs import StoreSpecError, store_spec_files

    try:
        specs = store_spec_files(store)
    except StoreSpecError as error:
        raise fail("learn", str(error)) from None
    if not specs:  # a store of an older roll, or written by hand: the bundled spec, as before
        print(f"roll learn: the store records no specs; learning with {default_spec()}", file=sys.stderr)
        return [default_spec()]
    print(f"roll learn: the specs the store's experiences were made with: {', '.join(map(str, specs))}",
          file=sys.stderr)
    return specs


def outcome_text(entry: HistoryEntry) -> str:
    """The outcome of a learning attempt as `roll models` words it, in its table and its JSON."""
    if entry.outcome == "failed":
        return "failed"
    if entry.outcome == "kept":
        return "kept the previous"
    if entry.outcome == "refused":
        return "refused: no better than its baseline"
    first = entry.previous_error is None and entry.reason.startswith("the first model")
    return "first model" if first else "replaced the previous"


def models_command(
    store: Path = typer.Option(Path("experiences"), "--store", help="the folder of the stored experiences"),
    as_json: bool = typer.Option(False, "--json", metavar="", help="the history as JSON lines, outcomes worded "
                                                                   "as in the table"),
    check: bool = typer.Option(False, "--check", metavar="",
                               help="also read each model in use, to find a damaged one (loads scikit-learn)"),
    database: str = database_option(),
) -> None:
    """Lists the models learned in a store: validation error, its baseline's, time, and whether each was put in use.

    Oldest first, failed attempts too, from STORE/models/history.jsonl (learned from --database's rows or the
    store's own: the models folder is the store's either way).
    """
    if not store.is_dir():
        raise fail("models", f"no such store folder: {store}{store_hint()}")
    from roll_exec.flat_values import without_noise
    from roll_learn.model_files import ModelHistory

    warnings_to_stderr("models")
    history = ModelHistory(models_folder(store))
    with user_mistakes("models"):
        entries, damaged = history.read()
        for message in damaged:
            log.warning("%s", message)
        if check:  # reading a model file takes scikit-learn, seconds a listing need not wait for
            damaged += damaged_models_in_use(history, entries)
    if not entries and not damaged:
        print(f"no models learned in {store} (no {history.path})", file=sys.stderr)
        return
    if as_json:
        for entry in entries:
            print(json.dumps(without_noise({**entry.__dict__, "outcome": outcome_text(entry)})))
    else:
        show_history(store, entries)
    if damaged:
        raise fail("models", f"{store}: {len(damaged)} damaged history line{'s' if len(damaged) > 1 else ''} "
                             "or model files (the warnings above say which and what to do)", PROBLEMS_FOUND)


def damaged_models_in_use(history: ModelHistory, entries: list[HistoryEntry]) -> list[str]:
    """A warning, logged and returned, for each problem's model in use that is damaged: the file
    the next start of the plan would load."""
    from roll_learn.errors import DamagedModelFile
    from roll_learn.model_files import read_model_file

    damaged = []
    for problem in dict.fromkeys(entry.problem for entry in entries):
        path = history.current_file(problem)
        if not path.is_file():
            continue
        try:
            read_model_file(path)
        except DamagedModelFile as error:
            damaged.append(str(error))
            log.warning("the model in use %s", error)
    return damaged


def show_history(store: Path, entries: list[HistoryEntry]) -> None:
    from rich.table import Table

    table = Table(title=f"models of {store}", title_justify="left")
    for column in ("problem", "learned at", "validation error", "baseline error", "previous error", "training",
                   "held out", "outcome", "file"):
        table.add_column(column)
    for entry in entries:
        baseline = (entry.baseline_errors or {}).get(next(iter(entry.errors or {}), ""))
        table.add_row(entry.problem, entry.learned_at, _number(entry.validation_error), _number(baseline),
                      _number(entry.previous_error), str(entry.training), str(entry.held_out), outcome_text(entry),
                      entry.file or entry.reason)
    wide_console().print(table)


def _number(value: float | None) -> str:
    return "" if value is None else f"{value:.4g}"


def register(app: typer.Typer) -> None:
    """Adds this module's commands to the `roll` app."""
    app.command("learn")(learn_command)
    app.command("models")(models_command)
