"""`roll report`: pictures of a run folder, as PNG (roll_learn.report).

    roll report runs/table-setting-seed7-20260101T120000 --out pictures
"""

from __future__ import annotations

from pathlib import Path

import typer

from .common import (PROBLEMS_FOUND, default_spec, fail, require_out_folder, require_spec_files, user_mistakes,
                     warnings_to_stderr)


def report_command(
    run_folder: Path = typer.Argument(..., help="a run's folder, as `roll run` or `make demo` writes it",
                                   metavar="RUN_FOLDER"),
    out: Path = typer.Option(None, "--out", help="folder for the pictures (default: RUN_FOLDER/report)"),
    spec: list[Path] = typer.Option([], "--spec", help="a spec to observe the log with when it has no "
                                                       "/roll/episodes channel; repeatable (default: the run's, "
                                                       "else the bundled navigation_time.pl)"),
    experience: list[str] = typer.Option([], "--experience", help="a raw experience to observe then; repeatable"),
    pose_fluent: str = typer.Option("robot_pose", "--pose-fluent", help="the fluent whose pose(x, y, theta) "
                                                                        "values are the paths"),
    path_routine: str = typer.Option("go2pose", "--path-routine", help="each run of this routine is one path"),
    kitchen: bool = typer.Option(True, "--kitchen/--no-kitchen", metavar="",
                                 help="draw the simulated kitchen's furniture"),
) -> None:
    """Draws the paths the robot drove, the episodes of each experience on a timeline, each model's
    predictions against the measured values, and the learning curves; skips, saying why, each
    picture whose inputs the folder lacks."""
    warnings_to_stderr("report")
    if not run_folder.is_dir():
        raise fail("report", f"no such run folder: {run_folder} (give the folder `roll run` or `make demo` wrote)")
    require_spec_files("report", spec)
    require_out_folder("report", out or run_folder / "report")
    from roll_learn.report import check_experiences, write_report  # matplotlib and the learners load only to draw

    with user_mistakes("report"):
        spec, experience = specs_to_observe(run_folder, spec, experience)
        check_experiences(spec, experience)  # a misspelt one is refused even when the log has its episodes
        report = write_report(run_folder, out, specs=spec, experiences=experience, pose_fluent=pose_fluent,
                              path_routine=path_routine, kitchen=kitchen)
    for drawn in report.drawn:
        print(f"{drawn.name}: {drawn.path} ({_shown(drawn.shows)})")
    for skipped in report.skipped:
        print(f"{skipped.name}: not drawn: {skipped.reason}")
    damaged = [skipped for skipped in report.skipped if skipped.damaged]
    if damaged:  # the other pictures are drawn; a damaged model file is a problem found all the same
        raise fail("report", f"{len(damaged)} model file{'s are' if len(damaged) > 1 else ' is'} damaged and "
                             f"not drawn: {damaged[0].reason}", PROBLEMS_FOUND)
    if not report.drawn:
        raise typer.Exit(PROBLEMS_FOUND)


def specs_to_observe(run_folder: Path, spec: list[Path], experience: list[str]) -> tuple[list[Path], list[str]]:
    """The specs and experiences to observe a log without /roll/episodes with: those given, else the
    run's own (roll_learn.report.what_to_observe), else the bundled spec, as every command taking
    --spec falls back to it."""
    from roll_learn.report import what_to_observe

    specs, experiences = what_to_observe(run_folder, spec, experience)
    return (specs, experiences) if specs else ([default_spec()], experience)


def _shown(shows: dict) -> str:
    """What a picture shows, in a few words: its top-level counts."""
    parts = []
    for key, value in shows.items():
        if isinstance(value, dict):
            value = ", ".join(f"{name} {_count(item)}" for name, item in value.items())
        parts.append(f"{key}: {value}")
    return "; ".join(parts)


def _count(item: object) -> str:
    if isinstance(item, dict):
        return "(" + ", ".join(f"{key} {_count(value)}" for key, value in item.items()) + ")"
    return f"{item:.3g}" if isinstance(item, float) else str(item)


def register(app: typer.Typer) -> None:
    """Adds this module's commands to the `roll` app."""
    app.command("report")(report_command)
