"""The PostgreSQL experience class on a real server (tests/postgres.py): the values SQLite keeps,
typed columns, upserts, one transaction a log, tables of an earlier layout refused, and
--database/ROLL_DATABASE sending every database_experience there."""

from __future__ import annotations

import psycopg
import pytest

from roll_learn import ConfigError, DatabaseExperience, Experience, Provenance, open_experience_class
from roll_learn.postgres_store import (DatabaseUnavailable, PostgresExperience, migrate, redacted,
                                       stored_together)


def episode(run: str, task: int, **end) -> Experience:
    return Experience(key=(run, task), begin_time=task * 1.5, end_time=task * 1.5 + 2.0,
                      begin={"dist": 2.5, "goal": ("pose", 1.0, -2.0, 0.5), "arm": "left"},
                      end=end or {"t": 12.25, "series": [(0.0, 1), (0.5, 2)], "ok": True, "n": 3},
                      provenance=Provenance("day.mcap", run, task, (task * 1.5, task * 1.5 + 2.0), (task, task + 1),
                                            (("nav_exp", "/specs/nav.pl", "ab12"),)))


EPISODES = [episode("robot1", 7), episode("robot1", 9), episode("robot2", 3)]


def columns(url: str, table: str) -> dict[str, str]:
    with psycopg.connect(url) as connection:
        return dict(connection.execute("SELECT column_name, data_type FROM information_schema.columns "
                                       "WHERE table_name = %s", (table,)).fetchall())


def test_postgres_gives_back_what_sqlite_gives_back_in_store_order(postgres_url, tmp_path):
    with DatabaseExperience(tmp_path / "nav.sqlite", "nav_rows") as sqlite:
        sqlite.store(EPISODES)
        expected = sqlite.retrieve()
    table = PostgresExperience(postgres_url, "nav_rows")
    table.store(EPISODES)
    assert table.retrieve() == expected == EPISODES
    assert len(table) == 3


def test_columns_are_typed_and_provenance_is_jsonb(postgres_url):
    PostgresExperience(postgres_url, "typed_rows").store(EPISODES)
    found = columns(postgres_url, "typed_rows")
    assert found["task"] == "bigint" and found["episode_begin"] == "double precision"
    assert found["begin_dist"] == "double precision" and found["end_n"] == "bigint"
    assert found["begin_arm"] == "text" and found["provenance"] == "jsonb" and found["robot"] == "text"
    with psycopg.connect(postgres_url) as connection:
        spec_hash, log = connection.execute("SELECT provenance->'experiences'->0->>2, log FROM typed_rows "
                                            "WHERE task = 9").fetchone()
    assert (spec_hash, log) == ("ab12", "day.mcap")


def test_a_column_widens_when_a_later_value_needs_it_and_values_read_back(postgres_url):
    table = PostgresExperience(postgres_url, "widening_rows")
    first = episode("r", 1, t=3)
    later = [episode("r", 2, t=4.5), episode("r", 3, t="late")]
    table.store([first])
    assert columns(postgres_url, "widening_rows")["end_t"] == "bigint"
    table.store(later)
    assert columns(postgres_url, "widening_rows")["end_t"] == "text"
    assert [e.end["t"] for e in table.retrieve()] == [3, 4.5, "late"]


def test_storing_the_same_episodes_again_changes_nothing(postgres_url):
    table = PostgresExperience(postgres_url, "again_rows")
    table.store(EPISODES)
    table.store(EPISODES)
    table.store([episode("robot1", 7, t=1.0)])  # an episode stored anew replaces its row, in its place
    assert len(table) == 3
    assert table.retrieve()[0].end == {"t": 1.0}


def test_a_log_that_raises_inside_stored_together_leaves_nothing(postgres_url):
    table = PostgresExperience(postgres_url, "together_rows")
    with pytest.raises(RuntimeError), stored_together([table], run="robot1", robot="rex"):
        table.store(EPISODES[:2])
        assert len(table) == 0  # held back until the log is done
        raise RuntimeError("the log's reader failed")
    assert len(table) == 0
    with stored_together([table], run="robot1", robot="rex"):
        table.store(EPISODES[:2])
    with psycopg.connect(postgres_url) as connection:
        assert connection.execute("SELECT robot, count(*) FROM together_rows GROUP BY robot").fetchall() == [("rex", 2)]


def test_a_table_of_an_earlier_layout_is_refused_with_the_migration(postgres_url):
    with psycopg.connect(postgres_url) as connection:
        connection.execute('CREATE TABLE old_rows (run text, task bigint, begin_time float8, end_time float8, '
                           '"begin.dist" float8, PRIMARY KEY (run, task))')
        connection.execute("INSERT INTO old_rows VALUES ('r', 1, 0.0, 2.0, 2.5)")
    with pytest.raises(ConfigError, match="earlier roll.*python -m roll_learn.postgres_store migrate URL"):
        PostgresExperience(postgres_url, "old_rows")
    assert migrate(postgres_url) == ["old_rows"]
    [migrated] = PostgresExperience(postgres_url, "old_rows").retrieve()
    assert migrated.key == ("r", 1) and migrated.begin == {"dist": 2.5}


def test_a_table_of_other_data_is_refused(postgres_url):
    with psycopg.connect(postgres_url) as connection:
        connection.execute("CREATE TABLE someone_elses (id int, name text)")
    with pytest.raises(ConfigError, match="other data"):
        PostgresExperience(postgres_url, "someone_elses")


def test_the_database_override_sends_database_experience_there(postgres_url, tmp_path, monkeypatch):
    monkeypatch.setenv("ROLL_DATABASE", postgres_url)
    table = open_experience_class("database_experience", {"database": "nav.sqlite"}, "override_rows", tmp_path)
    table.store(EPISODES)
    assert not (tmp_path / "nav.sqlite").exists()
    assert PostgresExperience(postgres_url, "override_rows").retrieve() == EPISODES
    monkeypatch.setenv("ROLL_DATABASE", str(tmp_path / "fleet.sqlite"))  # a path: one SQLite file for all
    open_experience_class("database_experience", {}, "override_rows", tmp_path).store(EPISODES)
    assert DatabaseExperience(tmp_path / "fleet.sqlite", "override_rows").retrieve() == EPISODES


def test_no_server_is_a_clear_error_without_the_password(tmp_path):
    url = f"postgresql://roll:secret@/roll?host={tmp_path}&port=1"
    with pytest.raises(DatabaseUnavailable) as raised:
        PostgresExperience(url, "rows")
    assert "cannot connect to the PostgreSQL database postgresql://roll:***@/roll" in str(raised.value)
    assert "secret" not in str(raised.value)
    assert redacted("postgresql://u:pw@h:5/db?password=pw") == "postgresql://u:***@h:5/db?password=***"
