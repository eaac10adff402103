"""`roll observe`: experience specs run over recorded MCAP logs (`roll-observe` is the same code)."""

from __future__ import annotations

from pathlib import Path

import typer

from .common import (database_option, default_spec, fail, require_files, require_out_folder, require_spec_files,
                     use_database, user_mistakes, warnings_to_stderr)


def observe_command(
    logs: list[str] = typer.Argument(..., help="MCAP logs written by roll: paths, globs, folders of run folders, "
                                               "@list.txt, or fsspec URLs", show_default=False, metavar="LOG"),
    spec: list[Path] = typer.Option([default_spec()], "--spec", help="a spec file (.pl); repeatable"),
    experience: list[str] = typer.Option([], "--experience",
                                         help="a raw experience to observe; repeatable (default: all the specs')"),
    out: Path = typer.Option(Path("experiences"), "--out", help="folder for the experience classes"),
    run_id: str = typer.Option(None, "--run-id", help="store one log's experiences under this run id "
                                                      "(default: the id the log records)"),
    replace: bool = typer.Option(False, "--replace", metavar="",
                                 help="let a log replace the rows of a run the folder holds from another log"),
    database: str = database_option(),
    workers: int = typer.Option(None, "--workers", min=1, help="Dask worker processes of a local cluster, one log a "
                                                               "task (default: all cores for several logs; one log "
                                                               "is observed in this process)"),
    scheduler: str = typer.Option(None, "--scheduler", help="the address of a running Dask scheduler to use"),
    summary: Path = typer.Option(None, "--summary", help="write each log's outcome and rows as JSON to this file"),
) -> None:
    """Finds the experiences of the specs in recorded logs and stores them under --out (or --database).

    Each log is stored as the run whose id it records; a second log of a run id the folder already holds is
    refused. Names the specs use that the log never shows are warnings. Several logs are spread over Dask
    workers, one log a task.
    """
    warnings_to_stderr("observe")
    require_spec_files("observe", spec)
    require_out_folder("observe", out)
    with user_mistakes("observe"):
        from roll_fleet.observe import expand_logs, is_url

        found = expand_logs(logs)
    use_database(database)
    if len(found) == 1 and workers is None and scheduler is None and summary is None and not is_url(found[0]):
        _observe_here(Path(found[0]), spec, experience, out, run_id, replace)
        return
    if run_id is not None:
        raise fail("observe", "--run-id names the run of one log; observe the logs one at a time to give each its id")
    require_files("observe", [Path(log) for log in found if not is_url(log)], "log")
    if len(found) == 1 and workers is None and scheduler is None:  # a cluster for one log would only cost
        workers = 1
    _observe_many(found, spec, experience, out, replace, database, workers, scheduler, summary)


def _observe_here(log: Path, spec: list[Path], experience: list[str], out: Path, run_id: str | None,
                  replace: bool) -> None:
    """One log, in this process, as roll observe always did."""
    from roll_learn.observe import observe, report

    require_files("observe", [log], "log")
    with user_mistakes("observe"):
        observation = observe([log], spec, experience, out, run_id, replace)
    status = report(observation, out, "roll observe")
    if status:
        raise typer.Exit(status)


def _observe_many(logs: list[str], spec: list[Path], experience: list[str], out: Path, replace: bool,
                  database: str | None, workers: int | None, scheduler: str | None, summary: Path | None) -> None:
    import sys

    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    from roll_fleet.observe import observe_fleet, report

    columns = (TextColumn("observing logs"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn())
    finished: list[str] = []

    def advance(result, done: int, total: int) -> None:
        finished.append(result.log)
        bar.update(task, completed=done)

    try:
        with Progress(*columns, transient=True, disable=not sys.stderr.isatty()) as bar, user_mistakes("observe"):
            task = bar.add_task("logs", total=len(logs))
            observation = observe_fleet(
                logs, spec, experience, out, workers=workers, scheduler=scheduler, database=database,
                replace=replace, progress=advance,
                on_dashboard=lambda link: print(f"roll observe: the Dask dashboard: {link}", file=sys.stderr))
    except KeyboardInterrupt:
        # a log's rows are stored together when it is done: the logs in flight stored nothing
        raise fail("observe", f"interrupted: {len(finished)} of {len(logs)} logs were observed and stored; the "
                              "others stored nothing (observe them again: stored logs change nothing)", 130) from None
    status = report(observation, "roll observe", summary)
    if status:
        raise typer.Exit(status)


def register(app: typer.Typer) -> None:
    """Adds this module's commands to the `roll` app."""
    app.command("observe")(observe_command)
