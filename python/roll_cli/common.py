"""What the `roll` subcommands share: one way to report a user's mistake, and warnings on stderr."""

from __future__ import annotations

import logging
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from importlib.resources import files
from pathlib import Path
from typing import TYPE_CHECKING

import typer

if TYPE_CHECKING:
    from rich.console import Console

# Exit statuses: a command that ran and found a problem (spec problems, nothing stored) is 1;
# a mistake in what it was given (missing file, refused spec, unknown name, unreadable log) is 2.
PROBLEMS_FOUND = 1
USAGE_ERROR = 2


def default_spec() -> Path:
    """The bundled navigation_time spec (read without importing roll's engine: --help stays quick)."""
    return Path(str(files("roll_specs") / "navigation_time.pl"))


def fail(command: str, message: str, status: int = USAGE_ERROR) -> typer.Exit:
    """Prints `roll COMMAND: message` on stderr; returns the Exit to raise."""
    print(f"roll {command}: {message}", file=sys.stderr)
    return typer.Exit(status)


@contextmanager
def user_mistakes(command: str) -> Iterator[None]:
    """Turns the errors a user's input causes into one message and exit status 2, never a traceback."""
    # imported here: `roll CMD --help` need not wait for roll's engine
    from roll_exec.mcap_log import NotAnMcapLog
    from roll_exec.prolog import PrologUnavailable
    from roll_exec.specs import SpecError
    from roll_learn.errors import RollError

    try:
        yield
    except SpecError as error:
        raise fail(command, f"the spec was refused:\n{error}") from None
    except (RollError, NotAnMcapLog, PrologUnavailable) as error:
        raise fail(command, str(error)) from None
    except OSError as error:  # a folder that cannot be written, a file that cannot be read
        raise fail(command, f"{error.filename or ''}: {error.strerror or error}".lstrip(": ")) from None


def warnings_to_stderr(command: str) -> None:
    """Log warnings (a damaged log, an episode left out) as `roll COMMAND: warning: ...` lines."""
    # a no-op where logging is configured already (roll's commands called from a program of one's own)
    logging.basicConfig(level=logging.WARNING, format=f"roll {command}: warning: %(message)s")
    logging.getLogger("pybullet").setLevel(logging.ERROR)


def require_files(command: str, paths: Sequence[Path], what: str) -> None:
    """Each path is an existing file: a folder given for one is said to be a folder, with the file
    in it that was likely meant (a run folder's events.mcap)."""
    bags = [path for path in paths if what == "log" and _is_bag(path)]  # a ROS 2 bag is a log too
    for path in paths:
        if _unreachable(path):
            raise fail(command, f"cannot read {what} {path}: {_unreachable(path)}")
        if path.is_dir() and path not in bags:
            raise fail(command, f"{path} is a folder, not a {what}{_meant_in(path, what)}")
    missing = [str(path) for path in paths if not path.is_file() and path not in bags]
    if missing:
        raise fail(command, f"no such {what}: {', '.join(missing)}")


def _unreachable(path: Path) -> str | None:
    """Why the system cannot even look `path` up (a name too long, a NUL byte), or None."""
    try:
        path.stat()
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as error:
        reason = getattr(error, "strerror", None) or error
        return f"{reason}; give a shorter path (a relative one, from a folder nearer the file)"
    return None


def _is_bag(path: Path) -> bool:
    from roll_ros2.bag import is_bag

    return is_bag(path)


def _meant_in(folder: Path, what: str) -> str:
    if what == "log" and (folder / "events.mcap").is_file():  # the log `roll run` writes
        return f": give {folder / 'events.mcap'}"
    if what == "spec file" and any(folder.glob("*.pl")):
        return f": give its spec files, e.g. {folder / '*.pl'}"
    return ""


def require_out_folder(command: str, out: Path) -> None:
    """--out is a folder or can be made one: no file stands where it, or a folder above it, would be."""
    existing = next((path for path in (out, *out.parents) if path.exists()), None)
    if existing is not None and not existing.is_dir():
        what = f"--out {out} is a file" if existing == out else f"--out {out} cannot be made: {existing} is a file"
        raise fail(command, f"{what}, not a folder: give a folder (it is made if missing)")


MCAP_MAGIC = b"\x89MCAP0\r\n"  # how every MCAP file begins (roll_exec.mcap_log reads it so too)

WHAT_A_SPEC_IS = "a spec is a Prolog file (.pl) of raw_experience/3, abstract_experience/4 and learning_problem/5 terms"


def require_spec_files(command: str, paths: Sequence[Path]) -> None:
    """Each spec file exists and is Prolog text: a log, a binary file or a text of another kind
    (Markdown, JSON) given as a spec is said to be one, rather than answered with Prolog's syntax
    errors over it."""
    from roll_exec.specs import spec_file_problem

    require_files(command, paths, "spec file")
    for path in paths:
        if path.suffix == ".py":
            raise fail(command, f"{path} is a Python file, not a spec file: {WHAT_A_SPEC_IS}")
        with open(path, "rb") as stream:
            start = stream.read(len(MCAP_MAGIC))
        if start.startswith(MCAP_MAGIC):
            raise fail(command, f"{path} is an MCAP log, not a spec file: {WHAT_A_SPEC_IS}; to run specs over the "
                                f"log, write roll observe {path} --spec SPEC.pl")
        problem = spec_file_problem(path)  # too large, or not UTF-8 text anywhere in it
        if problem is not None:
            where = f" (line {problem.line})" if problem.line > 1 else ""
            raise fail(command, f"{path} is not a spec file{where}: {problem.message.replace(':', ';', 1)}; "
                                f"{WHAT_A_SPEC_IS}")
    require_prolog_text(command, paths)


def require_prolog_text(command: str, paths: Sequence[Path]) -> None:
    """A file of which Prolog reads not one clause, every term a syntax error, is no spec with
    mistakes but no spec at all: Prolog's reader says so exactly, where a file's extension
    would only guess (a spec need not end in .pl)."""
    from roll_exec.prolog import PrologUnavailable
    from roll_exec.specs import no_clause_reads

    for path in paths:
        try:
            unread = no_clause_reads(path)
        except PrologUnavailable as error:
            raise fail(command, str(error)) from None
        if unread is not None:
            where = f"line {unread.line}: " if unread.line else ""  # 0: the file as a whole
            raise fail(command, f"{path} is not a spec file: Prolog reads not one clause of it ({where}"
                                f"{unread.message}); {WHAT_A_SPEC_IS}")


def wide_console() -> Console:
    """The terminal's width on a terminal; wide enough for a table's rows when piped to a file."""
    from rich.console import Console  # imported by the commands that print a table, not by every one

    return Console() if sys.stdout.isatty() else Console(width=240)


DATABASE_HELP = ("store every database_experience of the specs in this database instead of the file the spec "
                 "names: a postgresql:// URL (libpq's PGHOST, PGUSER, PGPASSWORD and ~/.pgpass work) or an SQLite path")


def database_option() -> typer.models.OptionInfo:
    """`--database URL` (or ROLL_DATABASE), the same on every command that stores or reads experiences."""
    return typer.Option(None, "--database", envvar="ROLL_DATABASE", show_envvar=True, help=DATABASE_HELP)


def use_database(database: str | None) -> None:
    """Sends every database_experience to `database` (passed on to worker processes in ROLL_DATABASE)."""
    if database:
        from roll_learn.postgres_store import set_database_override

        set_database_override(database)

