"""One codec of values: series, compounds and the other values survive every experience class."""

import csv
import io
import json
import math
import sqlite3

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader

from roll_exec.values import NotDecodable, from_cell, from_json, json_text, to_cell, to_json, to_text
from roll_learn import ArffExperience, ConfigError, Experience, open_experience_class

# Values as the bridge hands them to Python: a compound is a tuple whose first element is its
# functor; a pair T-V (a sample of a during series) a tuple whose first element is a number.
texts = st.text(st.characters(blacklist_categories=("Cs",)), max_size=12)
scalars = st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | texts
functors = texts.filter(lambda name: name != "-")


def nested(children):
    compounds = st.builds(lambda functor, args: (functor, *args), functors, st.lists(children, max_size=3))
    pairs = st.tuples(st.floats(allow_nan=False) | st.integers(), children)
    return st.lists(children, max_size=4) | compounds | pairs | st.lists(pairs, max_size=4)


values = st.recursive(scalars, nested, max_leaves=12)
data_values = values.filter(lambda value: value is not None)  # a missing variable is no value
names = st.from_regex(r"[a-z][a-z0-9_]{0,8}", fullmatch=True)
data = st.dictionaries(names, data_values, max_size=4)

SERIES = [(0.0, 1.5), (0.25, ("pose", 1.0, 2.0, 0.5)), (0.5, [1, "left", True])]


def same(a, b):
    """Equal, and of the same types throughout (1 == 1.0 == True in Python)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    return a == b


@given(values)
def test_json_form_reads_back_the_same_value(value):
    assert same(from_json(json.loads(json.dumps(to_json(value)))), value)


@given(values)
def test_a_sqlite_cell_reads_back_the_same_value(value):
    with sqlite3.connect(":memory:") as connection:
        connection.execute("CREATE TABLE t (v)")
        connection.execute("INSERT INTO t VALUES (?)", (to_cell(value),))
        (cell,), = connection.execute("SELECT v FROM t")
    assert same(from_cell(cell), value)


@given(values, texts)
def test_a_csv_field_reads_back_the_same_value(value, neighbour):
    written = io.StringIO(newline="")
    csv.writer(written).writerow([to_text(value), to_text(neighbour)])
    (row,) = list(csv.reader(io.StringIO(written.getvalue(), newline="")))
    assert same(from_cell(row[0]), value)
    assert same(from_cell(row[1]), neighbour)


def test_cells_stay_plain_where_a_table_reader_expects_them():
    assert [to_cell(v) for v in (2.5, 3, "left", None)] == [2.5, 3, "left", None]
    assert [to_text(v) for v in (2.5, 3, "left", None, "")] == ["2.5", "3", "left", "", '""']
    assert to_cell("12") == '"12"'  # a string that would read as a number says it is a string
    assert to_cell(True) == "true"
    assert json.loads(to_cell(SERIES)) == [
        {"functor": "-", "args": [0.0, 1.5]},
        {"functor": "-", "args": [0.25, {"functor": "pose", "args": [1.0, 2.0, 0.5]}]},
        {"functor": "-", "args": [0.5, [1, "left", True]]}]


any_values = st.recursive(scalars | st.floats(), nested, max_leaves=12)  # NaN and infinities too


def in_int64(value):
    return -2**63 <= value < 2**63


@given(any_values)
def test_cells_and_fields_are_numbers_strings_or_the_text_json_dumps_writes(value):
    cell, text = to_cell(value), to_text(value)
    if value is None:
        assert (cell, text) == (None, "")
    elif type(value) is str:
        assert cell == text and text in (value, json.dumps(value))
    else:
        assert text == json.dumps(to_json(value))  # byte for byte: the stored text is unchanged
        number = type(value) is float and not math.isnan(value) or type(value) is int and in_int64(value)
        assert same(cell, value) if number else cell == text
    assert json_text(to_json(value)) == json.dumps(to_json(value))


JSON_WORDS = ["true", "false", "null", "NaN", "Infinity", "-Infinity"]
json_numbers = st.from_regex(r"-?(0|[1-9][0-9]*)(\.[0-9]+)?([eE][+-]?[0-9]+)?", fullmatch=True)
json_openings = st.sampled_from('[{"').flatmap(lambda first: texts.map(lambda rest: first + rest))


@given(json_numbers | st.sampled_from(JSON_WORDS) | json_openings)
def test_a_string_that_reads_as_json_is_stored_as_a_json_string(text):
    assert to_cell(text) == to_text(text) == json.dumps(text)
    assert same(from_cell(to_cell(text)), text)


@given(texts.filter(lambda text: text and text[0] not in '-0123456789[{"' and text not in JSON_WORDS))
def test_a_string_that_cannot_read_as_json_is_stored_as_it_is(text):
    assert to_cell(text) == to_text(text) == text


def test_numpy_scalars_are_stored_as_the_python_values_they_stand_for():
    import numpy as np

    stored = [from_cell(to_cell(v)) for v in (np.int64(3), np.float32(0.5), np.bool_(True))]
    assert same(stored, [3, 0.5, True])
    assert same([from_cell(to_text(v)) for v in (np.int64(3), np.float64(2.5))], [3, 2.5])


def test_nan_survives_a_table_though_sqlite_would_store_it_as_null():
    assert math.isnan(from_cell(to_cell(math.nan)))
    assert math.isnan(from_cell(to_text(math.nan)))


def test_text_that_starts_as_json_but_is_none_is_refused_with_what_it_is():
    with pytest.raises(NotDecodable, match="starts as JSON"):
        from_cell("[1, 2")


# --- every experience class ------------------------------------------------------------------

CLASSES = [("memory_experience", ""), ("database_experience", "sqlite"), ("csv_experience", "csv"),
           ("mcap_experience", "mcap"), ("parquet_experience", "parquet")]


@pytest.mark.parametrize("word, suffix", CLASSES)
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(begin=data, end=data)
def test_every_class_reads_back_what_it_stored(tmp_path, word, suffix, begin, end):
    experience = Experience(("run1", 4), 0.5, 2.0, begin, end)
    for old in tmp_path.iterdir():  # hypothesis reuses the test's folder
        old.unlink()
    with open_experience_class(word, {}, "exp", tmp_path) as store:
        store.store([experience])
        (back,) = store.retrieve()
    assert same(back.begin, begin) and same(back.end, end)
    if suffix:
        with open_experience_class(word, {}, "exp", tmp_path) as reopened:
            (again,) = reopened.retrieve()
        assert same(again.begin, begin) and same(again.end, end)


@pytest.mark.parametrize("word, suffix", CLASSES[1:])
def test_a_during_series_is_stored_by_every_file_class(tmp_path, word, suffix):
    experience = Experience(("run1", 4), 0.5, 2.0, {"goal": ("pose", 3.0, 4.0, 0.0)}, {"path": SERIES})
    with open_experience_class(word, {}, "exp", tmp_path) as store:
        store.store([experience])
    with open_experience_class(word, {}, "exp", tmp_path) as reopened:
        assert reopened.retrieve() == [experience]


def test_sql_reads_a_series_with_the_json_functions(tmp_path):
    experience = Experience(("run1", 4), 0.5, 2.0, {}, {"path": SERIES})
    with open_experience_class("database_experience", {}, "exp", tmp_path) as store:
        store.store([experience])
    with sqlite3.connect(tmp_path / "exp.sqlite") as connection:
        times = connection.execute(
            "SELECT json_extract(value, '$.args[0]') FROM exp, json_each(exp.end_path)").fetchall()
    assert times == [(0.0,), (0.25,), (0.5,)]


def test_the_csv_file_holds_json_where_python_wrote_a_repr(tmp_path):
    experience = Experience(("run1", 4), 0.5, 2.0, {"goal": ("pose", 3.0, 4.0, 0.0)}, {})
    with open_experience_class("csv_experience", {}, "exp", tmp_path) as store:
        store.store([experience])
    with open(tmp_path / "exp.csv", newline="", encoding="utf-8") as stream:
        (row,) = list(csv.DictReader(stream))
    assert json.loads(row["begin_goal"]) == {"functor": "pose", "args": [3.0, 4.0, 0.0]}


def test_the_mcap_file_holds_a_compound_in_its_json_form(tmp_path):
    experience = Experience(("run1", 4), 0.5, 2.0, {"goal": ("pose", 3.0, 4.0, 0.0)}, {})
    with open_experience_class("mcap_experience", {}, "exp", tmp_path) as store:
        store.store([experience])
    with open(tmp_path / "exp.mcap", "rb") as stream:
        ((_, _, message),) = list(make_reader(stream).iter_messages())
    assert json.loads(message.data)["begin"]["goal"] == {"functor": "pose", "args": [3.0, 4.0, 0.0]}


def test_arff_string_attributes_carry_series_and_compounds(tmp_path):
    types = [("goal", "string"), ("path", "string"), ("dist", "numeric")]
    experience = Experience(("run1", 4), 0.5, 2.0, {"goal": ("pose", 3.0, 4.0, 0.0), "dist": 5.0},
                            {"path": SERIES})
    ArffExperience(tmp_path / "exp.arff", "exp", types).store([experience])
    assert ArffExperience(tmp_path / "exp.arff", "exp", types).retrieve() == [experience]


def test_arff_refuses_a_series_in_a_numeric_attribute_with_what_to_write(tmp_path):
    experience = Experience(("run1", 4), 0.5, 2.0, {}, {"path": SERIES})
    with pytest.raises(ConfigError, match="path is numeric.*declare it path-string"):
        ArffExperience(tmp_path / "exp.arff", "exp", [("path", "numeric")]).store([experience])


# --- a series observed live, stored in SQLite, read back ------------------------------------

SERIES_SPEC = """\
raw_experience(values_walk_exp,
    anonymous_automaton([ rpl(routine_execution(values_walk)),
                          begin([ goal = arg(this, goal) ]),
                          during([ path = on_change(fluent(values_pose)) ]) ]),
    []).

abstract_experience(values_walk_abstract_exp,
    parent_experience(values_walk_exp),
    with_binding([], anonymous_automaton([ begin([ goal = var(goal, begin) ]),
                                           end([ path = var(path, during), steps = series_length(var(path, during)) ]) ])),
    [ experience_class(database_experience, [database('walks.sqlite')]) ]).
"""


def test_a_during_series_observed_live_is_stored_in_sqlite_and_read_back_equal(tmp_path):
    from roll_exec import EventLog, Executor, pursue, routine, sleep
    from roll_exec.prolog import PrologEventStore
    from roll_exec.specs import load_spec
    from roll_learn.acquisition import ExperienceStore, Observer, acquire_experiences

    spec = tmp_path / "walk.pl"
    spec.write_text(SERIES_SPEC)
    load_spec(spec)
    executor = Executor(tick=0.1, events=EventLog([PrologEventStore("values_walk")]))
    executor.fluent("values_pose", ("pose", 0.0, 0.0, 0.0))

    @routine
    async def values_walk(goal: tuple) -> None:
        for step in range(1, 4):
            await sleep(0.2)
            executor.fluents["values_pose"].set(("pose", step * 0.5, 0.0, 0.0))

    observer = Observer("values_walk", ["values_walk_exp"], ExperienceStore(tmp_path))
    executor.run(pursue(acquire_experiences(observer, period=0.5), values_walk(("pose", 1.5, 0.0, 0.0))))
    observer.store.close()
    with open_experience_class("database_experience", {"database": "walks.sqlite"}, "values_walk_abstract_exp",
                               tmp_path) as stored:
        (experience,) = stored.retrieve()
    assert experience.begin == {"goal": ("pose", 1.5, 0.0, 0.0)}
    path = experience.end["path"]
    assert [sample[1] for sample in path] == [("pose", x, 0.0, 0.0) for x in (0.0, 0.5, 1.0, 1.5)]
    assert all(type(sample) is tuple and type(sample[0]) is float for sample in path)
    assert experience.end["steps"] == 4
