"""`roll check`: every problem of spec files, with file, line and what to write instead; for CI."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import typer

from .common import PROBLEMS_FOUND, fail, require_files


def spec_problems(specs: list[Path]) -> list[str]:
    """Each problem as `file:line: what is wrong; what to write`: first what loading refuses
    (each file on its own, so every refused file is reported), then, for the files that
    load, what `roll_learn.spec_checks` finds across them (learning systems, classes, options)."""
    from roll_exec.specs import SpecError, load_spec

    problems: list[str] = []
    loaded: list[Path] = []
    for spec in specs:
        try:
            load_spec(spec)
            loaded.append(spec)
        except SpecError as error:
            problems += [str(mistake) for mistake in error.mistakes]
    if loaded and importlib.util.find_spec("roll_learn.spec_checks") is not None:
        from roll_learn.spec_checks import check_specs
        problems += check_specs(loaded)
    return problems


def check_command(
    specs: list[Path] = typer.Argument(..., help="spec files (.pl)", show_default=False),
) -> None:
    """Checks spec files: prints every problem with its file, line and what to write instead.

    Exit status 0 when every file is clean, 1 when there are problems, 2 when a file is missing.
    """
    from roll_exec.prolog import PrologUnavailable

    require_files("check", specs, "spec file")
    try:
        problems = spec_problems(specs)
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
