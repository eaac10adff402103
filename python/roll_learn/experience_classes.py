"""Experience classes: one interface to store and retrieve experiences (RoLL paper, 4.2).

A spec names a class by a word, `experience_class(database_experience, [database(F)])`, which
`open_experience_class` looks up in the plain dict `EXPERIENCE_CLASSES`. To add a class, map a
new word to a factory `(options: dict, name: str, base_dir: Path) -> ExperienceClass`:

    EXPERIENCE_CLASSES["hdf5_experience"] = lambda options, name, base_dir: Hdf5Experience(...)

The words known here: memory_experience, database_experience (SQLite, or the PostgreSQL or SQLite
database of `--database`/ROLL_DATABASE: roll_learn.postgres_store), weka_experience (ARFF),
csv_experience, mcap_experience and parquet_experience (roll_learn.parquet_experience).

Every class keys experiences by episode (`Experience.key`): storing an episode again replaces
its data and keeps its place in the store order. Values pass through one codec,
roll_exec.values (JSON, and cells for SQLite and CSV), so a series, a compound or a list reads
back equal from every class. Files stay inside the store's folder (`contained_file_problem`),
and a file or table of another kind is refused, never replaced.
"""

from __future__ import annotations

import abc
import csv
import json
import logging
import math
import numbers
import os
import sqlite3
import sys
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from contextlib import closing, contextmanager
from pathlib import Path
from typing import Any, Self

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import Writer as McapWriter

from roll_exec.values import NotDecodable, from_cell, from_json, to_cell, to_json, to_text
from roll_learn.errors import ConfigError
from roll_learn.experience import Experience, Provenance, Value
from roll_learn.locks import locked

logger = logging.getLogger(__name__)


class ExperienceClass(abc.ABC):
    """Stores experiences and gives them back in store order; a context manager that closes."""

    @abc.abstractmethod
    def store(self, experiences: Iterable[Experience]) -> None:
        """Store `experiences`; an episode already stored is replaced, not duplicated."""

    @abc.abstractmethod
    def retrieve(self) -> list[Experience]:
        """All stored experiences, in the order their episodes were first stored."""

    def __len__(self) -> int:
        return len(self.retrieve())

    def close(self) -> None:
        """Release the storage; the default has nothing to release."""
        return None

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


def _checked(experiences: Iterable[Experience]) -> Iterator[Experience]:
    for experience in experiences:
        if not isinstance(experience, Experience):
            raise TypeError(f"expected an Experience, got {experience!r}")
        yield experience


class MemoryExperience(ExperienceClass):
    """Experiences in a dict of this process; gone when it ends."""

    def __init__(self) -> None:
        self._by_key: dict[tuple[str, int], Experience] = {}

    def store(self, experiences: Iterable[Experience]) -> None:
        for experience in _checked(experiences):
            self._by_key[experience.key] = experience

    def retrieve(self) -> list[Experience]:
        return list(self._by_key.values())

    def __len__(self) -> int:
        return len(self._by_key)


# ---------------------------------------------------------------------------------------------
# Tables: the columns SQLite and CSV share
#
# `run` and `task` key an episode, `episode_begin` and `episode_end` are its times, and each
# variable has a column `begin_VAR` or `end_VAR`: names SQL users write without quotes, which
# no variable's column can take (every one starts with begin_ or end_, no other column does).

_KEY_COLUMNS = ("run", "task")
_TIME_COLUMNS = ("episode_begin", "episode_end")
_PROVENANCE = "provenance"
_PHASE_PREFIXES = ("begin_", "end_")


def _quoted(identifier: str) -> str:
    return '"' + identifier.replace('"', '""') + '"'


def _variable_columns(experience: Experience) -> list[str]:
    columns = [f"begin_{var}" for var in experience.begin] + [f"end_{var}" for var in experience.end]
    return [*columns, _PROVENANCE] if experience.provenance else columns


class _Layout:
    """Where an experience's values go in a row of `columns`, which start with the key and
    time columns (as every table and CSV file roll writes does)."""

    def __init__(self, columns: Sequence[str]) -> None:
        self.columns = list(columns)
        # per variable its column's place, found once for the many rows of a table
        self._begin = {c.removeprefix("begin_"): i for i, c in enumerate(self.columns) if c.startswith("begin_")}
        self._end = {c.removeprefix("end_"): i for i, c in enumerate(self.columns) if c.startswith("end_")}
        self._provenance = self.columns.index(_PROVENANCE) if _PROVENANCE in self.columns else None

    def holds(self, experience: Experience) -> bool:
        """Whether every value of `experience` has its column."""
        return (experience.begin.keys() <= self._begin.keys() and experience.end.keys() <= self._end.keys()
                and (self._provenance is not None or not experience.provenance))

    def row(self, experience: Experience, cell: Callable[[Any], Any]) -> list[Any]:
        """The experience's values for the columns, each written by `cell` (to_cell or to_text),
        None where it has no value; the experience must be one the layout `holds`."""
        run, task = experience.key
        row: list[Any] = [run, task, experience.begin_time, experience.end_time]
        row += [None] * (len(self.columns) - 4)
        for var, value in experience.begin.items():
            row[self._begin[var]] = cell(value)
        for var, value in experience.end.items():
            row[self._end[var]] = cell(value)
        if experience.provenance:
            row[self._provenance] = experience.provenance.to_json()
        return row


def _experience_of_row(columns: Sequence[str], row: Sequence[Any]) -> Experience:
    """The experience of a table row; raises NotDecodable for a cell no value was written as."""
    values = dict(zip(columns, row, strict=True))

    def part(prefix: str) -> dict[str, Value]:
        decoded = {column.removeprefix(prefix): from_cell(cell) for column, cell in values.items()
                   if column.startswith(prefix) and cell is not None}
        return {var: value for var, value in decoded.items() if value is not None}

    provenance = values.get(_PROVENANCE)
    # a task id is a number, or for an environment episode the text of its interval
    return Experience(key=(values["run"], from_cell(values["task"])), begin_time=float(values["episode_begin"]),
                      end_time=float(values["episode_end"]), begin=part("begin_"), end=part("end_"),
                      provenance=Provenance.from_json(provenance) if provenance else None)


def _table_problem(columns: Sequence[str]) -> str | None:
    """Why a table (or CSV file) with these columns is none roll wrote, or None when it is."""
    if list(columns[:4]) == [*_KEY_COLUMNS, *_TIME_COLUMNS] and all(
            column == _PROVENANCE or column.startswith(_PHASE_PREFIXES) for column in columns[4:]):
        return None
    if list(columns[:4]) == ["run", "task", "begin_time", "end_time"]:
        return ("its columns are those of an earlier roll (begin_time, end_time, begin.VAR, end.VAR); "
                "migrate it with: python -m roll_learn.experience_classes migrate FILE")
    return f"it holds other data (columns {', '.join(columns[:6])}); name another file or table"


def _clashing_columns(columns: Iterable[str]) -> str | None:
    """Two columns SQLite takes for one (it ignores the case of names), said as a mistake."""
    seen: dict[str, str] = {}
    for column in columns:
        other = seen.setdefault(column.lower(), column)
        if other != column:
            return f"columns {other} and {column} differ only in case, which SQLite ignores; rename a variable"
    return None


def _writable_target_problem(path: Path) -> str | None:
    """Why `path` cannot be a file we create and rewrite, or None when it can."""
    if path.is_dir():
        return "it is a directory"
    if path.exists() and not path.is_file():
        return "it is not a regular file"
    if not path.parent.is_dir():
        return f"directory {path.parent} does not exist"
    if not os.access(path.parent, os.W_OK):
        return f"directory {path.parent} is not writable"
    if path.exists() and not os.access(path, os.R_OK | os.W_OK):
        return "the file is not readable and writable"
    return None


def _connect(path: Path) -> sqlite3.Connection:
    problem = _writable_target_problem(path)
    if problem:
        raise ConfigError(f"cannot open experience database {path}: {problem}")
    # SQLite itself tells a file of another kind: opening and closing the file here would drop
    # the POSIX locks of every connection of this process to it (closing any descriptor of a
    # file does), and another process's close would then take the file for unused and remove
    # its WAL under this one's feet (sqlite.org/howtocorrupt.html, 2.2)
    connection = sqlite3.connect(path, isolation_level=None)
    try:
        mode = connection.execute("PRAGMA journal_mode=WAL").fetchone()[0]
    except sqlite3.DatabaseError as error:
        connection.close()
        other_kind = "not a database" in str(error)  # SQLite takes an empty file, nothing else of another kind
        problem = "it is a file of another kind, not an SQLite database; name another file" if other_kind else error
        raise ConfigError(f"cannot open experience database {path}: {problem}") from None
    except sqlite3.Error as error:
        connection.close()
        raise ConfigError(f"cannot open experience database {path}: {error}") from None
    if mode != "wal":
        logger.warning("experience database %s: journal mode %s, not wal", path, mode)
    else:  # a commit then survives a killed process without syncing the file (DatabaseExperience)
        connection.execute("PRAGMA synchronous=NORMAL")
    return connection


@contextmanager
def _transaction(connection: sqlite3.Connection) -> Iterator[None]:
    connection.execute("BEGIN IMMEDIATE")
    try:
        yield
    except BaseException:
        connection.execute("ROLLBACK")
        raise
    connection.execute("COMMIT")


class DatabaseExperience(ExperienceClass):
    """Experiences in table `name` of the SQLite file `path`, one row an episode.

    Columns: `run` and `task` (the primary key), `episode_begin`, `episode_end`, and one untyped
    column a variable, named `begin_VAR` or `end_VAR`, so `SELECT begin_dist, end_navigation_time
    FROM navigation_time_abstract_exp` needs no quotes. Numbers and strings are stored as they
    are, other values (series, compounds, lists, booleans) as the JSON text of
    roll_exec.values.to_cell; NULL means the episode lacks the variable. The table is created
    by the first store; variables first seen later add columns. A file of another kind, a table
    of other columns, or a table of an earlier roll's columns is refused, never changed.

    Each store is one committed transaction, in WAL mode with `PRAGMA synchronous=NORMAL`:
    SQLite then writes each commit to the WAL file without syncing it, and syncs at
    checkpoints. A committed store survives the writer being killed, since what it wrote is in
    the operating system's hands (SQLite: transactions are durable across application crashes
    whatever the synchronous setting), and the file is never corrupted; only a power cut or an
    operating system crash may lose the last commits (sqlite.org/pragma.html#pragma_synchronous,
    sqlite.org/wal.html). FULL, SQLite's default, would sync the file at every commit: an
    observer stores every few episodes, and each sync costs processor time and, on a busy
    disk, milliseconds of waiting. When the file cannot be in WAL mode, SQLite's default stays.
    """

    def __init__(self, path: str | os.PathLike[str], name: str) -> None:
        self.path = Path(path)
        self.name = name
        self._table = _quoted(name)
        self._connection = _connect(self.path)
        # the schema version of the last store, the layout of the table's columns then, its upsert
        self._known: tuple[int, _Layout, str] | None = None
        existing = self._table_columns()
        problem = existing and _table_problem(existing)
        if problem:
            self._connection.close()
            raise ConfigError(f"cannot use table {name} of experience database {self.path}: "
                              f"{problem.replace('FILE', str(self.path))}")

    def store(self, experiences: Iterable[Experience]) -> None:
        batch = list(_checked(experiences))
        if not batch:
            return
        try:
            with _transaction(self._connection):
                version, layout, upsert = self._layout_for(batch)
                self._connection.executemany(upsert, [layout.row(experience, to_cell) for experience in batch])
        except sqlite3.OperationalError as error:  # too many columns, a full disk: the batch is not stored
            raise ConfigError(f"cannot store in table {self.name} of experience database {self.path}: "
                              f"{error}") from None
        self._known = version, layout, upsert  # committed: the table has these columns
        logger.debug("stored %d experiences in %s table %s", len(batch), self.path, self.name)

    def retrieve(self) -> list[Experience]:
        if not self._table_columns():
            return []
        cursor = self._connection.execute(f"SELECT * FROM {self._table} ORDER BY rowid")
        columns = [description[0] for description in cursor.description]
        try:
            return [_experience_of_row(columns, row) for row in cursor]
        except NotDecodable as error:
            raise ConfigError(f"experience database {self.path}, table {self.name}: {error}") from None

    def __len__(self) -> int:
        if not self._table_columns():
            return 0
        return int(self._connection.execute(f"SELECT count(*) FROM {self._table}").fetchone()[0])

    def close(self) -> None:
        self._connection.close()

    def _table_columns(self) -> list[str]:
        rows = self._connection.execute("SELECT name FROM pragma_table_info(?)", (self.name,))
        return [row[0] for row in rows]

    def _layout_for(self, batch: Sequence[Experience]) -> tuple[int, _Layout, str]:
        """The layout of the last store when no process changed the table's columns since and it
        holds the batch; else that of the table's columns after adding the batch's new ones."""
        if self._known and self._known[0] == self._schema_version() and all(map(self._known[1].holds, batch)):
            return self._known
        columns = self._columns_for(batch)
        return self._schema_version(), _Layout(columns), self._upsert_sql(columns)

    def _schema_version(self) -> int:
        # SQLite counts the changes of the file's schema: one number read instead of the columns
        return int(self._connection.execute("PRAGMA schema_version").fetchone()[0])

    def _columns_for(self, batch: Sequence[Experience]) -> list[str]:
        """The table's columns after creating it or adding the batch's new variables."""
        wanted = list(dict.fromkeys(col for exp in batch for col in _variable_columns(exp)))
        existing = self._table_columns()
        clash = _clashing_columns([*(existing or [*_KEY_COLUMNS, *_TIME_COLUMNS]),
                                   *(c for c in wanted if c not in existing)])
        if clash:
            raise ConfigError(f"experience database {self.path}, table {self.name}: {clash}")
        if not existing:
            self._create_table(wanted)
            return [*_KEY_COLUMNS, *_TIME_COLUMNS, *wanted]
        for column in wanted:
            if column not in existing:
                self._connection.execute(f"ALTER TABLE {self._table} ADD COLUMN {_quoted(column)}")
                logger.info("experience table %s: new column %s", self.name, column)
                existing.append(column)
        return existing

    def _create_table(self, variable_columns: Sequence[str]) -> None:
        columns = ["run TEXT NOT NULL", "task INTEGER NOT NULL", "episode_begin REAL NOT NULL",
                   "episode_end REAL NOT NULL", *map(_quoted, variable_columns)]
        self._connection.execute(f"CREATE TABLE {self._table} ({', '.join(columns)}, "
                                 "PRIMARY KEY (run, task))")
        logger.info("created experience table %s in %s", self.name, self.path)

    def _upsert_sql(self, columns: Sequence[str]) -> str:
        names = ", ".join(map(_quoted, columns))
        marks = ", ".join("?" for _ in columns)
        updates = ", ".join(f"{_quoted(c)} = excluded.{_quoted(c)}"
                            for c in columns if c not in _KEY_COLUMNS)
        return (f"INSERT INTO {self._table} ({names}) VALUES ({marks}) "
                "ON CONFLICT (run, task) DO UPDATE SET " + updates)


def migrate_database(path: str | os.PathLike[str]) -> list[str]:
    """Renames, in place, the columns of every experience table an earlier roll wrote into
    `path` (begin_time, end_time, "begin.VAR", "end.VAR") to those of today; returns the
    tables migrated. Their values were numbers and strings; strings that would read as JSON
    now are rewritten as JSON strings, so every value reads back as it was."""
    migrated = []
    with closing(sqlite3.connect(path, isolation_level=None)) as connection:
        tables = [row[0] for row in connection.execute("SELECT name FROM sqlite_master WHERE type = 'table'")]
        with _transaction(connection):
            for table in tables:
                columns = [row[0] for row in connection.execute("SELECT name FROM pragma_table_info(?)", (table,))]
                if columns[:4] != ["run", "task", "begin_time", "end_time"]:
                    continue
                renames = {"begin_time": "episode_begin", "end_time": "episode_end"} | {
                    column: column.replace(".", "_", 1) for column in columns
                    if column.startswith(("begin.", "end."))}
                for old, new in renames.items():  # the times first: a variable may be called time
                    connection.execute(f"ALTER TABLE {_quoted(table)} RENAME COLUMN {_quoted(old)} TO {_quoted(new)}")
                _recode_strings(connection, table, [new for old, new in renames.items() if "." in old])
                migrated.append(table)
    return migrated


def _recode_strings(connection: sqlite3.Connection, table: str, columns: Sequence[str]) -> None:
    """Strings an earlier roll stored as they were, written as to_cell writes them now: "12"
    or "[x" would otherwise read back as a number or fail as JSON."""
    for column in columns:
        rows = connection.execute(f"SELECT rowid, {_quoted(column)} FROM {_quoted(table)} "
                                  f"WHERE typeof({_quoted(column)}) = 'text'").fetchall()
        connection.executemany(f"UPDATE {_quoted(table)} SET {_quoted(column)} = ? WHERE rowid = ?",
                               [(to_cell(text), rowid) for rowid, text in rows if to_cell(text) != text])


# ---------------------------------------------------------------------------------------------
# WEKA ARFF

AttributeType = str | Sequence[str]
_ARFF_SPECIAL = set(" \t,{}'\"%\\?")
_EPISODE_COMMENT = "% episode "
_END_COMMENT = "% end attributes:"
_ARFF_TEXT_TYPES = ("numeric", "string")  # a string attribute holds any value as to_text writes it


def _arff_quoted(text: str) -> str:
    if text and not _ARFF_SPECIAL.intersection(text):
        return text
    return "'" + text.replace("\\", "\\\\").replace("'", "\\'") + "'"


def _checked_attribute_types(attribute_types: Iterable[Any]) -> list[tuple[str, AttributeType]]:
    checked: list[tuple[str, AttributeType]] = []
    for entry in attribute_types:
        if not (isinstance(entry, Sequence) and len(entry) == 2 and isinstance(entry[0], str)):
            raise ConfigError(f"attribute_types: {entry!r} is not a pair (name, type)")
        name, kind = entry
        if kind not in _ARFF_TEXT_TYPES and not (isinstance(kind, Sequence) and not isinstance(kind, str)
                                                 and kind and all(isinstance(v, str) for v in kind)):
            raise ConfigError(f"attribute_types: attribute {name} has type {kind!r}; "
                              "use 'numeric', 'string' or a list of nominal values")
        if name in (known for known, _ in checked):
            raise ConfigError(f"attribute_types: attribute {name} appears twice")
        checked.append((name, kind if kind in _ARFF_TEXT_TYPES else tuple(kind)))
    if not checked:
        raise ConfigError("attribute_types: no attributes")
    return checked


class ArffExperience(ExperienceClass):
    """Experiences in a WEKA ARFF file: relation `name`, attributes in the order given.

    `attribute_types` is a list of `(name, 'numeric')`, `(name, ['a', 'b'])` (nominal) or
    `(name, 'string')`: any value, a series or a compound too, as the text of
    roll_exec.values.to_text (WEKA reads it as a string attribute). WEKA
    reads only the attributes; for `retrieve`, a header comment names the end attributes and a
    comment line `% episode ["run", task, begin_time, end_time]` precedes each data line.
    Each store rewrites the whole file (a temporary file renamed over it).
    """

    def __init__(self, path: str | os.PathLike[str], name: str,
                 attribute_types: Iterable[Any]) -> None:
        self.path = Path(path)
        self.name = name
        self.attributes = _checked_attribute_types(attribute_types)
        problem = _writable_target_problem(self.path)
        if problem:
            raise ConfigError(f"cannot open ARFF experience file {self.path}: {problem}")
        if self.path.exists():
            self._check_existing_header()

    def store(self, experiences: Iterable[Experience]) -> None:
        batch = list(_checked(experiences))
        for experience in batch:
            self._check_variables(experience)
        with locked(self.path):  # read and rewritten whole: another process's store waits
            by_key = {experience.key: experience for experience in self.retrieve()}
            by_key.update((experience.key, experience) for experience in batch)
            self._write(list(by_key.values()))

    def retrieve(self) -> list[Experience]:
        if not self.path.exists():
            return []
        return list(self._read())

    # writing

    def _header_lines(self) -> list[str]:
        lines = [f"@relation {_arff_quoted(self.name)}", ""]
        for name, kind in self.attributes:
            text = kind if kind in _ARFF_TEXT_TYPES else "{" + ",".join(map(_arff_quoted, kind)) + "}"
            lines.append(f"@attribute {_arff_quoted(name)} {text}")
        return [*lines, "", "@data"]

    def _write(self, experiences: Sequence[Experience]) -> None:
        end_names = {var for experience in experiences for var in experience.end}
        ends = [name for name, _ in self.attributes if name in end_names]
        lines = [f"% RoLL experience {self.name}", f"{_END_COMMENT} {' '.join(ends)}",
                 *self._header_lines()]
        for experience in experiences:
            episode = [*experience.key, experience.begin_time, experience.end_time]
            if experience.provenance:
                episode.append(json.loads(experience.provenance.to_json()))
            lines.append(_EPISODE_COMMENT + json.dumps(episode))
            lines.append(self._data_line(experience))
        _replace_with(self.path, lambda temporary: temporary.write_text("\n".join(lines) + "\n", encoding="utf-8"))
        logger.debug("wrote %d experiences to %s", len(experiences), self.path)

    def _check_variables(self, experience: Experience) -> None:
        names = {name for name, _ in self.attributes}
        both = experience.begin.keys() & experience.end.keys()
        if both:
            raise ConfigError(f"episode {experience.key}: {sorted(both)} both begin and end "
                              "data; an ARFF attribute can only be one")
        for var in {**experience.begin, **experience.end}:
            if var not in names:
                raise ConfigError(f"episode {experience.key}: variable {var} is not among the "
                                  f"attribute_types of {self.name} ({', '.join(sorted(names))})")

    def _data_line(self, experience: Experience) -> str:
        values = {**experience.begin, **experience.end}
        return ",".join(_arff_field(name, kind, values.get(name), experience.key)
                        for name, kind in self.attributes)

    # reading

    def _check_existing_header(self) -> None:
        lines = self._text_lines()
        if not lines:
            return
        found = [line for line in lines if line.lower().startswith(("@relation", "@attribute"))]
        expected = [line for line in self._header_lines() if line.startswith("@") and
                    line != "@data"]
        if found != expected:
            raise ConfigError(f"ARFF experience file {self.path} declares "
                              f"{found} but the spec declares {expected}")

    def _text_lines(self) -> list[str]:
        try:
            return self.path.read_text(encoding="utf-8").splitlines()
        except (OSError, UnicodeDecodeError) as error:
            raise ConfigError(f"cannot read ARFF experience file {self.path}: {error}") from None

    def _read(self) -> Iterator[Experience]:
        lines = self._text_lines()
        ends = next((line.removeprefix(_END_COMMENT).split() for line in lines
                     if line.startswith(_END_COMMENT)), [])
        data_start = next((i for i, line in enumerate(lines)
                           if line.strip().lower() == "@data"), len(lines))
        episode = None
        for number, line in enumerate(lines[data_start + 1:], start=data_start + 2):
            if line.startswith(_EPISODE_COMMENT):
                episode = json.loads(line.removeprefix(_EPISODE_COMMENT))
            elif line.strip() and not line.startswith("%"):
                if episode is None:
                    raise ConfigError(f"{self.path} line {number}: data without its "
                                      f"'{_EPISODE_COMMENT.strip()}' comment line")
                yield self._experience(episode, _arff_fields(line), ends, number)
                episode = None

    def _experience(self, episode: list[Any], fields: list[str], ends: list[str],
                    number: int) -> Experience:
        if len(fields) != len(self.attributes):
            raise ConfigError(f"{self.path} line {number}: {len(fields)} values for "
                              f"{len(self.attributes)} attributes")
        run, task, begin_time, end_time, *provenance = episode
        try:
            values = {name: _arff_value(kind, field)
                      for (name, kind), field in zip(self.attributes, fields, strict=True) if field != "?"}
        except (ValueError, NotDecodable) as error:
            raise ConfigError(f"{self.path} line {number}: {error}") from None
        return Experience(key=(run, task), begin_time=begin_time, end_time=end_time,
                          begin={k: v for k, v in values.items() if k not in ends},
                          end={k: v for k, v in values.items() if k in ends},
                          provenance=Provenance.from_json(json.dumps(provenance[0])) if provenance else None)


def _arff_value(kind: AttributeType, field: str) -> Value:
    if kind == "numeric":
        return float(field)
    return from_cell(field) if kind == "string" else field


def _arff_fields(line: str) -> list[str]:
    return next(csv.reader([line], quotechar="'", escapechar="\\", skipinitialspace=True))


def _arff_field(name: str, kind: AttributeType, value: Value | None,
                key: tuple[str, int]) -> str:
    if value is None:
        return "?"
    if kind == "string":
        text = to_text(value)
        return _arff_quoted(json.dumps(text) if text == "?" else text)  # "?" alone is a missing value
    if kind == "numeric":
        if not isinstance(value, numbers.Real) or isinstance(value, bool):
            hint = f"; declare it {name}-string to store it as text" if not isinstance(value, str) else ""
            raise ConfigError(f"episode {key}: attribute {name} is numeric, value {value!r}{hint}")
        if math.isnan(value):
            return "?"
        if math.isinf(value):
            raise ConfigError(f"episode {key}: attribute {name} is infinite; ARFF cannot say so")
        return repr(float(value))
    if value not in kind:
        raise ConfigError(f"episode {key}: attribute {name} has {value!r}, "
                          f"not one of its nominal values {list(kind)}")
    return _arff_quoted(str(value))


# ---------------------------------------------------------------------------------------------
# Files rewritten whole: CSV and MCAP


def _replace_with(path: Path, write: Callable[[Path], None]) -> None:
    """Writes the file anew through a temporary file of its folder renamed over it, so a reader
    never sees half a file and no other file is touched."""
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(handle)
    try:
        write(Path(temporary))
        # mkstemp makes the file for its owner alone: give it the mode the file had, or the one
        # a file made anew gets, as every other file roll writes
        os.chmod(temporary, path.stat().st_mode & 0o777 if path.exists() else 0o666 & ~_UMASK)
        os.replace(temporary, path)
    except BaseException:
        os.unlink(temporary)
        raise


def _process_umask() -> int:
    """The umask, read once: setting it to read it would race a thread creating a file."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


_UMASK = _process_umask()


class _RewrittenFile(ExperienceClass):
    """Experiences in one file that each store rewrites whole (a temporary file renamed over it)."""

    kind = "experience file"

    def __init__(self, path: str | os.PathLike[str], name: str) -> None:
        self.path = Path(path)
        self.name = name
        problem = _writable_target_problem(self.path)
        if problem:
            raise ConfigError(f"cannot open {self.kind} {self.path}: {problem}")
        if self.path.exists():
            self.retrieve()  # a file that cannot be read back is refused now, not at the first store

    def store(self, experiences: Iterable[Experience]) -> None:
        batch = list(_checked(experiences))
        with locked(self.path):  # read and rewritten whole: another process's store waits
            by_key = {experience.key: experience for experience in self.retrieve()}
            by_key.update((experience.key, experience) for experience in batch)
            _replace_with(self.path, lambda temporary: self._write(temporary, list(by_key.values())))

    def retrieve(self) -> list[Experience]:
        if not self.path.exists() or self.path.stat().st_size == 0:
            return []
        try:
            return self._read()
        except (OSError, ValueError, KeyError, McapError) as error:  # NotDecodable is a ValueError
            raise ConfigError(f"cannot read {self.kind} {self.path}: {error}") from None

    @abc.abstractmethod
    def _write(self, path: Path, experiences: Sequence[Experience]) -> None: ...

    @abc.abstractmethod
    def _read(self) -> list[Experience]: ...


class CsvExperience(_RewrittenFile):
    """Experiences in a CSV file, one row an episode: the columns of DatabaseExperience.

    A field holds a number or a string as it is and other values as JSON
    (roll_exec.values.to_text); the empty field is a missing variable; the provenance column
    holds JSON. A file whose header is not of this form is refused, never replaced.
    """

    kind = "CSV experience file"

    def _write(self, path: Path, experiences: Sequence[Experience]) -> None:
        variables = list(dict.fromkeys(c for e in experiences for c in _variable_columns(e) if c != _PROVENANCE))
        columns = [*_KEY_COLUMNS, *_TIME_COLUMNS, *variables, _PROVENANCE]
        with open(path, "w", newline="", encoding="utf-8") as stream:
            writer = csv.writer(stream)
            writer.writerow(columns)
            layout = _Layout(columns)
            writer.writerows(["" if v is None else v for v in layout.row(e, to_text)] for e in experiences)

    def _read(self) -> list[Experience]:
        with open(self.path, newline="", encoding="utf-8") as stream:
            rows = list(csv.reader(stream))
        columns = rows[0] if rows else []
        problem = _table_problem(columns)
        if problem:
            raise ValueError(problem.replace("FILE", str(self.path)))
        experiences = []
        for number, row in enumerate(rows[1:], start=2):
            if len(row) != len(columns):
                raise ValueError(f"line {number} has {len(row)} fields for {len(columns)} columns")
            experiences.append(_experience_of_row(columns, [None if v == "" else v for v in row]))
        return experiences


class McapExperience(_RewrittenFile):
    """Experiences as JSON messages of the MCAP file's channel /experiences/NAME, logged at their
    end time; values in the JSON form of roll_exec.values.to_json. A file with other channels
    (a robot's log, say) is refused, never replaced."""

    kind = "MCAP experience file"
    schema = {"type": "object", "properties": {
        "key": {"type": "array"}, "begin_time": {"type": "number"}, "end_time": {"type": "number"},
        "begin": {"type": "object"}, "end": {"type": "object"}, "provenance": {"type": ["object", "null"]}}}

    def _write(self, path: Path, experiences: Sequence[Experience]) -> None:
        with open(path, "wb") as stream:
            writer = McapWriter(stream)
            writer.start(profile="", library="roll")
            try:
                schema = writer.register_schema("roll.Experience", SchemaEncoding.JSONSchema,
                                                json.dumps(self.schema).encode())
                channel = writer.register_channel(self._topic, MessageEncoding.JSON, schema)
                for experience in experiences:
                    time = round(experience.end_time * 1e9)
                    writer.add_message(channel, time, json.dumps(_message(experience)).encode(), time)
            finally:
                writer.finish()

    @property
    def _topic(self) -> str:
        return f"/experiences/{self.name}"

    def _read(self) -> list[Experience]:
        with open(self.path, "rb") as stream:
            summary = make_reader(stream).get_summary()
            topics = {channel.topic for channel in summary.channels.values()} if summary else set()
            stream.seek(0)
            experiences = []
            for _, channel, message in make_reader(stream).iter_messages(log_time_order=False):
                topics.add(channel.topic)  # a file without a summary shows its channels here
                if channel.topic == self._topic:
                    experiences.append(_experience_of_message(json.loads(message.data)))
        others = sorted(topics - {self._topic})
        if others:
            raise ValueError(f"it holds channels {', '.join(others[:3])} of another file; name another file")
        return experiences


def _message(experience: Experience) -> dict[str, Any]:
    provenance = experience.provenance
    return {"key": list(experience.key), "begin_time": experience.begin_time, "end_time": experience.end_time,
            "begin": {var: to_json(value) for var, value in experience.begin.items()},
            "end": {var: to_json(value) for var, value in experience.end.items()},
            "provenance": json.loads(provenance.to_json()) if provenance else None}


def _experience_of_message(data: dict[str, Any]) -> Experience:
    provenance = data["provenance"]
    run, task = data["key"]
    return Experience((run, task), data["begin_time"], data["end_time"],
                      {var: from_json(value) for var, value in data["begin"].items()},
                      {var: from_json(value) for var, value in data["end"].items()},
                      Provenance.from_json(json.dumps(provenance)) if provenance else None)


# ---------------------------------------------------------------------------------------------
# The spec's words

ExperienceClassFactory = Callable[[Mapping[str, Any], str, Path], ExperienceClass]


def _check_options(class_name: str, options: Mapping[str, Any], known: Sequence[str]) -> None:
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise ConfigError(f"experience class {class_name} has no option {', '.join(unknown)}; "
                          f"its options: {', '.join(known) or 'none'}")


def contained_file_problem(name: str) -> str | None:
    """Why the file name a spec gives (or an experience's name makes) would leave the output
    folder, or None when it stays inside: absolute paths, `..` and empty names are refused."""
    text = str(name)
    parts = Path(text).parts
    if not text or text.startswith(("/", "\\", "~")) or Path(text).is_absolute() or (
            len(text) > 1 and text[1] == ":"):
        return f"{text!r} is not a name relative to the output folder"
    if ".." in parts or ".." in text.split("\\"):
        return f"{text!r} leaves the output folder through .."
    if any(ord(character) < 32 or ord(character) == 127 for character in text):
        return f"{text!r} holds a control character (a NUL byte, a line break, ...)"
    if not parts:
        return f"{text!r} names no file"
    return None


def _inside(base_dir: Path, name: str, what: str) -> Path:
    """base_dir / name, refused with what to write instead when it would not stay inside
    base_dir (a symbolic link on the way pointing outside counts as leaving)."""
    problem = contained_file_problem(name)
    path = base_dir / name
    if problem is None and base_dir.resolve() not in path.resolve().parents:
        problem = f"{name!r} leads outside the output folder {base_dir} through a symbolic link"
    elif problem is None and path.is_symlink():  # to a file roll keeps there, or another store's
        problem = f"{path} is a symbolic link (to {os.readlink(path)}), not a file of its own"
    if problem:
        raise ConfigError(f"{what}: {problem}; write a file name inside the output folder, "
                          "such as 'navigation.sqlite' or 'experiences/navigation.csv'")
    return path


def _open_memory(options: Mapping[str, Any], name: str, base_dir: Path) -> ExperienceClass:
    _check_options("memory_experience", options, ())
    return MemoryExperience()


def _open_database(options: Mapping[str, Any], name: str, base_dir: Path) -> ExperienceClass:
    _check_options("database_experience", options, ("database",))
    override = os.environ.get("ROLL_DATABASE")  # --database: one database for every spec (postgres_store)
    if override:
        from roll_learn.postgres_store import open_database_target

        return open_database_target(override, name)
    file = options.get("database", f"{name}.sqlite")
    return DatabaseExperience(_inside(base_dir, file, f"database_experience of {name}, database({file})"), name)


def _open_weka(options: Mapping[str, Any], name: str, base_dir: Path) -> ExperienceClass:
    _check_options("weka_experience", options, ("attribute_types",))
    if "attribute_types" not in options:
        raise ConfigError(f"experience class weka_experience of {name} needs attribute_types")
    path = _inside(base_dir, f"{name}.arff", f"weka_experience of {name}, the file its name makes")
    return ArffExperience(path, name, options["attribute_types"])


def _open_file_class(word: str, cls: type[_RewrittenFile], suffix: str) -> ExperienceClassFactory:
    def open_file(options: Mapping[str, Any], name: str, base_dir: Path) -> ExperienceClass:
        _check_options(word, options, ("file",))
        file = options.get("file", f"{name}.{suffix}")
        return cls(_inside(base_dir, file, f"{word} of {name}, file({file})"), name)

    return open_file


def _open_parquet(options: Mapping[str, Any], name: str, base_dir: Path) -> ExperienceClass:
    from .parquet_experience import ParquetExperience  # pyarrow is loaded only for a store that uses it

    return _open_file_class("parquet_experience", ParquetExperience, "parquet")(options, name, base_dir)


EXPERIENCE_CLASSES: dict[str, ExperienceClassFactory] = {
    "memory_experience": _open_memory,
    "database_experience": _open_database,
    "weka_experience": _open_weka,
    "csv_experience": _open_file_class("csv_experience", CsvExperience, "csv"),
    "mcap_experience": _open_file_class("mcap_experience", McapExperience, "mcap"),
    "parquet_experience": _open_parquet,  # roll_learn.parquet_experience
}


def open_experience_class(class_name: str, options: Mapping[str, Any], name: str,
                          base_dir: str | os.PathLike[str]) -> ExperienceClass:
    """Open the experience class the spec calls `class_name` for the experience `name`.

    Raises ConfigError for an unknown class or option, or a storage that cannot be opened.
    """
    factory = EXPERIENCE_CLASSES.get(class_name)
    if factory is None:
        raise ConfigError(f"unknown experience class {class_name!r}; known: "
                          f"{', '.join(sorted(EXPERIENCE_CLASSES))}")
    return factory(options, name, Path(base_dir))


def _main(arguments: Sequence[str]) -> int:
    """`python -m roll_learn.experience_classes migrate FILE...`: migrates earlier databases."""
    if len(arguments) < 2 or arguments[0] != "migrate":
        print("usage: python -m roll_learn.experience_classes migrate DATABASE...", file=sys.stderr)
        return 2
    for file in arguments[1:]:
        tables = migrate_database(file)
        print(f"{file}: migrated {', '.join(tables) if tables else 'nothing (no table of an earlier roll)'}")
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
