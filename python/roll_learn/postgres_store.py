"""PostgreSQL experience class, for many writers at once (a fleet's logs observed on many workers).

A spec names `experience_class(database_experience, [database('nav.sqlite')])`; `--database URL`
(or the environment variable ROLL_DATABASE) sends every database_experience to URL instead, so
one spec serves a laptop (its SQLite file) and a fleet (one PostgreSQL database):

    roll observe runs/ --spec nav.pl --database postgresql://lab-db/roll

A `postgresql://` URL is handed to libpq as it is: PGHOST, PGUSER, PGPASSWORD and ~/.pgpass
work; a password is never printed (`redacted`). Any other text is an SQLite file's path.

One table per experience, as in SQLite: `run` and `task` key an episode (the experience is
the table), then `robot` (the robot name a log records, NULL where it records none), `log`
(where the episode was observed), `episode_begin`, `episode_end`, one typed column a variable
(`begin_VAR`, `end_VAR`: bigint, double precision, or the text of roll_exec.values.to_cell for
strings and other values; a column widens to double precision, then text, when a later value
needs it) and `provenance` as JSONB (spec hashes, log, task ids).

Rows are upserts (INSERT ... ON CONFLICT (run, task) DO UPDATE), so storing an episode again
changes nothing. Inside `stored_together(...)`, which observing wraps around each log, the
rows of every table are held back and written in one transaction when the log is done: a
retried log changes nothing, a killed one leaves nothing half-written.

psycopg is imported here only, and this module only when a PostgreSQL URL is used.
"""

from __future__ import annotations

import json
import logging
import os
import re
import sys
import threading
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit, urlunsplit

from roll_exec.values import NotDecodable, from_cell, to_cell, to_text
from roll_learn.errors import ConfigError, RollError
from roll_learn.experience import Experience, Provenance

logger = logging.getLogger(__name__)

DATABASE_VARIABLE = "ROLL_DATABASE"
_FIXED = ("run", "task", "robot", "log", "episode_begin", "episode_end")
_FIXED_TYPES = ("text NOT NULL", "bigint NOT NULL", "text", "text", "double precision NOT NULL",
                "double precision NOT NULL")
_PROVENANCE = "provenance"
_RANK = {"bigint": 0, "double precision": 1, "text": 2}


class DatabaseUnavailable(RollError):
    """The PostgreSQL server cannot be reached, or went away mid-run."""


def is_postgres_url(target: str) -> bool:
    return target.startswith(("postgresql://", "postgres://"))


def redacted(url: str) -> str:
    """The URL without its password (`postgresql://user:***@host/db`), to print or log."""
    parts = urlsplit(url)
    if parts.password is None:
        return re.sub(r"password=[^&\s]*", "password=***", url)
    host = parts.hostname or ""
    netloc = f"{parts.username}:***@{host}" + (f":{parts.port}" if parts.port else "")
    return re.sub(r"password=[^&\s]*", "password=***", urlunsplit(parts._replace(netloc=netloc)))


def database_override() -> str | None:
    """The database every database_experience goes to instead of its spec's file, if one is set."""
    return os.environ.get(DATABASE_VARIABLE) or None


def set_database_override(target: str | None) -> None:
    """`--database`: passed on in the environment, so worker processes started after see it too."""
    if target:
        os.environ[DATABASE_VARIABLE] = target


@contextmanager
def overriding_database(target: str | None) -> Iterator[None]:
    """`target`, when given, is the database of every database_experience for the block."""
    if not target:
        yield
        return
    before = os.environ.get(DATABASE_VARIABLE)
    os.environ[DATABASE_VARIABLE] = target
    try:
        yield
    finally:
        if before is None:
            os.environ.pop(DATABASE_VARIABLE, None)
        else:
            os.environ[DATABASE_VARIABLE] = before


def open_database_target(target: str, name: str) -> Any:
    """The experience class of `name` in the database `target`: a PostgreSQL URL or an SQLite path."""
    if is_postgres_url(target):
        return PostgresExperience(target, name)
    from roll_learn.experience_classes import DatabaseExperience

    return DatabaseExperience(Path(target).expanduser(), name)


# -- connections, one per database a process -----------------------------------------------------

class _Database:
    """One connection of this process to a database, and the rows held back for one transaction."""

    def __init__(self, url: str) -> None:
        self.url = url
        self._connection: Any = None
        self.pending: dict[str, dict[tuple, Experience]] | None = None  # table → key → experience
        self.robots: dict[str, str | None] = {}  # run → robot name, for the rows of the run
        self.lock = threading.RLock()

    @property
    def connection(self) -> Any:
        import psycopg

        if self._connection is None or self._connection.closed or self._connection.broken:
            try:
                self._connection = psycopg.connect(self.url, autocommit=True, connect_timeout=10)
            except psycopg.Error as error:
                raise DatabaseUnavailable(f"cannot connect to the PostgreSQL database {redacted(self.url)}: "
                                          f"{_first_line(error)}") from None
        return self._connection

    def close(self) -> None:
        if self._connection is not None:
            self._connection.close()
            self._connection = None


_databases: dict[str, _Database] = {}


def _database(url: str) -> _Database:
    if url not in _databases:
        _databases[url] = _Database(url)
    return _databases[url]


def _first_line(error: BaseException) -> str:
    return (str(error).strip().splitlines() or [type(error).__name__])[0]


@contextmanager
def _reported(database: _Database, doing: str) -> Iterator[None]:
    """psycopg's errors as roll's: the server gone is DatabaseUnavailable, naming the database."""
    import psycopg

    try:
        yield
    except psycopg.OperationalError as error:
        database.close()
        raise DatabaseUnavailable(f"the PostgreSQL database {redacted(database.url)} went away while {doing}: "
                                  f"{_first_line(error)}") from None
    except psycopg.Error as error:
        raise ConfigError(f"PostgreSQL database {redacted(database.url)}, {doing}: {_first_line(error)}") from None


# -- the experience class ---------------------------------------------------------------------

class PostgresExperience:
    """Experiences in table `name` of the PostgreSQL database `url`, one row an episode."""

    def __init__(self, url: str, name: str) -> None:
        self.url = url
        self.name = name
        self._database = _database(url)
        self._table = _quoted(name)
        with self._database.lock, _reported(self._database, f"opening table {name}"):
            columns = self._columns(self._database.connection)
        problem = columns and _table_problem(columns)
        if problem:
            raise ConfigError(f"cannot use table {name} of the PostgreSQL database {redacted(url)}: {problem}")

    # ExperienceClass's interface (not subclassed: experience_classes imports this module lazily)
    def store(self, experiences: Iterable[Experience]) -> None:
        batch = list(experiences)
        for experience in batch:
            if not isinstance(experience, Experience):
                raise TypeError(f"expected an Experience, got {experience!r}")
        if not batch:
            return
        database = self._database
        with database.lock:
            if database.pending is not None:  # inside stored_together: written when the log is done
                held = database.pending.setdefault(self.name, {})
                for experience in batch:
                    held[experience.key] = experience
                return
            with _reported(database, f"storing into table {self.name}"), database.connection.transaction():
                self._upsert(database.connection, batch)

    def retrieve(self) -> list[Experience]:
        with self._database.lock, _reported(self._database, f"reading table {self.name}"):
            connection = self._database.connection
            columns = self._columns(connection)
            if not columns:
                return []
            cursor = connection.execute(f"SELECT * FROM {self._table} ORDER BY stored, run, task")
            names = [description.name for description in cursor.description]
            rows = cursor.fetchall()
        try:
            return [_experience_of_row(names, row) for row in rows]
        except NotDecodable as error:
            raise ConfigError(f"PostgreSQL database {redacted(self.url)}, table {self.name}: {error}") from None

    def __len__(self) -> int:
        with self._database.lock, _reported(self._database, f"counting table {self.name}"):
            connection = self._database.connection
            if not self._columns(connection):
                return 0
            return int(connection.execute(f"SELECT count(*) FROM {self._table}").fetchone()[0])

    def close(self) -> None:
        return None  # the connection is the process's, shared by the tables of the database

    def __enter__(self) -> PostgresExperience:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    # -- writing ----------------------------------------------------------------------------

    def _columns(self, connection: Any) -> dict[str, str]:
        """The table's columns and their types, in order; empty when there is no table."""
        rows = connection.execute(
            "SELECT column_name, data_type FROM information_schema.columns "
            "WHERE table_schema = current_schema() AND table_name = %s ORDER BY ordinal_position",
            (self.name,)).fetchall()
        return {name: kind for name, kind in rows}

    def _upsert(self, connection: Any, batch: Sequence[Experience]) -> None:
        """Writes the batch, in the caller's transaction, after making the columns it needs."""
        robots = self._database.robots
        rows = [_cells(experience, robots.get(experience.key[0])) for experience in batch]
        columns = self._ensure_columns(connection, rows)
        names = [*_FIXED, *(c for c in columns if c not in _FIXED and c not in ("stored", _PROVENANCE)), _PROVENANCE]
        kinds = {name: columns[name] for name in names}
        values = [[_for_column(row.get(name), kinds[name]) for name in names] for row in rows]
        quoted = ", ".join(map(_quoted, names))
        updates = ", ".join(f"{_quoted(c)} = excluded.{_quoted(c)}" for c in names if c not in ("run", "task"))
        marks = ", ".join("%s::jsonb" if name == _PROVENANCE else "%s" for name in names)
        with connection.cursor() as cursor:
            cursor.executemany(f"INSERT INTO {self._table} ({quoted}) VALUES ({marks}) "
                               f"ON CONFLICT (run, task) DO UPDATE SET {updates}", values)
        logger.debug("stored %d experiences in PostgreSQL table %s", len(batch), self.name)

    def _ensure_columns(self, connection: Any, rows: Sequence[dict[str, Any]]) -> dict[str, str]:
        """The table's columns and types once it holds every cell of `rows`: created, or with
        columns added or widened, under a lock of the table's name, so that writers starting
        at once do not create it twice."""
        wanted: dict[str, str] = {}
        for row in rows:
            for column, cell in row.items():
                if column in _FIXED or column == _PROVENANCE or cell is None:
                    continue
                kind = _cell_type(cell)
                if column not in wanted or _RANK[kind] > _RANK[wanted[column]]:
                    wanted[column] = kind
        existing = self._columns(connection)
        if existing and all(c in existing and _RANK.get(existing[c], 2) >= _RANK[k] for c, k in wanted.items()):
            return existing
        connection.execute("SELECT pg_advisory_xact_lock(hashtext(%s))", (f"roll experience table {self.name}",))
        existing = self._columns(connection)  # another writer may have made them meanwhile
        if not existing:
            fixed = [f"{_quoted(c)} {t}" for c, t in zip(_FIXED, _FIXED_TYPES, strict=True)]
            variables = [f"{_quoted(c)} {k}" for c, k in wanted.items()]
            connection.execute(f"CREATE TABLE {self._table} ({', '.join([*fixed, *variables])}, "
                               f"{_PROVENANCE} jsonb, stored bigserial, PRIMARY KEY (run, task))")
            logger.info("created experience table %s in %s", self.name, redacted(self.url))
            return self._columns(connection)
        for column, kind in wanted.items():
            if column not in existing:
                connection.execute(f"ALTER TABLE {self._table} ADD COLUMN {_quoted(column)} {kind}")
            elif _RANK.get(existing[column], 2) < _RANK[kind]:
                using = f"{_quoted(column)}::{kind}" if kind != "text" else _as_text(column)
                connection.execute(f"ALTER TABLE {self._table} ALTER COLUMN {_quoted(column)} TYPE {kind} "
                                   f"USING {using}")
        return self._columns(connection)


def _as_text(column: str) -> str:
    """A number column's values as the text to_text writes for them (JSON numbers)."""
    return f"to_jsonb({_quoted(column)})::text"


def _quoted(identifier: str) -> str:
    return '"' + identifier.replace('"', '""') + '"'


def _cell_type(cell: Any) -> str:
    if type(cell) is int:
        return "bigint"
    if type(cell) is float:
        return "double precision"
    return "text"


def _for_column(cell: Any, kind: str) -> Any:
    """A cell as the column's type holds it: a number in a text column as its JSON text."""
    if cell is None or kind != "text" or isinstance(cell, str):
        return cell
    return to_text(cell)


def _cells(experience: Experience, robot: str | None) -> dict[str, Any]:
    run, task = experience.key
    if type(task) is not int:
        raise ConfigError(f"episode {experience.key}: the task id {task!r} is not a number; PostgreSQL's "
                          "task column holds task ids (an environment episode's interval is kept in SQLite)")
    provenance = experience.provenance
    row: dict[str, Any] = {"run": run, "task": task, "robot": robot,
                           "log": provenance.source if provenance else None,
                           "episode_begin": float(experience.begin_time), "episode_end": float(experience.end_time)}
    row.update((f"begin_{var}", to_cell(value)) for var, value in experience.begin.items())
    row.update((f"end_{var}", to_cell(value)) for var, value in experience.end.items())
    row[_PROVENANCE] = provenance.to_json() if provenance else None
    return row


def _experience_of_row(names: Sequence[str], row: Sequence[Any]) -> Experience:
    values = dict(zip(names, row, strict=True))

    def part(prefix: str) -> dict[str, Any]:
        decoded = {c.removeprefix(prefix): from_cell(v) for c, v in values.items()
                   if c.startswith(prefix) and v is not None}
        return {var: value for var, value in decoded.items() if value is not None}

    provenance = values.get(_PROVENANCE)
    return Experience(key=(values["run"], int(values["task"])), begin_time=float(values["episode_begin"]),
                      end_time=float(values["episode_end"]), begin=part("begin_"), end=part("end_"),
                      provenance=Provenance.from_json(json.dumps(provenance)) if provenance else None)


def _table_problem(columns: dict[str, str]) -> str | None:
    names = list(columns)
    if names[:4] == ["run", "task", "begin_time", "end_time"]:
        return ("its columns are those of an earlier roll (begin_time, end_time, begin.VAR, end.VAR); migrate it "
                "with: python -m roll_learn.postgres_store migrate URL")
    if set(_FIXED) <= set(names) and all(
            c in (*_FIXED, _PROVENANCE, "stored") or c.startswith(("begin_", "end_")) for c in names):
        return None
    return f"it holds other data (columns {', '.join(names[:6])}); name another table or database"


# -- one transaction a log --------------------------------------------------------------------

@contextmanager
def stored_together(classes: Iterable[Any], run: str | None = None, robot: str | None = None) -> Iterator[None]:
    """The rows `classes` are given meanwhile are stored when the block ends, or not at all when
    it raises: those of PostgreSQL tables in one transaction (with `robot` in the rows of `run`),
    those of every other class in one store each (one SQLite transaction a table)."""
    classes = list(classes)
    databases = list({id(c._database): c._database for c in classes if isinstance(c, PostgresExperience)}.values())
    others = [c for c in classes if not isinstance(c, PostgresExperience)]
    held: list[dict[tuple, Experience]] = [{} for _ in others]
    for other, rows in zip(others, held, strict=True):
        other.store = _holder(rows)  # the instance's own store, until the block ends
    for database in databases:
        database.pending = {}
        if run is not None:
            database.robots[run] = robot
    try:
        yield
    except BaseException:
        for database in databases:
            database.pending = None
        raise
    finally:
        for other in others:
            del other.store
    for database in databases:
        pending, database.pending = database.pending or {}, None
        with database.lock, _reported(database, "storing a log's rows"):
            connection = database.connection
            with connection.transaction():
                for name, rows in pending.items():
                    PostgresExperience(database.url, name)._upsert(connection, list(rows.values()))
    for other, rows in zip(others, held, strict=True):
        if rows:
            other.store(list(rows.values()))


def _holder(rows: dict[tuple, Experience]) -> Any:
    def hold(experiences: Iterable[Experience]) -> None:
        for experience in experiences:
            if not isinstance(experience, Experience):
                raise TypeError(f"expected an Experience, got {experience!r}")
            rows[experience.key] = experience
    return hold


# -- migrating a table of an earlier roll -------------------------------------------------------

def migrate(url: str) -> list[str]:
    """Renames, in place, the columns of every table of an earlier roll (begin_time, end_time,
    "begin.VAR", "end.VAR") to today's, and adds robot and log; returns the tables migrated."""
    import psycopg

    migrated = []
    with psycopg.connect(url) as connection, connection.transaction():
        tables = [row[0] for row in connection.execute(
            "SELECT table_name FROM information_schema.tables WHERE table_schema = current_schema()")]
        for table in tables:
            columns = [row[0] for row in connection.execute(
                "SELECT column_name FROM information_schema.columns WHERE table_schema = current_schema() "
                "AND table_name = %s ORDER BY ordinal_position", (table,))]
            if columns[:4] != ["run", "task", "begin_time", "end_time"]:
                continue
            renames = {"begin_time": "episode_begin", "end_time": "episode_end"} | {
                c: c.replace(".", "_", 1) for c in columns if c.startswith(("begin.", "end."))}
            for old, new in renames.items():
                connection.execute(f"ALTER TABLE {_quoted(table)} RENAME COLUMN {_quoted(old)} TO {_quoted(new)}")
            for column, kind in (("robot", "text"), ("log", "text"), (_PROVENANCE, "jsonb"), ("stored", "bigserial")):
                connection.execute(f"ALTER TABLE {_quoted(table)} ADD COLUMN IF NOT EXISTS {_quoted(column)} {kind}")
            migrated.append(table)
    return migrated


def _main(arguments: Sequence[str]) -> int:
    if len(arguments) != 2 or arguments[0] != "migrate":
        print("usage: python -m roll_learn.postgres_store migrate URL", file=sys.stderr)
        return 2
    tables = migrate(arguments[1])
    print(f"{redacted(arguments[1])}: migrated {', '.join(tables) if tables else 'nothing'}")
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
