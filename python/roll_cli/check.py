"""`roll check`: every problem of spec files, with file, line and what to write instead; for CI."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from .common import PROBLEMS_FOUND, fail, require_spec_files


def check_command(
    specs: list[Path] = typer.Argument(..., help="spec files (.pl)", show_default=False, metavar="SPEC"),
) -> None:
    """Checks spec files: prints every problem with its file, line and what to write instead.

    The files are loaded in the order given (a file may use what an earlier one defines); then what Python
    knows is checked too: learning systems, problem classes, experience classes and their options.

    Exit status 0 when every file is clean, 1 when there are problems, 2 when a file is missing or no spec.
    """
    from roll_exec.prolog import PrologUnavailable
    from roll_learn.spec_checks import check_specs

    require_spec_files("check", specs)
    try:
        problems = check_specs(specs)
    except PrologUnavailable as error:
        raise fail("check", str(error)) from None
    for problem in problems:
        print(problem)
    if problems:
        print(f"roll check: {len(problems)} problem{'s' if len(problems) != 1 else ''} in "
              f"{len(specs)} file{'s' if len(specs) != 1 else ''}", file=sys.stderr)
        raise typer.Exit(PROBLEMS_FOUND)
    print(f"{len(specs)} spec file{'s' if len(specs) != 1 else ''} checked: no problems")


def register(app: typer.Typer) -> None:
    """Adds this module's commands to the `roll` app."""
    app.command("check")(check_command)
