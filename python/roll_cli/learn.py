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
from rich.table import Table


from .common import (database_option, default_spec, fail, require_spec_files, use_database, user_mistakes,
                     warnings_to_stderr, wide_console)

if TYPE_CHECKING:
    from roll_learn.model_files import HistoryEntry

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


def learn_problem(problem: str, specs: list[Path], store_dir: Path, min_examples: int) -> str:
    """Learns `problem` from the store; a line saying what was learned and whether it is now in use.

    The store's model in use is registered first, so the new one replaces it only when it
    validates at least as well on the same held-out experiences."""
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
    loaded = load_models(models_folder(store_dir), executor, [problem])
    for message in loaded.refused.values():
        log.warning("the model in use is not compared with: %s", message)
    store = ExperienceStore(store_dir)
    try:
        result = learn(problem, store, executor, min_examples=min_examples, models_dir=models_folder(store_dir))
    except NotEnoughExperiences as error:
        if isinstance(error, UninformativeExperiences):  # more of the same would not help
            raise
        raise RollError(f"{error}: observe more runs into the store (roll observe LOG... --out {store_dir}), "
                        "or lower --min-examples") from None
    finally:
        store.close()
    verdict = "now in use" if result.replaced else "not in use"
    return (f"learned {problem} ({result.problem.system}) from {len(result.training.y)} experiences, "
            f"{len(result.validation.y)} held out: validation error {result.validation_error:.4g} "
            f"({result.record.metric}); {result.reason}; {verdict}; model in use: {result.model_path}")


def learn_command(
    problem: str = typer.Argument(..., help="the learning problem's id, e.g. go2pose_time_model", show_default=False,
                                metavar="PROBLEM"),
    spec: list[Path] = typer.Option([default_spec()], "--spec", help="a spec file (.pl); repeatable"),
    store: Path = typer.Option(Path("experiences"), "--store", help="the folder of the stored experiences "
                                                                    "(a run folder, or observe's --out)"),
    min_examples: int = typer.Option(DEFAULT_MIN_EXAMPLES, "--min-examples", min=2,
                                     help="experiences needed to learn, training and held out"),
    database: str = database_option(),
) -> None:
    """Fits a learning problem's model from the stored experiences.

    The new model replaces the model in use only when it validates at least as well on the same held-out
    experiences. Model files and the history are written to STORE/models/.
    """
    warnings_to_stderr("learn")
    require_spec_files("learn", spec)
    use_database(database)
    if database:  # the rows are in the database; the store folder holds the models (and the problem's own class)
        store.mkdir(parents=True, exist_ok=True)
    if not store.is_dir():
        raise fail("learn", f"no such store folder: {store}{store_hint()}")
    with user_mistakes("learn"):
        print(learn_problem(problem, spec, store, min_examples))


def outcome_text(entry: HistoryEntry) -> str:
    if entry.outcome == "failed":
        return "failed"
    if entry.outcome == "kept":
        return "kept the previous"
    return "replaced the previous" if entry.previous_error is not None or "in use" in entry.reason else "first model"


def models_command(
    store: Path = typer.Option(Path("experiences"), "--store", help="the folder of the stored experiences"),
    as_json: bool = typer.Option(False, "--json", metavar="", help="the history as JSON lines, as stored"),
    database: str = database_option(),
) -> None:
    """Lists the models learned in a store: validation error, time, and whether each replaced the previous.

    Oldest first, failed attempts too, from STORE/models/history.jsonl (learned from --database's rows or the
    store's own: the models folder is the store's either way).
    """
    if not store.is_dir():
        raise fail("models", f"no such store folder: {store}{store_hint()}")
    from roll_learn.model_files import ModelHistory

    warnings_to_stderr("models")
    history = ModelHistory(models_folder(store))
    entries = history.entries()
    if not entries:
        print(f"no models learned in {store} (no {history.path})", file=sys.stderr)
        return
    if as_json:
        for entry in entries:
            print(json.dumps(entry.__dict__))
        return
    table = Table(title=f"models of {store}", title_justify="left")
    for column in ("problem", "learned at", "validation error", "previous error", "training", "held out",
                   "outcome", "file"):
        table.add_column(column)
    for entry in entries:
        table.add_row(entry.problem, entry.learned_at, _number(entry.validation_error), _number(entry.previous_error),
                      str(entry.training), str(entry.held_out), outcome_text(entry),
                      entry.file or entry.reason)
    wide_console().print(table)


def _number(value: float | None) -> str:
    return "" if value is None else f"{value:.4g}"


def register(app: typer.Typer) -> None:
    """Adds this module's commands to the `roll` app."""
    app.command("learn")(learn_command)
    app.command("models")(models_command)
