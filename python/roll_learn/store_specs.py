"""The spec files a store's experiences were made with, as their provenance records them.

Every stored experience's provenance names the chain of experiences it was computed by, each
with its spec file and that file's sha256 (roll_learn.experience.Provenance); a model file's
record names its problem's spec the same way, and `roll run`'s summary.json lists the specs
of the run. `roll learn` without `--spec` learns with these, checked to be still there and
unchanged, so the specs need not be given again.

Only the files' own records are read (SQLite tables, CSV and Parquet files with a provenance
column, model records): no spec is loaded and no experience class opened.
"""

from __future__ import annotations

import csv
import hashlib
import json
import sqlite3
import sys
from collections.abc import Iterator
from pathlib import Path

from .errors import RollError

SUMMARY = "summary.json"
_PROVENANCE = "provenance"  # the column experience_classes writes it in
_DATABASE_SUFFIXES = (".sqlite", ".sqlite3", ".db")


class StoreSpecError(RollError):
    """The store records no spec, or a spec it records is gone or changed since."""


def store_spec_files(store: Path) -> list[Path]:
    """The spec files the store records, in the order of their experience chains (raw first).

    [] when it records none (no experience with a provenance, no model, no summary.json).
    Raises StoreSpecError naming the file when one is gone or its content changed since the
    store recorded its sha256."""
    recorded: dict[str, str | None] = {}
    for file, sha in _recorded_specs(store):
        if recorded.get(file) is None:
            recorded[file] = sha
    for file, sha in recorded.items():
        _check_unchanged(Path(file), sha)
    return [Path(file) for file in recorded]


def _check_unchanged(path: Path, sha: str | None) -> None:
    if not path.is_file():
        raise StoreSpecError(f"{path}, a spec the store's experiences were made with, is gone: give --spec with "
                             "where it is now (or the spec to learn with)")
    now = hashlib.sha256(path.read_bytes()).hexdigest()
    if sha is not None and now != sha:
        raise StoreSpecError(f"{path} has changed since the store's experiences were made with it (sha256 "
                             f"{sha[:12]}... then, {now[:12]}... now): give --spec {path} to learn with it as it "
                             "is now")


def _recorded_specs(store: Path) -> Iterator[tuple[str, str | None]]:
    """(spec file, sha256 or None) as the store's files record them, those of provenance first."""
    for path in sorted(store.iterdir()):
        if path.suffix in _DATABASE_SUFFIXES:
            yield from _chain_specs(_database_provenances(path))
        elif path.suffix == ".csv":
            yield from _chain_specs(_csv_provenances(path))
        elif path.suffix == ".parquet":
            yield from _chain_specs(_parquet_provenances(path))
    yield from _model_specs(store / "models")
    yield from _summary_specs(store / SUMMARY)


def _chain_specs(provenances: Iterator[str]) -> Iterator[tuple[str, str | None]]:
    for text in provenances:
        try:
            chain = json.loads(text)["experiences"]
            yield from ((str(file), str(sha)) for _, file, sha in chain)
        except (ValueError, TypeError, KeyError):  # a damaged cell names no spec
            continue


def _database_provenances(path: Path) -> Iterator[str]:
    """The provenance of the last row of each table that has one."""
    try:
        connection = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True)
    except sqlite3.Error:
        return
    try:
        tables = [name for (name,) in connection.execute("SELECT name FROM sqlite_master WHERE type = 'table'")]
        for table in tables:
            quoted = '"' + table.replace('"', '""') + '"'
            columns = [row[1] for row in connection.execute(f"PRAGMA table_info({quoted})")]
            if _PROVENANCE in columns:
                row = connection.execute(f"SELECT {_PROVENANCE} FROM {quoted} WHERE {_PROVENANCE} IS NOT NULL "
                                         "ORDER BY rowid DESC LIMIT 1").fetchone()
                if row and isinstance(row[0], str):
                    yield row[0]
    except sqlite3.Error:  # not a database of roll's: it records nothing
        return
    finally:
        connection.close()


def _csv_provenances(path: Path) -> Iterator[str]:
    csv.field_size_limit(sys.maxsize)
    try:
        with path.open(newline="", encoding="utf-8") as file:
            last = None
            for row in csv.DictReader(file):
                last = row.get(_PROVENANCE) or last
    except (OSError, UnicodeDecodeError, csv.Error):
        return
    if last:
        yield last


def _parquet_provenances(path: Path) -> Iterator[str]:
    try:
        import pyarrow.parquet as parquet

        column = parquet.read_table(path, columns=[_PROVENANCE]).column(_PROVENANCE).to_pylist()
    except Exception:  # noqa: BLE001 - pyarrow reports a foreign or damaged file by many types
        return
    last = next((cell for cell in reversed(column) if cell), None)
    if last:
        yield last


def _model_specs(models: Path) -> Iterator[tuple[str, str | None]]:
    """The problems' specs of the models in use, whose records name them."""
    if not models.is_dir():
        return
    from .errors import ModelFileError
    from .model_files import read_model_file

    for path in sorted(models.glob("*.skops")):
        try:
            _, record = read_model_file(path)
        except ModelFileError:  # a decision rule's file, or a damaged one: it names no spec here
            continue
        yield from ((file, sha) for _, file, sha in record.experience_specs)
        yield record.spec_file, record.spec_sha256


def _summary_specs(path: Path) -> Iterator[tuple[str, str | None]]:
    try:
        specs = json.loads(path.read_text(encoding="utf-8")).get("specs", [])
    except (OSError, ValueError, AttributeError):
        return
    yield from ((str(file), None) for file in specs if isinstance(file, str))
