"""`roll query` and `roll shell`: Prolog questions over the events and episodes of recorded logs.

    roll query LOG... 'episode(navigation_time_exp, E), episode_duration(E, D)' --spec SPEC
    roll shell LOG... --spec SPEC

Both read every event of the logs into Prolog's store (each log a run, under the run id it
records) and load the specs, so that the episodes of their experiences can be asked for, then
load `prolog/roll.pl`, the API of such questions (docs/prolog-api.md). The goal of `roll query`,
and every goal typed in `roll shell`, is checked by SWI-Prolog's library(sandbox) before it
runs, and by an allow-list of what a question may call (prolog/question_bounds.pl): nothing that
could touch files, processes, the network or the store is run. Each question is bounded in depth,
size, inferences, time and memory (docs/prolog-api.md, The sandbox).
"""

from __future__ import annotations

import json
import logging
import os
import re
import resource
import select
import shlex
import signal
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from enum import Enum
from pathlib import Path

import typer
from typer.core import TyperCommand

from .common import (USAGE_ERROR, default_spec, fail, require_files, require_spec_files, user_mistakes,
                     warnings_to_stderr)

log = logging.getLogger(__name__)

NO_SOLUTION = 1

# What a question may take beyond what roll holds once the logs are read: its address space
# grows by at most this much (the child's RLIMIT_AS), and it is ended this long after its time
# limit if a built-in it called never returned to Prolog to see the limit.
QUESTION_MEMORY = 2 << 30
QUESTION_GRACE = 5.0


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
    from roll_exec.prolog import PrologEventStore, bridge
    from roll_ros2.reader import open_event_log

    runs: list[str] = []
    for path in logs:
        with open_event_log(path) as recorded:  # a ROS 2 bag too, through the loaded specs' mapping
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
    require_spec_files(command, specs)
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
    from roll_exec.prolog import prolog  # first: it sets up SWI-Prolog for janus

    from janus_swi import PrologError

    sys.stdout.flush()  # Prolog writes to the same stdout
    options = {"F": output.value, "L": float(time_limit), "M": "inf" if limit is None else int(limit)}
    try:
        answer = prolog().query_once(
            "roll:question(Text, [format(F), time_limit(L), max_solutions(M)], -(Status, Count, Message))",
            {"Text": goal, **options})
    except PrologError as error:
        if "Broken pipe" in str(error):  # the reader of a pipe stopped reading, as `| head` does
            raise BrokenPipeError(str(error)) from None
        return "error", 0, f"the goal raised an error: {str(error)[:2000]}"  # what question/3 itself did not catch
    return answer["Status"], answer["Count"], answer["Message"]


def ask_bounded(goal: str, output: Format = Format.text, time_limit: float = 60.0,
                limit: int | None = None) -> tuple[str, int, str]:
    """`ask` in a child process, forked once the logs are read, whose address space may grow by
    QUESTION_MEMORY at most: a question that still kills its process (a C built-in that overflows
    the C stack, an allocation past the bound, a built-in that never returns) ends with a message,
    status `crashed`, `memory_limit` or `time_limit`, and roll lives on. Solutions go straight to
    stdout as the child finds them; what the child says on stderr is passed on when it ended well."""
    from roll_exec.prolog import prolog

    # the child has the forking thread only: SWI-Prolog's garbage collector thread is stopped
    # first, so that the child collects in its own thread
    prolog().query_once("catch(set_prolog_gc_thread(false), _, true)")
    sys.stdout.flush()
    sys.stderr.flush()
    reader, writer = os.pipe()
    with tempfile.TemporaryFile() as errors:
        pid = os.fork()
        if pid == 0:
            _answer_in_child(reader, writer, errors.fileno(), goal, output, time_limit, limit)
        os.close(writer)
        reply, killed = _reply(reader, time_limit + QUESTION_GRACE, pid)
        _, wait_status = os.waitpid(pid, 0)
        errors.seek(0)
        said = errors.read().decode(errors="replace")
    if reply is not None:
        sys.stderr.write(said)
        status, count, message = reply
        if status == "broken_pipe":
            raise BrokenPipeError(message)
        return status, count, message
    return _ending(wait_status, killed, said, time_limit)


def _answer_in_child(reader: int, writer: int, stderr: int, goal: str, output: Format, time_limit: float,
                     limit: int | None) -> None:
    """The child's part: bounds set, the question asked, its outcome written to the pipe as JSON."""
    try:
        os.close(reader)
        os.dup2(stderr, 2)
        _bound_memory()
        try:
            outcome = ask(goal, output, time_limit, limit)
        except BrokenPipeError as error:
            outcome = ("broken_pipe", 0, str(error))
        try:
            sys.stdout.flush()
        except BrokenPipeError as error:
            outcome = ("broken_pipe", 0, str(error))
        os.write(writer, json.dumps(outcome).encode())
    finally:
        os._exit(0)  # no exit handlers: the parent's Prolog and files are the parent's


def _bound_memory() -> None:
    with open("/proc/self/status") as status:
        held = next(int(line.split()[1]) * 1024 for line in status if line.startswith("VmSize:"))
    _, hard = resource.getrlimit(resource.RLIMIT_AS)
    bound = held + QUESTION_MEMORY
    if hard != resource.RLIM_INFINITY:
        bound = min(bound, hard)
    resource.setrlimit(resource.RLIMIT_AS, (bound, hard))


def _reply(reader: int, seconds: float, pid: int) -> tuple[tuple[str, int, str] | None, bool]:
    """The child's outcome, read until it closes the pipe; (None, killed) when it wrote none, killed
    true when it was still running `seconds` on and was ended."""
    deadline = time.monotonic() + seconds
    chunks = []
    try:
        while True:
            left = deadline - time.monotonic()
            ready, _, _ = select.select([reader], [], [], max(left, 0))
            if not ready:
                os.kill(pid, signal.SIGKILL)
                return None, True
            chunk = os.read(reader, 1 << 16)
            if not chunk:
                break
            chunks.append(chunk)
    finally:
        os.close(reader)
    if not chunks:
        return None, False
    status, count, message = json.loads(b"".join(chunks))
    return (status, count, message), False


_MEMORY_MARKS = ("could not allocate memory", "Cannot allocate memory", "out of memory", "Out of memory",
                 "bad_alloc", "not enough memory")


def _ending(wait_status: int, killed: bool, said: str, time_limit: float) -> tuple[str, int, str]:
    """What to say of a child that ended without an outcome."""
    if killed:
        return "time_limit", 0, (f"no answer within the time limit of {time_limit:g} s (--time-limit): a built-in "
                                 f"the goal called did not return, and the question was ended")
    if any(mark in said for mark in _MEMORY_MARKS):
        return "memory_limit", 0, (f"the goal needed more than the {QUESTION_MEMORY >> 30} GiB of memory a question "
                                   f"may take, and the question was ended")
    if os.WIFSIGNALED(wait_status):
        how = f"signal {signal.Signals(os.WTERMSIG(wait_status)).name}"
    else:
        how = f"exit status {os.WEXITSTATUS(wait_status)}"
    from roll_exec.prolog import prolog

    depth = prolog().query_once("roll_question_bounds:question_bound(depth, D)")["D"]
    return "crashed", 0, (f"the question crashed SWI-Prolog ({how}): a built-in it called failed on what it was "
                          f"given, most likely a term nested deeper than a question's bound of {depth} levels or too "
                          f"large; nothing was changed")


def is_file(text: str) -> bool:
    """`text` names a file; a text no path can be (too long, a NUL in it) names none."""
    try:
        return Path(text).is_file()
    except (OSError, ValueError):
        return False


def usage(log: str = "runs/RUN-ID/events.mcap") -> str:
    return f"roll query LOG... GOAL, e.g. roll query {shlex.quote(log)} 'episode(navigation_time_exp, E)'"


class QueryCommand(TyperCommand):
    """`roll query`, saying which of LOG and GOAL is missing: the parser gives a lone argument to
    GOAL, the last, and would report LOG missing even when the lone argument is a log."""

    def parse_args(self, ctx: typer.Context, args: list[str]) -> list[str]:
        given = list(args)
        try:
            return super().parse_args(ctx, args)
        except Exception as error:  # click's MissingParameter, which typer (0.29) no longer exports
            if getattr(getattr(error, "param", None), "name", None) != "logs":
                raise
            lone = self.make_parser(ctx).parse_args(args=given)[0].get("goal")
        raise fail("query", missing_argument(lone)) from None


def missing_argument(lone: str | None) -> str:
    """What is missing when no log came before the goal: the goal, when the lone argument is a log."""
    if lone is None:
        return f"give the logs and the goal: {usage()}"
    if lone.endswith(".mcap") or is_file(lone):
        return f"the goal is missing: write it after the logs, {usage(lone)}"
    return f"no log given before the goal {lone}: {usage()}"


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
    if is_file(goal) and not all(path.is_file() for path in logs):
        raise fail("query", f"the goal comes after the logs: roll query LOG... 'GOAL' (given the goal {goal})")
    if goal.endswith(".mcap") and is_file(goal):
        raise fail("query", f"the goal is missing: the last argument, {goal}, is a log; the goal comes last, "
                            f"{usage(str(logs[0]))}")
    prepare("query", logs, spec)
    status, count, message = ask_bounded(goal, output, time_limit, limit)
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
    if not sys.stdin.isatty():  # goals from a file or a pipe: the toplevel would read them as its answers
        raise typer.Exit(answer_script(sys.stdin.read()))
    janus = prolog()
    experiences = janus.query_once("findall(_X, roll:experience(_X), Xs)")["Xs"]
    print(f"roll shell: runs {', '.join(runs)}; experiences {', '.join(experiences) or '(none)'}.\n"
          "Ask, e.g., episode(Exp, E), episode_begin(E, T).  The predicates: docs/prolog-api.md.\n"
          "Goals are checked by library(sandbox) (no files, processes or network). Ctrl-D or halt. ends.",
          flush=True)
    janus.query_once("roll:sandbox_shell")
    # SWI-Prolog's prompt names the typein module unless it is `user`: roll_question would be a
    # name the user never chose, so the prompt is the usual one without it
    janus.query_once("set_prolog_flag(toplevel_prompt, '~d~l~! ?- ')")
    janus.prolog()


def answer_script(text: str) -> int:
    """Asks each goal of `text` in turn, as `roll query` asks one, with every solution printed after
    the goal (`?- GOAL`), `false.` when there is none; a refused goal or one that raises is said so on
    stderr and the next is asked. Ends at `halt.`; the exit status, 2 if any goal was refused or
    raised, else 0.

    SWI-Prolog's toplevel reads the answer to "more solutions?" as single characters, so on a pipe it
    would take the next goals' characters for answers; hence goals read here, not by the toplevel."""
    status = 0
    for goal in script_goals(text):
        if HALT.fullmatch(goal):
            break
        print(f"?- {goal}", flush=True)
        outcome, count, message = ask_bounded(goal)
        if outcome != "ok":
            print(f"roll shell: {message}", file=sys.stderr, flush=True)
            status = USAGE_ERROR
        elif count == 0:
            print("false.", flush=True)
    return status


HALT = re.compile(r"halt(\(\s*\d*\s*\))?\s*\.?")

# The next term of the text from Offset on, read by SWI-Prolog as the toplevel reads it: it begins
# at character Start (0 when a syntax error hides where: the layout and comments before it then go
# with it) and ends at C (a term with a syntax error too: the reader skips to its full stop); Eof
# is true when none is left.
_NEXT_TERM = ("sub_string(Text, Offset, _, 0, _Rest), setup_call_cleanup(open_string(_Rest, _S), "
              "(catch(read_term(_S, _T, [syntax_errors(error), term_position(_P)]), _, true), "
              "character_count(_S, C), (_T == end_of_file -> Eof = true ; Eof = false), "
              "(nonvar(_P) -> stream_position_data(char_count, _P, Start) ; Start = 0)), close(_S))")


def script_goals(text: str) -> Iterator[str]:
    """The goals of a text of goals, each ended by its full stop, as Prolog reads them (quotes,
    comments and `0'.` included); a goal with a syntax error is one too, for `ask` to report."""
    from roll_exec.prolog import prolog

    offset = 0
    while offset < len(text):
        term = prolog().query_once(_NEXT_TERM, {"Text": text, "Offset": offset})
        if term["Eof"] == "true" or term["C"] == 0:
            return
        yield text[offset + term["Start"]:offset + term["C"]].strip()
        offset += term["C"]


def register(app: typer.Typer) -> None:
    """Adds this module's commands to the `roll` app."""
    app.command("query", cls=QueryCommand)(query_command)
    app.command("shell")(shell_command)


