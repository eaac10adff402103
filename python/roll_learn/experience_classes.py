"""Experience classes: one interface to store and retrieve experiences (RoLL paper, 4.2).

A spec names a class by a word, `experience_class(database_experience, [database(F)])`, which
`open_experience_class` looks up in the plain dict `EXPERIENCE_CLASSES`. To add a class, map a
new word to a factory `(options: dict, name: str, base_dir: Path) -> ExperienceClass`:

    EXPERIENCE_CLASSES["parquet_experience"] = lambda options, name, base_dir: ParquetExperience(...)

The words known here: memory_experience, database_experience (SQLite), weka_experience (ARFF),
csv_experience and mcap_experience.

Every class keys experiences by episode (`Experience.key`): storing an episode again replaces
its data and keeps its place in the store order.
"""

from __future__ import annotations

import abc
import csv
import json
import logging
import math
import os
import sqlite3
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Self

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import Writer as McapWriter

from roll_learn.errors import ConfigError
from roll_learn.experience import Experience, Provenance, Value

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
# SQLite

_KEY_COLUMNS = ("run", "task")
_TIME_COLUMNS = ("begin_time", "end_time")


def _quoted(identifier: str) -> str:
    return '"' + identifier.replace('"', '""') + '"'


_PROVENANCE = "provenance"


def _variable_columns(experience: Experience) -> list[str]:
    columns = [f"begin.{var}" for var in experience.begin] + [f"end.{var}" for var in experience.end]
    return [*columns, _PROVENANCE] if experience.provenance else columns


def _row(experience: Experience, columns: Sequence[str]) -> list[Any]:
    run, task = experience.key
    values: dict[str, Any] = {"run": run, "task": task, "begin_time": experience.begin_time,
                              "end_time": experience.end_time}
    values.update({f"begin.{var}": value for var, value in experience.begin.items()})
    values.update({f"end.{var}": value for var, value in experience.end.items()})
    if experience.provenance:
        values[_PROVENANCE] = experience.provenance.to_json()
    return [values.get(column) for column in columns]


def _experience_of_row(columns: Sequence[str], row: Sequence[Any]) -> Experience:
    values = dict(zip(columns, row, strict=True))

    def part(prefix: str) -> dict[str, Value]:
        return {column.removeprefix(prefix): value for column, value in values.items()
                if column.startswith(prefix) and value is not None}

    provenance = values.get(_PROVENANCE)
    return Experience(key=(values["run"], values["task"]), begin_time=values["begin_time"],
                      end_time=values["end_time"], begin=part("begin."), end=part("end."),
                      provenance=Provenance.from_json(provenance) if provenance else None)


def _writable_target_problem(path: Path) -> str | None:
    """Why `path` cannot be a file we create and rewrite, or None when it can."""
    if path.is_dir():
        return "it is a directory"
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
    connection = sqlite3.connect(path, isolation_level=None)
    try:
        mode = connection.execute("PRAGMA journal_mode=WAL").fetchone()[0]
    except sqlite3.Error as error:
        connection.close()
        raise ConfigError(f"cannot open experience database {path}: {error}") from None
    if mode != "wal":
        logger.warning("experience database %s: journal mode %s, not wal", path, mode)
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

    Columns: `run` and `task` (the primary key), `begin_time`, `end_time`, and one untyped column
    a variable, named `begin.VAR` or `end.VAR` (values come back as stored; NULL means the
    episode lacks the variable). The table is created by the first store; variables first seen
    later add columns. Each store is one committed transaction, in WAL mode.
    """

    def __init__(self, path: str | os.PathLike[str], name: str) -> None:
        self.path = Path(path)
        self.name = name
        self._table = _quoted(name)
        self._connection = _connect(self.path)

    def store(self, experiences: Iterable[Experience]) -> None:
        batch = list(_checked(experiences))
        if not batch:
            return
        with _transaction(self._connection):
            columns = self._columns_for(batch)
            self._connection.executemany(self._upsert_sql(columns),
                                         [_row(experience, columns) for experience in batch])
        logger.debug("stored %d experiences in %s table %s", len(batch), self.path, self.name)

    def retrieve(self) -> list[Experience]:
        if not self._table_columns():
            return []
        cursor = self._connection.execute(f"SELECT * FROM {self._table} ORDER BY rowid")
        columns = [description[0] for description in cursor.description]
        return [_experience_of_row(columns, row) for row in cursor]

    def __len__(self) -> int:
        if not self._table_columns():
            return 0
        return int(self._connection.execute(f"SELECT count(*) FROM {self._table}").fetchone()[0])

    def close(self) -> None:
        self._connection.close()

    def _table_columns(self) -> list[str]:
        rows = self._connection.execute("SELECT name FROM pragma_table_info(?)", (self.name,))
        return [row[0] for row in rows]

    def _columns_for(self, batch: Sequence[Experience]) -> list[str]:
        """The table's columns after creating it or adding the batch's new variables."""
        wanted = list(dict.fromkeys(col for exp in batch for col in _variable_columns(exp)))
        existing = self._table_columns()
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
        columns = ['"run" TEXT NOT NULL', '"task" INTEGER NOT NULL', '"begin_time" REAL NOT NULL',
                   '"end_time" REAL NOT NULL', *map(_quoted, variable_columns)]
        self._connection.execute(f"CREATE TABLE {self._table} ({', '.join(columns)}, "
                                 'PRIMARY KEY ("run", "task"))')
        logger.info("created experience table %s in %s", self.name, self.path)

    def _upsert_sql(self, columns: Sequence[str]) -> str:
        names = ", ".join(map(_quoted, columns))
        marks = ", ".join("?" for _ in columns)
        updates = ", ".join(f"{_quoted(c)} = excluded.{_quoted(c)}"
                            for c in columns if c not in _KEY_COLUMNS)
        return (f"INSERT INTO {self._table} ({names}) VALUES ({marks}) "
                f'ON CONFLICT ("run", "task") DO UPDATE SET {updates}')


# ---------------------------------------------------------------------------------------------
# WEKA ARFF

AttributeType = str | Sequence[str]
_ARFF_SPECIAL = set(" \t,{}'\"%\\?")
_EPISODE_COMMENT = "% episode "
_END_COMMENT = "% end attributes:"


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
        if kind != "numeric" and not (isinstance(kind, Sequence) and not isinstance(kind, str)
                                      and kind and all(isinstance(v, str) for v in kind)):
            raise ConfigError(f"attribute_types: attribute {name} has type {kind!r}; "
                              "use 'numeric' or a list of nominal values")
        if name in (known for known, _ in checked):
            raise ConfigError(f"attribute_types: attribute {name} appears twice")
        checked.append((name, kind if kind == "numeric" else tuple(kind)))
    if not checked:
        raise ConfigError("attribute_types: no attributes")
    return checked


class ArffExperience(ExperienceClass):
    """Experiences in a WEKA ARFF file: relation `name`, attributes in the order given.

    `attribute_types` is a list of `(name, 'numeric')` or `(name, ['a', 'b'])` (nominal). WEKA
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
        by_key = {experience.key: experience for experience in self.retrieve()}
        for experience in _checked(experiences):
            self._check_variables(experience)
            by_key[experience.key] = experience
        self._write(list(by_key.values()))

    def retrieve(self) -> list[Experience]:
        if not self.path.exists():
            return []
        return list(self._read())

    # writing

    def _header_lines(self) -> list[str]:
        lines = [f"@relation {_arff_quoted(self.name)}", ""]
        for name, kind in self.attributes:
            text = "numeric" if kind == "numeric" else "{" + ",".join(map(_arff_quoted, kind)) + "}"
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
        temporary = self.path.with_name(self.path.name + ".tmp")
        temporary.write_text("\n".join(lines) + "\n", encoding="utf-8")
        os.replace(temporary, self.path)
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
        values = {name: float(field) if kind == "numeric" else field
                  for (name, kind), field in zip(self.attributes, fields, strict=True)
                  if field != "?"}
        return Experience(key=(run, task), begin_time=begin_time, end_time=end_time,
                          begin={k: v for k, v in values.items() if k not in ends},
                          end={k: v for k, v in values.items() if k in ends},
                          provenance=Provenance.from_json(json.dumps(provenance[0])) if provenance else None)


def _arff_fields(line: str) -> list[str]:
    return next(csv.reader([line], quotechar="'", escapechar="\\", skipinitialspace=True))


def _arff_field(name: str, kind: AttributeType, value: Value | None,
                key: tuple[str, int]) -> str:
    if value is None:
        return "?"
    if kind == "numeric":
        if isinstance(value, (str, bool)):
            raise ConfigError(f"episode {key}: attribute {name} is numeric, value {value!r}")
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
        by_key = {experience.key: experience for experience in self.retrieve()}
        for experience in _checked(experiences):
            by_key[experience.key] = experience
        temporary = self.path.with_name(self.path.name + ".tmp")
        self._write(temporary, list(by_key.values()))
        os.replace(temporary, self.path)

    def retrieve(self) -> list[Experience]:
        if not self.path.exists():
            return []
        try:
            return self._read()
        except (OSError, ValueError, KeyError, McapError) as error:
            raise ConfigError(f"cannot read {self.kind} {self.path}: {error}") from None

    @abc.abstractmethod
    def _write(self, path: Path, experiences: Sequence[Experience]) -> None: ...

    @abc.abstractmethod
    def _read(self) -> list[Experience]: ...


class CsvExperience(_RewrittenFile):
    """Experiences in a CSV file, one row an episode: the columns of DatabaseExperience.

    Values that read as numbers come back as numbers; the provenance column holds JSON.
    """

    kind = "CSV experience file"

    def _write(self, path: Path, experiences: Sequence[Experience]) -> None:
        variables = list(dict.fromkeys(c for e in experiences for c in _variable_columns(e) if c != _PROVENANCE))
        columns = [*_KEY_COLUMNS, *_TIME_COLUMNS, *variables, _PROVENANCE]
        with open(path, "w", newline="", encoding="utf-8") as stream:
            writer = csv.writer(stream)
            writer.writerow(columns)
            writer.writerows(["" if v is None else v for v in _row(e, columns)] for e in experiences)

    def _read(self) -> list[Experience]:
        with open(self.path, newline="", encoding="utf-8") as stream:
            rows = list(csv.reader(stream))
        if not rows:
            return []
        columns = rows[0]
        return [_experience_of_row(columns, [_csv_value(c, v) for c, v in zip(columns, row, strict=True)])
                for row in rows[1:]]


def _csv_value(column: str, text: str) -> Any:
    if text == "":
        return None
    if column in ("run", _PROVENANCE):
        return text
    for convert in (int, float):
        try:
            return convert(text)
        except ValueError:
            pass
    return text


class McapExperience(_RewrittenFile):
    """Experiences as JSON messages of the MCAP file's channel /experiences/NAME, logged at their end time."""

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
                channel = writer.register_channel(f"/experiences/{self.name}", MessageEncoding.JSON, schema)
                for experience in experiences:
                    time = round(experience.end_time * 1e9)
                    writer.add_message(channel, time, json.dumps(_message(experience)).encode(), time)
            finally:
                writer.finish()

    def _read(self) -> list[Experience]:
        with open(self.path, "rb") as stream:
            reader = make_reader(stream)
            return [_experience_of_message(json.loads(message.data))
                    for _, _, message in reader.iter_messages(topics=[f"/experiences/{self.name}"],
                                                              log_time_order=False)]


def _message(experience: Experience) -> dict[str, Any]:
    provenance = experience.provenance
    return {"key": list(experience.key), "begin_time": experience.begin_time, "end_time": experience.end_time,
            "begin": experience.begin, "end": experience.end,
            "provenance": json.loads(provenance.to_json()) if provenance else None}


def _experience_of_message(data: dict[str, Any]) -> Experience:
    provenance = data["provenance"]
    run, task = data["key"]
    return Experience((run, task), data["begin_time"], data["end_time"], data["begin"], data["end"],
                      Provenance.from_json(json.dumps(provenance)) if provenance else None)


# ---------------------------------------------------------------------------------------------
# The spec's words

ExperienceClassFactory = Callable[[Mapping[str, Any], str, Path], ExperienceClass]


def _check_options(class_name: str, options: Mapping[str, Any], known: Sequence[str]) -> None:
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise ConfigError(f"experience class {class_name} has no option {', '.join(unknown)}; "
                          f"its options: {', '.join(known) or 'none'}")


def _open_memory(options: Mapping[str, Any], name: str, base_dir: Path) -> ExperienceClass:
    _check_options("memory_experience", options, ())
    return MemoryExperience()


def _open_database(options: Mapping[str, Any], name: str, base_dir: Path) -> ExperienceClass:
    _check_options("database_experience", options, ("database",))
    return DatabaseExperience(base_dir / options.get("database", f"{name}.sqlite"), name)


def _open_weka(options: Mapping[str, Any], name: str, base_dir: Path) -> ExperienceClass:
    _check_options("weka_experience", options, ("attribute_types",))
    if "attribute_types" not in options:
        raise ConfigError(f"experience class weka_experience of {name} needs attribute_types")
    return ArffExperience(base_dir / f"{name}.arff", name, options["attribute_types"])


def _open_file_class(word: str, cls: type[_RewrittenFile], suffix: str) -> ExperienceClassFactory:
    def open_file(options: Mapping[str, Any], name: str, base_dir: Path) -> ExperienceClass:
        _check_options(word, options, ("file",))
        return cls(base_dir / options.get("file", f"{name}.{suffix}"), name)

    return open_file


EXPERIENCE_CLASSES: dict[str, ExperienceClassFactory] = {
    "memory_experience": _open_memory,
    "database_experience": _open_database,
    "weka_experience": _open_weka,
    "csv_experience": _open_file_class("csv_experience", CsvExperience, "csv"),
    "mcap_experience": _open_file_class("mcap_experience", McapExperience, "mcap"),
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
