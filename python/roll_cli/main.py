"""The `roll` command line; each subcommand lives in a module of its own that registers itself.

    roll --help
"""

from __future__ import annotations

import importlib
import inspect
import os
import sys

import typer

# Each module has `register(app: typer.Typer) -> None`, adding its commands.
COMMAND_MODULES = ("run", "check", "observe", "episodes", "query", "learn", "report", "experiences", "ros2")

app = typer.Typer(
    name="roll",
    help="RoLL, the Robot Learning Language: experiences and learning problems over robot plans.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _version(value: bool) -> None:
    if value:
        from importlib.metadata import PackageNotFoundError, version  # a tenth of a second: only when asked

        try:
            typer.echo(f"roll {version('roll')}")
        except PackageNotFoundError:
            typer.echo("roll (not installed)")
        raise typer.Exit()


@app.callback()
def _root(
    show_version: bool = typer.Option(False, "--version", callback=_version, is_eager=True, metavar="",
                                      help="Print roll's version and exit."),
) -> None:
    """RoLL, the Robot Learning Language: experiences and learning problems over robot plans."""


for _name in COMMAND_MODULES:
    importlib.import_module(f"roll_cli.{_name}").register(app)


def _reflowed(docstring: str) -> str:
    """A docstring's paragraphs, each on one line: the help renders every line break of a paragraph
    after the first as written, so a paragraph wrapped in the source would show broken in the middle."""
    return "\n\n".join(" ".join(paragraph.split()) for paragraph in inspect.cleandoc(docstring).split("\n\n"))


for _command in app.registered_commands:
    if _command.help is None and _command.callback is not None and _command.callback.__doc__:
        _command.help = _reflowed(_command.callback.__doc__)


def main() -> None:
    try:
        app()
    except BrokenPipeError:
        # the reader of a pipe stopped (`roll query ... | head`): what it read is what it wanted, so
        # no traceback; stdout goes to /dev/null so that flushing it at exit cannot fail again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        sys.exit(0)


if __name__ == "__main__":
    main()
