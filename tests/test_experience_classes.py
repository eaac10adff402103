"""Experience classes: memory, SQLite and ARFF storage, and the spec's words for them."""

import json
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
from dataclasses import asdict, replace
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from mcap.reader import make_reader
from scipy.io import arff

import roll_learn
from roll_learn import (
    EXPERIENCE_CLASSES,
    ArffExperience,
    ConfigError,
    CsvExperience,
    DatabaseExperience,
    Experience,
    McapExperience,
    MemoryExperience,
    Provenance,
    open_experience_class,
)

NAVIGATION_TYPES = [("dist", "numeric"), ("start_phi", "numeric"), ("end_phi", "numeric"),
                    ("navigation_time", "numeric")]


def navigation(run, task, dist, navigation_time, start_phi=0.25, end_phi=-1.5):
    return Experience(key=(run, task), begin_time=float(task), end_time=task + navigation_time,
                      begin={"dist": dist, "start_phi": start_phi, "end_phi": end_phi},
                      end={"navigation_time": navigation_time})


EXPERIENCES = [navigation("run1", 7, 2.5, 12.25), navigation("run1", 9, 1.0, 4.5),
               navigation("run2", 3, 0.125, 1.75)]


@pytest.fixture(params=["memory", "database", "arff"])
def experience_class(request, tmp_path):
    if request.param == "memory":
        store = MemoryExperience()
    elif request.param == "database":
        store = DatabaseExperience(tmp_path / "nav.sqlite", "navigation_time_abstract_exp")
    else:
        store = ArffExperience(tmp_path / "nav.arff", "go2pose_time_model", NAVIGATION_TYPES)
    with store:
        yield store


# --- behaviour every class shares -----------------------------------------------------------

def test_retrieve_gives_stored_experiences_in_store_order(experience_class):
    experience_class.store(EXPERIENCES[:2])
    experience_class.store(EXPERIENCES[2:])
    assert experience_class.retrieve() == EXPERIENCES
    assert len(experience_class) == 3


def test_empty_class_retrieves_nothing(experience_class):
    assert experience_class.retrieve() == []
    assert len(experience_class) == 0


def test_storing_an_episode_again_replaces_it_in_place(experience_class):
    experience_class.store(EXPERIENCES)
    again = navigation("run1", 9, 1.0, 6.0)
    experience_class.store([again, EXPERIENCES[0]])
    assert experience_class.retrieve() == [EXPERIENCES[0], again, EXPERIENCES[2]]
    assert len(experience_class) == 3


def test_store_accepts_a_generator(experience_class):
    experience_class.store(experience for experience in EXPERIENCES)
    assert len(experience_class) == 3


def test_store_refuses_what_is_not_an_experience(experience_class):
    with pytest.raises(TypeError, match="expected an Experience"):
        experience_class.store([{"dist": 1.0}])


# --- SQLite ---------------------------------------------------------------------------------

def test_database_survives_reopening_in_a_new_connection(tmp_path):
    path = tmp_path / "nav.sqlite"
    with DatabaseExperience(path, "nav") as store:
        store.store(EXPERIENCES)
    with DatabaseExperience(path, "nav") as reopened:
        assert reopened.retrieve() == EXPERIENCES


def test_database_is_a_plain_sqlite_table_in_wal_mode(tmp_path):
    path = tmp_path / "nav.sqlite"
    with DatabaseExperience(path, "nav") as store:
        store.store(EXPERIENCES)
    connection = sqlite3.connect(path)
    columns = [row[1] for row in connection.execute("PRAGMA table_info(nav)")]
    assert columns == ["run", "task", "episode_begin", "episode_end", "begin_dist", "begin_start_phi",
                       "begin_end_phi", "end_navigation_time"]
    assert connection.execute("PRAGMA journal_mode").fetchone() == ("wal",)
    assert connection.execute("SELECT run, task, end_navigation_time FROM nav").fetchall() == [
        ("run1", 7, 12.25), ("run1", 9, 4.5), ("run2", 3, 1.75)]
    connection.close()


def test_database_stores_an_episode_once(tmp_path):
    path = tmp_path / "nav.sqlite"
    with DatabaseExperience(path, "nav") as store:
        store.store(EXPERIENCES)
        store.store(EXPERIENCES)
    with DatabaseExperience(path, "nav") as store:
        store.store(EXPERIENCES[:1])
    connection = sqlite3.connect(path)
    assert connection.execute("SELECT count(*) FROM nav").fetchone() == (3,)
    connection.close()


def test_database_adds_columns_for_new_variables(tmp_path):
    later = Experience(key=("run3", 1), begin_time=0.0, end_time=2.0,
                       begin={"dist": 1.0, "arm": "left"}, end={"navigation_time": 2.0})
    with DatabaseExperience(tmp_path / "nav.sqlite", "nav") as store:
        store.store(EXPERIENCES[:1])
        store.store([later])
        assert store.retrieve() == [EXPERIENCES[0], later]


def test_database_sees_the_columns_another_connection_added(tmp_path):
    path = tmp_path / "nav.sqlite"
    first = Experience(("run1", 1), 0.0, 1.0, {"dist": 1.0}, {})
    with DatabaseExperience(path, "nav") as one, DatabaseExperience(path, "nav") as other:
        one.store([first])
        other.store([Experience(("run1", 2), 1.0, 2.0, {"dist": 2.0}, {"arm": "left"})])  # adds end_arm
        again = Experience(("run1", 2), 1.0, 2.5, {"dist": 2.5}, {})
        one.store([again])  # replaces the episode whole: its arm, which it lacks now, is gone
        one.store([Experience(("run1", 3), 2.5, 3.0, {}, {"arm": "right"})])  # end_arm is there
        assert other.retrieve() == [first, again, Experience(("run1", 3), 2.5, 3.0, {}, {"arm": "right"})]


def test_a_database_store_that_fails_leaves_the_table_as_it_was(tmp_path):
    with DatabaseExperience(tmp_path / "nav.sqlite", "nav") as store:
        store.store(EXPERIENCES[:1])
        with pytest.raises(TypeError):
            store.store([Experience(("run3", 1), 0.0, 1.0, {"dist": 1.0, "grip": object()}, {})])
        assert len(store) == 1
        later = Experience(("run3", 1), 0.0, 1.0, {"dist": 1.0, "grip": 0.5}, {})
        store.store([later])  # its column, added by the failed store, is added again
        assert store.retrieve() == [EXPERIENCES[0], later]


def test_database_keeps_value_types(tmp_path):
    experience = Experience(key=("r", 1), begin_time=0.0, end_time=1.0,
                            begin={"arm": "left", "count": 3, "x": 0.1}, end={"ok": "yes"})
    with DatabaseExperience(tmp_path / "db.sqlite", "typed") as store:
        store.store([experience])
        (retrieved,) = store.retrieve()
    assert retrieved == experience
    assert type(retrieved.begin["count"]) is int
    assert type(retrieved.begin["arm"]) is str


def test_database_holds_several_experiences_in_one_file(tmp_path):
    path = tmp_path / "all.sqlite"
    with DatabaseExperience(path, "a") as a, DatabaseExperience(path, "b") as b:
        a.store(EXPERIENCES[:1])
        b.store(EXPERIENCES[1:])
        assert a.retrieve() == EXPERIENCES[:1]
        assert b.retrieve() == EXPERIENCES[1:]


KILLED_WRITER = textwrap.dedent("""
    import sys
    from roll_learn import DatabaseExperience, Experience
    store = DatabaseExperience(sys.argv[1], "nav")
    print("synchronous", store._connection.execute("PRAGMA synchronous").fetchone()[0], flush=True)
    for batch in range(10000):  # stores of ten rows, as an observer makes them, until killed
        store.store([Experience(key=("killed", i), begin_time=0.0, end_time=float(i),
                                begin={"dist": i / 2, "goal": ("pose", i, 1.5, -0.5)},
                                end={"navigation_time": float(i)})
                     for i in range(batch * 10, batch * 10 + 10)])
        print("stored", batch, flush=True)
""")


def test_database_keeps_every_committed_row_when_the_writer_is_killed_mid_run(tmp_path):
    path = tmp_path / "nav.sqlite"
    env = {**os.environ, "PYTHONPATH": str(Path(roll_learn.__file__).parents[1])}
    writer = subprocess.Popen([sys.executable, "-c", KILLED_WRITER, str(path)],
                              stdout=subprocess.PIPE, text=True, env=env)
    try:
        # WAL and synchronous=NORMAL (1): commits are not synced, and still survive a kill
        assert writer.stdout.readline() == "synchronous 1\n"
        reported = [writer.stdout.readline() for _ in range(30)]
        os.kill(writer.pid, signal.SIGKILL)  # while it goes on storing
        assert writer.wait(timeout=10) == -signal.SIGKILL
    finally:
        writer.kill()
        writer.stdout.close()
    assert reported == [f"stored {batch}\n" for batch in range(30)]
    with DatabaseExperience(path, "nav") as store:
        experiences = store.retrieve()
    # every store reported committed is there, and no store is there in part
    assert len(experiences) >= 300 and len(experiences) % 10 == 0
    assert experiences == [Experience(key=("killed", i), begin_time=0.0, end_time=float(i),
                                      begin={"dist": i / 2, "goal": ("pose", i, 1.5, -0.5)},
                                      end={"navigation_time": float(i)}) for i in range(len(experiences))]


def test_database_in_a_missing_directory_is_a_config_error(tmp_path):
    path = tmp_path / "missing" / "nav.sqlite"
    with pytest.raises(ConfigError) as error:
        DatabaseExperience(path, "nav")
    assert str(error.value) == (f"cannot open experience database {path}: "
                                f"directory {path.parent} does not exist")


def test_database_that_is_a_directory_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="is a directory"):
        DatabaseExperience(tmp_path, "nav")


def test_database_in_a_file_that_is_no_database_is_a_config_error(tmp_path):
    path = tmp_path / "notes.sqlite"
    path.write_text("these are my notes, not a database\n" * 10)
    with pytest.raises(ConfigError) as error:
        DatabaseExperience(path, "nav")
    assert str(error.value) == (f"cannot open experience database {path}: it is a file of another kind, "
                                "not an SQLite database; name another file")
    assert path.read_text() == "these are my notes, not a database\n" * 10


def test_database_in_a_directory_without_write_access_is_a_config_error(tmp_path, monkeypatch):
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda path, mode: (
        not (Path(path) == tmp_path and mode & os.W_OK) and real_access(path, mode)))
    with pytest.raises(ConfigError) as error:
        DatabaseExperience(tmp_path / "nav.sqlite", "nav")
    assert str(error.value) == (f"cannot open experience database {tmp_path / 'nav.sqlite'}: "
                                f"directory {tmp_path} is not writable")


# --- ARFF -----------------------------------------------------------------------------------

NAVIGATION_ARFF = """\
% RoLL experience go2pose_time_model
% end attributes: navigation_time
@relation go2pose_time_model

@attribute dist numeric
@attribute start_phi numeric
@attribute end_phi numeric
@attribute navigation_time numeric

@data
% episode ["run1", 7, 7.0, 19.25]
2.5,0.25,-1.5,12.25
% episode ["run1", 9, 9.0, 13.5]
1.0,0.25,-1.5,4.5
"""


def test_arff_file_is_exactly_weka_format(tmp_path):
    path = tmp_path / "go2pose_time_model.arff"
    with ArffExperience(path, "go2pose_time_model", NAVIGATION_TYPES) as store:
        store.store(EXPERIENCES[:2])
    assert path.read_text() == NAVIGATION_ARFF


def test_arff_file_reads_in_another_arff_parser(tmp_path):
    path = tmp_path / "nav.arff"
    with ArffExperience(path, "go2pose_time_model", NAVIGATION_TYPES) as store:
        store.store(EXPERIENCES)
    data, meta = arff.loadarff(path)
    assert meta.names() == ["dist", "start_phi", "end_phi", "navigation_time"]
    assert meta.types() == ["numeric"] * 4
    assert list(data["navigation_time"]) == [12.25, 4.5, 1.75]


def test_a_rewritten_file_has_the_mode_of_the_files_a_user_makes_and_keeps_its_own(tmp_path):
    """Rewritten through a temporary file, an ARFF file must not end up its owner's alone."""
    path = tmp_path / "nav.arff"
    mask = os.umask(0o022)
    try:
        ArffExperience(path, "nav", NAVIGATION_TYPES).store(EXPERIENCES[:1])
        assert path.stat().st_mode & 0o777 == 0o644
        path.chmod(0o640)
        ArffExperience(path, "nav", NAVIGATION_TYPES).store(EXPERIENCES[1:2])
        assert path.stat().st_mode & 0o777 == 0o640
    finally:
        os.umask(mask)


def test_arff_survives_reopening(tmp_path):
    path = tmp_path / "nav.arff"
    ArffExperience(path, "nav", NAVIGATION_TYPES).store(EXPERIENCES)
    assert ArffExperience(path, "nav", NAVIGATION_TYPES).retrieve() == EXPERIENCES


def test_arff_nominal_values_are_quoted_and_read_back(tmp_path):
    path = tmp_path / "arms.arff"
    types = [("dist", "numeric"), ("arm", ["left arm", "it's right", "both"]),
             ("duration", "numeric")]
    experience = Experience(key=("r", 1), begin_time=0.0, end_time=3.0,
                            begin={"dist": 1.5, "arm": "it's right"}, end={"duration": 3.0})
    with ArffExperience(path, "arms", types) as store:
        store.store([experience])
        assert store.retrieve() == [experience]
    text = path.read_text()
    assert "@attribute arm {'left arm','it\\'s right',both}\n" in text
    assert "1.5,'it\\'s right',3.0\n" in text


def test_arff_missing_value_is_a_question_mark(tmp_path):
    path = tmp_path / "nav.arff"
    experience = Experience(key=("r", 1), begin_time=0.0, end_time=3.0,
                            begin={"dist": 1.5}, end={"navigation_time": 3.0})
    with ArffExperience(path, "nav", NAVIGATION_TYPES) as store:
        store.store([experience])
        assert store.retrieve() == [experience]
    assert path.read_text().endswith("\n1.5,?,?,3.0\n")


def test_arff_refuses_a_variable_without_attribute_type(tmp_path):
    experience = Experience(key=("r", 1), begin_time=0.0, end_time=1.0,
                            begin={"speed": 1.0}, end={"navigation_time": 1.0})
    with pytest.raises(ConfigError, match="variable speed is not among the attribute_types"):
        ArffExperience(tmp_path / "nav.arff", "nav", NAVIGATION_TYPES).store([experience])


def test_arff_refuses_a_value_of_the_wrong_type(tmp_path):
    types = [("arm", ["left", "right"]), ("t", "numeric")]
    store = ArffExperience(tmp_path / "a.arff", "a", types)
    wrong_nominal = Experience(("r", 1), 0.0, 1.0, {"arm": "both"}, {"t": 1.0})
    with pytest.raises(ConfigError, match=r"attribute arm has 'both', not one of .*'left'"):
        store.store([wrong_nominal])
    wrong_number = Experience(("r", 1), 0.0, 1.0, {"arm": "left"}, {"t": "slow"})
    with pytest.raises(ConfigError, match="attribute t is numeric, value 'slow'"):
        store.store([wrong_number])
    assert not (tmp_path / "a.arff").exists()


def test_arff_file_of_other_attributes_is_a_config_error(tmp_path):
    path = tmp_path / "nav.arff"
    ArffExperience(path, "nav", NAVIGATION_TYPES).store(EXPERIENCES)
    with pytest.raises(ConfigError, match=f"ARFF experience file {path} declares"):
        ArffExperience(path, "nav", NAVIGATION_TYPES[:3])


def test_arff_bad_attribute_types_are_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="attribute dist has type 'real'; use 'numeric'"):
        ArffExperience(tmp_path / "a.arff", "a", [("dist", "real")])
    with pytest.raises(ConfigError, match="attribute dist appears twice"):
        ArffExperience(tmp_path / "a.arff", "a", [("dist", "numeric"), ("dist", "numeric")])


def test_arff_in_a_missing_directory_is_a_config_error(tmp_path):
    path = tmp_path / "weka" / "nav.arff"
    with pytest.raises(ConfigError, match=f"cannot open ARFF experience file {path}: directory"):
        ArffExperience(path, "nav", NAVIGATION_TYPES)


# --- the spec's words -----------------------------------------------------------------------

def test_database_experience_opens_the_database_option_in_base_dir(tmp_path):
    with open_experience_class("database_experience", {"database": "navigation.sqlite"},
                               "navigation_time_abstract_exp", tmp_path) as store:
        assert isinstance(store, DatabaseExperience)
        store.store(EXPERIENCES)
    assert (tmp_path / "navigation.sqlite").is_file()


def test_database_experience_defaults_to_a_file_named_after_the_experience(tmp_path):
    with open_experience_class("database_experience", {}, "nav_exp", tmp_path) as store:
        assert store.path == tmp_path / "nav_exp.sqlite"


def test_weka_experience_opens_an_arff_file_named_after_the_experience(tmp_path):
    store = open_experience_class("weka_experience", {"attribute_types": NAVIGATION_TYPES},
                                  "go2pose_time_model", tmp_path)
    assert isinstance(store, ArffExperience)
    assert store.path == tmp_path / "go2pose_time_model.arff"


def test_memory_experience_opens_memory(tmp_path):
    assert isinstance(open_experience_class("memory_experience", {}, "x", tmp_path),
                      MemoryExperience)


def test_unknown_experience_class_names_the_known_ones(tmp_path):
    with pytest.raises(ConfigError) as error:
        open_experience_class("hdf5_experience", {}, "nav", tmp_path)
    assert str(error.value) == ("unknown experience class 'hdf5_experience'; known: csv_experience, "
                                "database_experience, mcap_experience, memory_experience, parquet_experience, "
                                "weka_experience")


def test_unknown_option_names_the_known_ones(tmp_path):
    with pytest.raises(ConfigError, match="database_experience has no option table; "
                                          "its options: database"):
        open_experience_class("database_experience", {"table": "t"}, "nav", tmp_path)


def test_weka_experience_without_attribute_types_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="weka_experience of nav needs attribute_types"):
        open_experience_class("weka_experience", {}, "nav", tmp_path)


def test_users_can_add_an_experience_class(tmp_path, monkeypatch):
    monkeypatch.setitem(EXPERIENCE_CLASSES, "my_experience",
                        lambda options, name, base_dir: MemoryExperience())
    assert isinstance(open_experience_class("my_experience", {}, "x", tmp_path),
                      MemoryExperience)


# --- CSV and MCAP files, and provenance kept by every class --------------------------------

PROVENANCE = Provenance(source="logs/run7.mcap", run="run7", episode=12, time_span=(3.5, 9.25),
                        tasks=(12, 14, 15), experiences=(("nav_exp", "specs/nav.pl", "ab12"),
                                                         ("nav_abstract_exp", "specs/nav.pl", "ab12")))


def traced(task: int) -> Experience:
    return Experience(("run7", task), 3.5, 9.25, {"dist": 2.5, "arm": "left"}, {"duration": 5.75},
                      replace(PROVENANCE, episode=task))


@pytest.mark.parametrize("word, suffix", [("csv_experience", "csv"), ("mcap_experience", "mcap"),
                                          ("database_experience", "sqlite"), ("parquet_experience", "parquet")])
def test_file_classes_round_trip_with_provenance_and_survive_reopening(tmp_path, word, suffix):
    with open_experience_class(word, {}, "nav", tmp_path) as first:
        first.store([traced(12), traced(13)])
        first.store([traced(12)])
    with open_experience_class(word, {}, "nav", tmp_path) as again:
        assert again.retrieve() == [traced(12), traced(13)]
    assert (tmp_path / f"nav.{suffix}").is_file()


texts = st.text(st.characters(blacklist_categories=("Cs",)), max_size=10)
floats = st.floats()  # NaN and infinities too: json writes them as NaN and Infinity
chains = st.lists(st.tuples(texts, texts, texts), max_size=3).map(tuple)
provenances = st.builds(Provenance, texts, texts, st.integers() | texts, st.tuples(floats, floats),
                        st.lists(st.integers() | texts, max_size=4).map(tuple),
                        st.sampled_from([(), PROVENANCE.experiences]) | chains)


@given(st.lists(provenances, min_size=1, max_size=4))
def test_provenance_json_is_the_text_of_asdict_and_reads_back(several):
    for provenance in several:  # chains repeat across them, as they do across an experience's rows
        assert provenance.to_json() == json.dumps(asdict(provenance))
        back = Provenance.from_json(provenance.to_json())
        assert back.to_json() == provenance.to_json()


def test_provenance_with_a_chain_of_lists_is_the_text_of_asdict():
    listed = replace(PROVENANCE, experiences=[list(step) for step in PROVENANCE.experiences])
    assert listed.to_json() == json.dumps(asdict(listed)) == PROVENANCE.to_json()


def test_arff_keeps_provenance_in_its_episode_comments(tmp_path):
    arff = ArffExperience(tmp_path / "nav.arff", "nav", [("dist", "numeric"), ("arm", ["left", "right"]),
                                                         ("duration", "numeric")])
    arff.store([traced(12)])
    assert ArffExperience(tmp_path / "nav.arff", "nav", arff.attributes).retrieve() == [traced(12)]


def test_the_csv_file_reads_as_a_plain_table(tmp_path):
    CsvExperience(tmp_path / "nav.csv", "nav").store([traced(12)])
    header, row = (tmp_path / "nav.csv").read_text().splitlines()[:2]
    assert header == "run,task,episode_begin,episode_end,begin_dist,begin_arm,end_duration,provenance"
    assert row.startswith("run7,12,3.5,9.25,2.5,left,5.75,")


def test_an_mcap_experience_file_is_read_by_the_mcap_library(tmp_path):
    McapExperience(tmp_path / "nav.mcap", "nav").store([traced(12), traced(13)])
    with open(tmp_path / "nav.mcap", "rb") as stream:
        messages = [json.loads(m.data) for _, channel, m in make_reader(stream).iter_messages()]
    assert [m["key"] for m in messages] == [["run7", 12], ["run7", 13]]


def test_a_damaged_csv_file_is_a_config_error(tmp_path):
    (tmp_path / "nav.csv").write_text("run,task,episode_begin,episode_end\nrun7,12\n")
    with pytest.raises(ConfigError, match="cannot read CSV experience file"):
        CsvExperience(tmp_path / "nav.csv", "nav")


# --- column names, earlier databases, files of another kind -----------------------------------

def test_sql_users_name_the_columns_without_quotes_and_time_is_a_variable_like_any(tmp_path):
    timed = Experience(("r", 1), 0.5, 2.0, {"time": 0.5, "select": 1}, {"time": 2.0, "order": "x"})
    with DatabaseExperience(tmp_path / "t.sqlite", "nav") as store:
        store.store([timed])
        assert store.retrieve() == [timed]
    with sqlite3.connect(tmp_path / "t.sqlite") as connection:
        row = connection.execute("SELECT run, task, episode_begin, episode_end, begin_time, end_time, "
                                 "begin_select, end_order FROM nav").fetchone()
    assert row == ("r", 1, 0.5, 2.0, 0.5, 2.0, 1, "x")


def test_variables_that_differ_only_in_case_are_refused_for_sqlite(tmp_path):
    with DatabaseExperience(tmp_path / "t.sqlite", "nav") as store:
        with pytest.raises(ConfigError, match="columns begin_x and begin_X differ only in case"):
            store.store([Experience(("r", 1), 0.0, 1.0, {"x": 1, "X": 2}, {})])


def earlier_database(path):
    """A table as roll wrote it before its columns were renamed."""
    with sqlite3.connect(path) as connection:
        connection.execute('CREATE TABLE nav ("run" TEXT NOT NULL, "task" INTEGER NOT NULL, '
                           '"begin_time" REAL NOT NULL, "end_time" REAL NOT NULL, "begin.time", '
                           '"begin.dist", "end.navigation_time", PRIMARY KEY ("run", "task"))')
        connection.execute("INSERT INTO nav VALUES ('run1', 7, 1.0, 3.5, '12', 2.5, 2.5)")
    connection.close()


def test_a_database_of_an_earlier_roll_is_refused_with_how_to_migrate_it(tmp_path):
    path = tmp_path / "nav.sqlite"
    earlier_database(path)
    with pytest.raises(ConfigError) as refused:
        DatabaseExperience(path, "nav")
    assert str(refused.value) == (
        f"cannot use table nav of experience database {path}: its columns are those of an earlier roll "
        "(begin_time, end_time, begin.VAR, end.VAR); migrate it with: "
        f"python -m roll_learn.experience_classes migrate {path}")


def test_the_migration_command_makes_an_earlier_database_readable(tmp_path):
    path = tmp_path / "nav.sqlite"
    earlier_database(path)
    env = {**os.environ, "PYTHONPATH": str(Path(roll_learn.__file__).parents[1])}
    done = subprocess.run([sys.executable, "-m", "roll_learn.experience_classes", "migrate", str(path)],
                          capture_output=True, text=True, env=env, timeout=60)
    assert (done.returncode, done.stdout) == (0, f"{path}: migrated nav\n")
    with DatabaseExperience(path, "nav") as store:
        assert store.retrieve() == [Experience(("run1", 7), 1.0, 3.5, {"time": "12", "dist": 2.5},
                                               {"navigation_time": 2.5})]


def test_a_table_of_other_columns_is_refused_and_left_as_it_was(tmp_path):
    path = tmp_path / "shared.sqlite"
    with sqlite3.connect(path) as connection:
        connection.execute("CREATE TABLE nav (id INTEGER, note TEXT)")
        connection.execute("INSERT INTO nav VALUES (1, 'mine')")
    connection.close()
    with pytest.raises(ConfigError, match="it holds other data \\(columns id, note\\); name another file or table"):
        DatabaseExperience(path, "nav")
    with sqlite3.connect(path) as connection:
        assert connection.execute("SELECT * FROM nav").fetchall() == [(1, "mine")]
    connection.close()


def test_a_csv_file_of_other_data_is_refused_and_left_as_it_was(tmp_path):
    path = tmp_path / "nav.csv"
    path.write_text("name,score\nada,3\n")
    with pytest.raises(ConfigError, match="it holds other data \\(columns name, score\\)"):
        CsvExperience(path, "nav")
    assert path.read_text() == "name,score\nada,3\n"


def test_a_csv_path_that_is_a_directory_is_refused(tmp_path):
    (tmp_path / "nav.csv").mkdir()
    with pytest.raises(ConfigError, match="nav.csv: it is a directory"):
        open_experience_class("csv_experience", {}, "nav", tmp_path)


def test_a_csv_path_that_is_an_mcap_file_is_refused_and_left_as_it_was(tmp_path):
    McapExperience(tmp_path / "nav.mcap", "nav").store([traced(12)])
    before = (tmp_path / "nav.mcap").read_bytes()
    with pytest.raises(ConfigError, match="cannot read CSV experience file"):
        open_experience_class("csv_experience", {"file": "nav.mcap"}, "nav", tmp_path)
    assert (tmp_path / "nav.mcap").read_bytes() == before


def test_an_mcap_file_of_another_kind_is_refused_and_left_as_it_was(tmp_path):
    from roll_exec.mcap_log import McapEventWriter

    log = tmp_path / "events.mcap"
    writer = McapEventWriter(log, run="run1")
    writer.write_batch([("fluent", 0.0, "door", "open")])
    writer.close()
    before = log.read_bytes()
    with pytest.raises(ConfigError, match="it holds channels /roll/events of another file; name another file"):
        open_experience_class("mcap_experience", {"file": "events.mcap"}, "nav", tmp_path)
    assert log.read_bytes() == before


def test_two_mcap_experiences_in_one_file_are_refused_not_overwritten(tmp_path):
    McapExperience(tmp_path / "shared.mcap", "a").store([traced(12)])
    with pytest.raises(ConfigError, match="channels /experiences/a of another file"):
        McapExperience(tmp_path / "shared.mcap", "b")


def test_an_mcap_log_without_its_summary_is_refused_and_left_as_it_was(tmp_path):
    from roll_exec.mcap_log import McapEventWriter

    log = tmp_path / "events.mcap"
    writer = McapEventWriter(log, run="run1")
    writer.write_batch([("fluent", 0.0, "door", "open")])  # a killed run: its chunk, no summary
    before = log.read_bytes()
    with pytest.raises(ConfigError, match="cannot read MCAP experience file"):
        open_experience_class("mcap_experience", {"file": "events.mcap"}, "nav", tmp_path)
    assert log.read_bytes() == before
    writer.close()


def test_an_experience_store_makes_its_folder_so_a_first_run_needs_none(tmp_path):
    from roll_exec.specs import bundled_spec, load_spec
    from roll_learn.acquisition import ExperienceStore

    load_spec(bundled_spec("navigation_time"))
    folder = tmp_path / "not" / "there"
    store = ExperienceStore(folder)
    store["navigation_time_abstract_exp"].store([navigation("r", 1, 2.0, 4.0)])
    store.close()
    assert sqlite3.connect(folder / "navigation.sqlite").execute(
        "SELECT run, task, begin_dist FROM navigation_time_abstract_exp").fetchall() == [("r", 1, 2.0)]


# --- Parquet: flat columns for pandas ---------------------------------------------------------

def test_parquet_holds_a_pose_as_flat_columns_pandas_reads_and_reads_back_equal(tmp_path):
    import pyarrow.parquet as pq

    rows = [Experience(("run7", task), 3.5, 9.25, {"goal": ("pose", 1.5, -2.0, 0.25 * task), "arm": "left"},
                       {"duration": 5.75 if task else 6, "path": [(0.0, ("pose", 0.0, 0.0, 0.0))]},
                       replace(PROVENANCE, episode=task)) for task in (0, 1)]
    with open_experience_class("parquet_experience", {}, "nav", tmp_path) as store:
        store.store(rows)
    table = pq.read_table(tmp_path / "nav.parquet")
    assert table.column_names == ["run", "task", "episode_begin", "episode_end", "begin_goal_x", "begin_goal_y",
                                  "begin_goal_theta", "begin_arm", "end_duration", "end_path", "provenance"]
    assert table.column("begin_goal_theta").to_pylist() == [0.0, 0.25]
    assert str(table.schema.field("begin_goal_x").type) == "double"  # numbers to compute with
    assert table.column("end_path").to_pylist()[0] == '[{"functor": "-", "args": [0.0, {"functor": "pose", ' \
                                                       '"args": [0.0, 0.0, 0.0]}]}]'  # a series stays JSON
    with open_experience_class("parquet_experience", {}, "nav", tmp_path) as again:
        back = again.retrieve()
    assert back == rows and type(back[0].end["duration"]) is int  # 6 beside 5.75 reads back an integer


def test_a_parquet_file_roll_did_not_write_is_refused_not_replaced(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    pq.write_table(pa.table({"x": [1, 2]}), tmp_path / "sales.parquet")
    with pytest.raises(ConfigError, match="sales.parquet: it is a Parquet file roll did not write"):
        open_experience_class("parquet_experience", {"file": "sales.parquet"}, "nav", tmp_path)
    assert pq.read_table(tmp_path / "sales.parquet").column_names == ["x"]


_SHARED_LOCK_PROBE = """
import fcntl, sys
with open(sys.argv[1], "rb+") as stream:
    try:  # SQLite's shared lock bytes: free only when no connection of any process holds the file
        fcntl.lockf(stream, fcntl.LOCK_EX | fcntl.LOCK_NB, 510, 0x40000002)
        print("free")
    except OSError:
        print("held")
"""


def test_opening_a_second_table_of_a_file_keeps_the_locks_of_the_first(tmp_path):
    # many processes write one file (roll observe --workers): a process whose locks were dropped
    # lets another remove the WAL it still writes to, and its rows are lost or the file malformed
    path = tmp_path / "rows.sqlite"
    first = DatabaseExperience(path, "navigation_rows")
    first.store(EXPERIENCES)
    second = DatabaseExperience(path, "grip_rows")
    probe = subprocess.run([sys.executable, "-c", _SHARED_LOCK_PROBE, str(path)], capture_output=True, text=True,
                           check=True)
    assert probe.stdout.strip() == "held"
    first.close()
    second.close()
