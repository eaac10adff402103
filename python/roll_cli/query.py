"""`roll query` and `roll shell`: Prolog questions over the events and episodes of recorded logs.

    roll query LOG... 'episode(navigation_time_exp, E), episode_duration(E, D)' --spec SPEC
    roll shell LOG... --spec SPEC

Both read every event of the logs into Prolog's store (each log a run, under the run id it
records) and load the specs, so that the episodes of their experiences can be asked for, then
load `prolog/roll.pl`, the API of such questions (docs/prolog-api.md). The goal of `roll query`,
and every goal typed in `roll shell`, is checked by SWI-Prolog's library(sandbox) before it
runs: nothing that could touch files, processes, the network or the store is run.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from enum import Enum
from pathlib import Path

import typer

from .common import default_spec, fail, require_files, user_mistakes, warnings_to_stderr

log = logging.getLogger(__name__)

NO_SOLUTION = 1


class Format(str, Enum):
    text = "text"
    json = "json"


def load_logs(logs: Sequence[Path]) -> list[str]:
    """Reads every event of each log into Prolog's store, one run per log; returns the run ids.

    A log is the run whose id it records. Two logs recording the same id would be one run, the
    second replacing the first, so the second gets the id with `-2` (then `-3`...) and a warning.
    Questions come once the whole log is in, so its chunks go to the store as they are read
    (roll_learn's observe_log cuts batches as a live observer sees them, which only recognition
    while reading needs).
    """
    from roll_exec.mcap_log import McapEventReader
    from roll_exec.prolog import PrologEventStore, bridge

    runs: list[str] = []
    for path in logs:
        with McapEventReader(path) as recorded:
            run = distinct_run_id(recorded.run, runs)
            if run != recorded.run:
                log.warning("%s records run id %r, as an earlier log does: its events are run %r", path,
                            recorded.run, run)
            store = PrologEventStore(run)
            for chunk in recorded.batches():
                store.write_batch(chunk)
        bridge("py_log_complete", run)  # every task that ended is complete: its episode can be asked for
        runs.append(run)
    return runs


def distinct_run_id(run: str, taken: Sequence[str]) -> str:
    """`run`, or `run-N` with the least N from 2 that no earlier log took."""
    candidate, n = run, 1
    while candidate in taken:
        n += 1
        candidate = f"{run}-{n}"
    return candidate


def load_question_api() -> None:
    """Loads prolog/roll.pl beside roll's other modules."""
    from roll_exec.prolog import prolog, prolog_file

    prolog().query_once("atom_string(F, S), use_module(F)", {"S": prolog_file("roll")})


def prepare(command: str, logs: Sequence[Path], specs: Sequence[Path]) -> list[str]:
    """Specs loaded, logs read, the question API loaded; the run ids. A user's mistake ends the
    command with a message and exit status 2."""
    from roll_exec.specs import load_spec

    warnings_to_stderr(command)
    require_files(command, specs, "spec file")
    require_files(command, logs, "log")
    with mistakes_reported(command):
        for spec in specs:
            load_spec(spec)
        runs = load_logs(logs)
        load_question_api()
    return runs


@contextmanager
def mistakes_reported(command: str) -> Iterator[None]:
    """common.user_mistakes, entered only when there is a mistake to report: it imports roll_learn,
    and with it scikit-learn, seconds that a question over a log need not wait."""
    try:
        yield
    except Exception:
        with user_mistakes(command):
            raise


def ask(goal: str, output: Format = Format.text, time_limit: float = 60.0,
        limit: int | None = None) -> tuple[str, int, str]:
    """Runs the goal under the sandbox (roll:question/3), its solutions printed on stdout as they
    are found; returns (status, solutions, message), status `ok`, `syntax`, `unsafe`, `error` or
    `time_limit`."""
    from roll_exec.prolog import prolog

    sys.stdout.flush()  # Prolog writes to the same stdout
    options = {"F": output.value, "L": float(time_limit), "M": "inf" if limit is None else int(limit)}
    answer = prolog().query_once(
        "roll:question(Text, [format(F), time_limit(L), max_solutions(M)], -(Status, Count, Message))",
        {"Text": goal, **options})
    return answer["Status"], answer["Count"], answer["Message"]


def query_command(
    logs: list[Path] = typer.Argument(..., help="MCAP logs written by roll", show_default=False, metavar="LOG"),
    goal: str = typer.Argument(..., metavar="GOAL", show_default=False,
                               help="a Prolog goal over prolog/roll.pl, e.g. "
                                    "'episode(navigation_time_exp, E), episode_duration(E, D)'"),
    spec: list[Path] = typer.Option([default_spec()], "--spec", help="a spec file (.pl) whose experiences the goal "
                                                                     "asks about; repeatable"),
    output: Format = typer.Option(Format.text, "--format", help="text (Name = Value, one solution a line) or json "
                                                                "(an array of objects)"),
    limit: int = typer.Option(None, "--limit", min=1, help="print at most this many solutions"),
    time_limit: float = typer.Option(60.0, "--time-limit", min=0.001, help="seconds the goal may run"),
) -> None:
    """Asks a Prolog question about the episodes and events of recorded logs; prints every solution.

    The goal runs under SWI-Prolog's library(sandbox): a goal that could reach files, processes or the
    network is refused. Exit status 0 when there is a solution, 1 when there is none, 2 for a refused goal,
    a goal that raised an error or ran out of time, or a mistake in the files given.
    """
    if Path(goal).is_file() and not all(path.is_file() for path in logs):
        raise fail("query", f"the goal comes after the logs: roll query LOG... 'GOAL' (given the goal {goal})")
    prepare("query", logs, spec)
    status, count, message = ask(goal, output, time_limit, limit)
    if status in ("syntax", "unsafe"):
        raise fail("query", f"{message}\n  goal: {goal}")
    if status != "ok":
        raise fail("query", f"after {count} solution{'s' if count > 1 else ''}: {message}" if count else message)
    if count == 0:
        raise fail("query", "no solution", NO_SOLUTION)


def shell_command(
    logs: list[Path] = typer.Argument(..., help="MCAP logs written by roll", show_default=False, metavar="LOG"),
    spec: list[Path] = typer.Option([default_spec()], "--spec", help="a spec file (.pl); repeatable"),
) -> None:
    """An interactive Prolog toplevel over the events and episodes of recorded logs (prolog/roll.pl loaded).

    Every goal typed is checked by library(sandbox) first, as `roll query` checks its goal, so that a
    question cannot change the store or reach files, processes or the network. End with Ctrl-D or halt.
    """
    from roll_exec.prolog import prolog

    runs = prepare("shell", logs, spec)
    janus = prolog()
    experiences = janus.query_once("findall(_X, roll:experience(_X), Xs)")["Xs"]
    print(f"roll shell: runs {', '.join(runs)}; experiences {', '.join(experiences) or '(none)'}.\n"
          "Ask, e.g., episode(Exp, E), episode_begin(E, T).  The predicates: docs/prolog-api.md.\n"
          "Goals are checked by library(sandbox) (no files, processes or network). Ctrl-D or halt. ends.",
          flush=True)
    janus.query_once("roll:sandbox_shell")
    janus.prolog()


def register(app: typer.Typer) -> None:
    """Adds this module's commands to the `roll` app."""
    app.command("query")(query_command)
    app.command("shell")(shell_command)


