"""`roll observe`: experience specs run over recorded MCAP logs (`roll-observe` is the same code)."""

from __future__ import annotations

from pathlib import Path

import typer

from .common import (default_spec, require_files, require_out_folder, require_spec_files, user_mistakes,
                     warnings_to_stderr)


def observe_command(
    logs: list[Path] = typer.Argument(..., help="MCAP logs written by roll", show_default=False, metavar="LOG"),
    spec: list[Path] = typer.Option([default_spec()], "--spec", help="a spec file (.pl); repeatable"),
    experience: list[str] = typer.Option([], "--experience",
                                         help="a raw experience to observe; repeatable (default: all the specs')"),
    out: Path = typer.Option(Path("experiences"), "--out", help="folder for the experience classes"),
    run_id: str = typer.Option(None, "--run-id", help="store one log's experiences under this run id "
                                                      "(default: the id the log records)"),
    replace: bool = typer.Option(False, "--replace", metavar="",
                                 help="let a log replace the rows of a run the folder holds from another log"),
) -> None:
    """Finds the experiences of the specs in recorded logs and stores them under --out.

    Each log is stored as the run whose id it records; a second log of a run id the folder already holds is
    refused. Names the specs use that the log never shows are warnings.
    """
    from roll_learn.observe import observe, report

    warnings_to_stderr("observe")
    require_spec_files("observe", spec)
    require_files("observe", logs, "log")
    require_out_folder("observe", out)
    with user_mistakes("observe"):
        observation = observe(logs, spec, experience, out, run_id, replace)
    status = report(observation, out, "roll observe")
    if status:
        raise typer.Exit(status)


def register(app: typer.Typer) -> None:
    """Adds this module's commands to the `roll` app."""
    app.command("observe")(observe_command)
