"""`roll episodes`: the episodes the specs find in recorded logs, as a table, CSV or JSON.

A raw experience's episodes come from Prolog's store (`roll_automata:episode/3`), with their
outcome, the reaction their experience handling chose and their data; an abstract
experience's rows are those its experience class would store, computed into a scratch folder
that is removed afterwards, so nothing is written beside the logs.
"""

from __future__ import annotations

import csv
import json
import sys
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager, redirect_stdout
from enum import Enum
from pathlib import Path
from typing import Any

import typer

from .common import (PROBLEMS_FOUND, default_spec, fail, require_files, require_spec_files, user_mistakes,
                     warnings_to_stderr, wide_console)

FIXED_COLUMNS = ("log", "run", "experience", "episode", "begin", "end", "outcome", "reaction")


class Format(str, Enum):
    table = "table"
    csv = "csv"
    json = "json"
    parquet = "parquet"


class Cells(str, Enum):
    flat = "flat"  # a compound as a column per argument (roll_exec.flat_values)
    json = "json"  # a compound as its JSON text in one cell, as the CSV experience class writes it


def experiences_to_show(defined: Sequence[str], requested: Sequence[str]) -> list[str]:
    """The requested experiences (raw or abstract), or every raw experience of the specs."""
    from roll_exec.prolog import bridge
    from roll_learn.errors import RollError
    from roll_learn.observe import is_raw_experience

    raw = [name for name in defined if is_raw_experience(name)]
    if not raw:
        raise RollError("the specs define no raw experience, so no episode can be found")
    derived = [name for experience in raw for name, _, _ in bridge("py_derived_experiences", experience)]
    known = list(dict.fromkeys(raw + derived))
    unknown = [name for name in requested if name not in known]
    if unknown:
        raise RollError(f"no experience {', '.join(unknown)} in the specs; show one of: {', '.join(known)}")
    return list(requested) or raw


def raw_root(name: str) -> str:
    """The raw experience an experience derives from (itself if it is raw)."""
    from roll_exec.prolog import bridge

    return bridge("py_experience_chain", name)[0][0]


def episodes_of_log(log: Path, experiences: Sequence[str]) -> tuple[list[dict[str, Any]], bool, list[tuple], int]:
    """One dict per episode (raw) or row (abstract) of each experience in the log, whether the log
    is damaged (then they are those of its intact records), the (experience, task, reason) of the
    first episodes an abstraction failed on, and how many it failed on."""
    from roll_learn.acquisition import ExperienceStore, observe_log
    from roll_learn.observe import is_raw_experience, reader_warnings, recorded_run_id
    from roll_learn.postgres_store import overriding_database

    run = recorded_run_id(log)
    raw = list(dict.fromkeys(raw_root(name) for name in experiences))
    # the rows are computed into a scratch folder, never into the database of ROLL_DATABASE
    with tempfile.TemporaryDirectory(prefix="roll-episodes-") as scratch, overriding_database(f"{scratch}/rows.sqlite"):
        store = ExperienceStore(scratch)
        try:
            with reader_warnings(passed_on=True) as damage:
                observer = observe_log(log, raw, store, run=run, retention=None)  # every event kept, for episode/3
            rows = []
            for name in experiences:
                if is_raw_experience(name):
                    rows += [_raw_row(log, run, name, episode) for episode in _raw_episodes(run, name)]
                else:
                    rows += [_abstract_row(log, run, name, e) for e in store[name].retrieve()]
        finally:
            store.close()
    failures = [failure for counts in observer.counts.values() for failure in counts.failures]
    return rows, bool(damage), failures, sum(counts.failed for counts in observer.counts.values())


def _raw_episodes(run: str, experience: str) -> list[tuple]:
    from roll_exec.prolog import query_once

    found = query_once("findall(_P, ( roll_automata:episode(Run, Exp, _E), roll_events:py_value(_E, _P) ), L)",
                       {"Run": run, "Exp": experience})
    return sorted(found["L"], key=lambda episode: (episode[2], episode[1]))


def _raw_row(log: Path, run: str, experience: str, episode: tuple) -> dict[str, Any]:
    _, task, begin, end, outcome, reaction, data = episode
    row = {"log": str(log), "run": run, "experience": experience, "episode": task, "begin": begin, "end": end,
           "outcome": outcome, "reaction": reaction}
    subs: dict[str, int] = {}
    for item in data:
        if item[0] == "data":
            _, phase, name, value = item
            row[f"{phase}_{name}"] = value
        else:  # sub(Name, Id, TBegin, TEnd, Outcome, SubData)
            subs[item[1]] = subs.get(item[1], 0) + 1
    row.update((f"sub_episodes_{name}", count) for name, count in subs.items())
    return row


def _abstract_row(log: Path, run: str, experience: str, e: Any) -> dict[str, Any]:
    return {"log": str(log), "run": run, "experience": experience, "episode": e.key[1], "begin": e.begin_time,
            "end": e.end_time, **{f"begin_{k}": v for k, v in e.begin.items()},
            **{f"end_{k}": v for k, v in e.end.items()}}


SERIES_SHOWN = 2  # samples of a `during` series a table cell shows before saying how many more


def _text(value: Any) -> str:
    """A value written as Prolog would, for a table cell: a sample `T-Value` as that, a long series
    as its first samples, how many more and its last one (the whole series is in CSV and JSON)."""
    if _is_sample(value):
        return f"{_text(value['args'][0])}-{_text(value['args'][1])}"
    if isinstance(value, dict) and "functor" in value:
        return f"{value['functor']}({', '.join(_text(arg) for arg in value['args'])})"
    if isinstance(value, dict):
        return ", ".join(f"{k}: {v}" for k, v in value.items())
    if isinstance(value, list) and len(value) > SERIES_SHOWN + 2 and all(map(_is_sample, value)):
        first = ", ".join(_text(item) for item in value[:SERIES_SHOWN])
        return f"[{first}, ... {len(value) - SERIES_SHOWN - 1} more, {_text(value[-1])}]"
    if isinstance(value, list):
        return f"[{', '.join(_text(item) for item in value)}]"
    if isinstance(value, float):
        return f"{value:.6g}"
    return "" if value is None else str(value)


def _is_sample(value: Any) -> bool:
    """A `T-Value` sample of a series (a list of anything else, a pose's joints, is shown whole)."""
    return isinstance(value, dict) and value.get("functor") == "-" and len(value.get("args", ())) == 2


def columns_of(rows: Sequence[dict[str, Any]]) -> list[str]:
    seen = dict.fromkeys(column for column in FIXED_COLUMNS if any(column in row for row in rows))
    for row in rows:
        seen.update(dict.fromkeys(row))
    return list(seen)


def print_table(rows: Sequence[dict[str, Any]]) -> None:
    from rich.table import Table

    from roll_exec.values import to_json

    console = wide_console()
    for experience in dict.fromkeys(row["experience"] for row in rows):
        these = [row for row in rows if row["experience"] == experience]
        # one log (and so one run): named in the title rather than on every row
        single = {column: these[0][column] for column in ("log", "run")
                  if len({row[column] for row in these}) == 1}
        columns = [c for c in columns_of(these) if c != "experience" and c not in single]
        where = f" in {single['log']} (run {single['run']})" if len(single) == 2 else ""
        table = Table(title=f"{experience}{where}: {len(these)} episodes", title_justify="left")
        for column in columns:
            table.add_column(column, overflow="fold")
        for row in these:
            table.add_row(*(_text(to_json(row.get(column))) for column in columns))
        console.print(table)


def table_of(rows: Sequence[dict[str, Any]], cells: Cells) -> tuple[list[str], list[dict[str, Any]]]:
    """The columns and rows of a CSV or Parquet file: compounds flat or as JSON, floats without noise."""
    from roll_exec.flat_values import flat_table, without_noise

    columns = columns_of(rows)
    rows = [without_noise(row) for row in rows]
    if cells is Cells.json:
        return columns, rows
    flat_columns, flat_rows, _ = flat_table(rows, columns)
    return flat_columns, flat_rows


def print_csv(rows: Sequence[dict[str, Any]], cells: Cells = Cells.flat) -> None:
    from roll_exec.values import to_text

    columns, rows = table_of(rows, cells)
    writer = csv.writer(sys.stdout, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow(to_text(row.get(column)) for column in columns)


def write_parquet(rows: Sequence[dict[str, Any]], cells: Cells, out: Path | None) -> None:
    """A Parquet file of the rows, typed columns as roll_learn.parquet_experience writes them."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from roll_learn.parquet_experience import arrow_column

    columns, rows = table_of(rows, cells)
    table = pa.table({column: arrow_column([row.get(column) for row in rows])[1] for column in columns})
    pq.write_table(table, out if out is not None else sys.stdout.buffer)


def episodes_command(
    logs: list[Path] = typer.Argument(..., help="MCAP logs written by roll", show_default=False, metavar="LOG"),
    spec: list[Path] = typer.Option([default_spec()], "--spec", help="a spec file (.pl); repeatable"),
    experience: list[str] = typer.Option([], "--experience", help="an experience, raw or abstract; repeatable "
                                                                  "(default: every raw experience of the specs)"),
    output: Format = typer.Option(Format.table, "--format", help="table, csv, json or parquet, on stdout or --out"),
    cells: Cells = typer.Option(Cells.flat, "--cells", help="csv and parquet: flat (a column per argument of a "
                                                            "pose or other compound) or json (one JSON cell)"),
    out: Path = typer.Option(None, "--out", help="write to this file instead of stdout", show_default=False),
) -> None:
    """Shows the episodes that the specs' experiences find in recorded logs."""
    from roll_learn.observe import load_specs

    warnings_to_stderr("episodes")
    if output is Format.parquet and out is None and sys.stdout.isatty():
        raise fail("episodes", "Parquet is binary: give --out FILE.parquet, or send stdout to a file")
    if out is not None and not out.parent.is_dir():
        raise fail("episodes", f"--out {out}: no such folder {out.parent}")
    require_spec_files("episodes", spec)
    require_files("episodes", logs, "log")
    with user_mistakes("episodes"):
        chosen = experiences_to_show(load_specs(spec), experience)
        rows, damaged, failures, failed = [], [], [], 0
        for log in logs:
            found, damage, first_failures, failed_in_log = episodes_of_log(log, chosen)
            rows += found
            damaged += [str(log)] if damage else []
            failures += first_failures
            failed += failed_in_log
    with _output(out if output is not Format.parquet else None):
        _show(rows, output, cells, out, quiet=bool(failures))
    if failures and not rows:  # as roll observe says when it could store nothing
        experience_name, task, reason = failures[0]
        raise fail("episodes", f"no rows: every abstraction failed ({failed} episodes; the first, task {task} "
                               f"of {experience_name}: {reason})", PROBLEMS_FOUND)
    if damaged:
        raise fail("episodes", f"{', '.join(damaged)}: damaged; shown are the episodes of the intact records "
                               "(the warnings above say where the damage starts)", PROBLEMS_FOUND)


def _show(rows: list[dict[str, Any]], output: Format, cells: Cells, out: Path | None, quiet: bool) -> None:
    from roll_exec.flat_values import without_noise
    from roll_exec.values import to_json

    if output is Format.json:
        print(json.dumps([{key: without_noise(to_json(value)) for key, value in row.items()} for row in rows],
                         indent=1))
    elif output is Format.csv:
        print_csv(rows, cells)
    elif output is Format.parquet:
        write_parquet(rows, cells, out)
    elif rows:
        print_table(rows)
    elif not quiet:
        print("no episodes found", file=sys.stderr)


@contextmanager
def _output(out: Path | None) -> Iterator[None]:
    """stdout, or the --out file."""
    if out is None:
        yield
        return
    with out.open("w", encoding="utf-8", newline="") as file, redirect_stdout(file):
        yield


def register(app: typer.Typer) -> None:
    """Adds this module's commands to the `roll` app."""
    app.command("episodes")(episodes_command)
