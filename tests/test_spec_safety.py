"""A spec stays inside its output folder, cannot stop the robot, and cannot crash the process."""

from __future__ import annotations

import logging
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

import roll_learn
from roll_exec import EventLog, Executor, pursue, routine, sleep
from roll_exec.prolog import PrologEventStore, query_once
from roll_exec.specs import MAX_TERM_DEPTH, SpecError, load_spec, too_deep_line
from roll_learn import ConfigError, open_experience_class
from roll_learn.acquisition import FAILURES_KEPT, ExperienceStore, Observer, acquire_experiences

def raw(name: str) -> str:
    """A raw experience of every run of safety_move: its time at the begin and at the end."""
    return f"""\
raw_experience({name},
    anonymous_automaton([ rpl(routine_execution(safety_move)), begin([ t = time ]), end([ u = time ]) ]),
    []).
"""


def abstract(name: str, begin: str, class_term: str = "experience_class(memory_experience, [])",
             parent: str | None = None) -> str:
    return f"""\
abstract_experience({name},
    parent_experience({parent or name.strip("'") + "_raw"}),
    with_binding([], anonymous_automaton([ begin([ {begin} ]), end([ took = var(u, end) - var(t, begin) ]) ])),
    [ {class_term} ]).
"""


def refused(tmp_path: Path, text: str) -> list[str]:
    spec = tmp_path / "spec.pl"
    spec.write_text(text)
    with pytest.raises(SpecError) as error:
        load_spec(spec)
    return [f"{Path(m.file).name}:{m.line}: {m.message}" for m in error.value.mistakes]


# --- files a spec names stay inside the output folder ----------------------------------------

INSIDE = "files stay inside the output folder"


def test_an_absolute_database_path_is_refused_at_load_with_its_line(tmp_path):
    text = raw("safety_abs_exp_raw") + abstract("safety_abs_exp", "a = var(t, begin)",
                          "experience_class(database_experience, [database('/abs/path.sqlite')])")
    assert refused(tmp_path, text) == [
        f"spec.pl:7: database('/abs/path.sqlite') names an absolute path; {INSIDE}: write a relative name "
        "such as 'navigation.sqlite' or 'experiences/navigation.csv'"]


def test_an_experience_whose_name_leaves_the_folder_is_refused_at_load(tmp_path):
    text = raw("x_raw") + abstract("'../../x'", "a = var(t, begin)", "experience_class(database_experience, [])",
                                  parent="x_raw")
    assert refused(tmp_path, text) == [
        f"spec.pl:4: the name '../../x' makes the file of database_experience, which goes up with ..; {INSIDE}: "
        "name the experience without / and .. (e.g. navigation_exp), or name its file with database('navigation.sqlite')"]


def test_a_csv_file_outside_the_folder_is_refused_at_load(tmp_path):
    text = raw("safety_csv_exp_raw") + abstract("safety_csv_exp", "a = var(t, begin)",
                          "experience_class(csv_experience, [file('out/../../elsewhere.csv')])")
    (message,) = refused(tmp_path, text)
    assert message.startswith(f"spec.pl:7: file('out/../../elsewhere.csv') goes up with ..; {INSIDE}")


def test_a_name_that_makes_no_file_is_harmless_for_a_class_in_memory(tmp_path):
    spec = tmp_path / "spec.pl"
    spec.write_text(raw("memory_only_raw") + abstract("'../memory_only'", "a = var(t, begin)", parent="memory_only_raw"))
    assert load_spec(spec) == ["memory_only_raw", "../memory_only"]


@pytest.mark.parametrize("word, option, file", [
    ("database_experience", "database", "/tmp/elsewhere.sqlite"),
    ("csv_experience", "file", "../elsewhere.csv"),
    ("mcap_experience", "file", "a/../../elsewhere.mcap"),
])
def test_the_classes_refuse_the_same_when_python_opens_them(tmp_path, word, option, file):
    out = tmp_path / "out"
    out.mkdir()
    with pytest.raises(ConfigError, match="write a file name inside the output folder"):
        open_experience_class(word, {option: file}, "nav", out)
    with pytest.raises(ConfigError, match="leaves the output folder through .."):
        open_experience_class(word, {}, "../nav", out)
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["out"]


def test_a_symbolic_link_out_of_the_folder_counts_as_leaving_it(tmp_path):
    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    out.mkdir()
    elsewhere.mkdir()
    (out / "link").symlink_to(elsewhere)
    with pytest.raises(ConfigError, match="leads outside the output folder .* through a symbolic link"):
        open_experience_class("csv_experience", {"file": "link/nav.csv"}, "nav", out)
    assert list(elsewhere.iterdir()) == []


def test_a_file_in_a_subfolder_of_the_output_folder_is_fine(tmp_path):
    (tmp_path / "experiences").mkdir()
    with open_experience_class("csv_experience", {"file": "experiences/nav.csv"}, "nav", tmp_path) as store:
        assert store.path == tmp_path / "experiences" / "nav.csv"


# --- evaluating a spec has bounds ------------------------------------------------------------

@routine
async def safety_move() -> None:
    await sleep(0.5)


def observe_moves(tmp_path: Path, run: str, raw_experience: str, moves: int = 3) -> Observer:
    executor = Executor(tick=0.1, events=EventLog([PrologEventStore(run)]))
    observer = Observer(run, [raw_experience], ExperienceStore(tmp_path))

    async def plan() -> None:
        for _ in range(moves):
            await safety_move()

    executor.run(pursue(acquire_experiences(observer, period=0.2), plan()))
    return observer


def test_an_abstraction_with_a_huge_number_fails_its_episodes_and_observing_goes_on(tmp_path):
    spec = tmp_path / "big.pl"
    spec.write_text(raw("safety_big_exp_raw") + abstract("safety_big_exp", "dist = 7 ^ (10 ^ 9)")
                    + abstract("safety_fine_exp", "a = var(t, begin)", parent="safety_big_exp_raw"))
    load_spec(spec)
    started = time.monotonic()
    observer = observe_moves(tmp_path, "safety_big", "safety_big_exp_raw")
    took = time.monotonic() - started
    counts = observer.counts["safety_big_exp_raw"]
    assert counts.kept == 3
    assert counts.stored == {"safety_big_exp": 0, "safety_fine_exp": 3}
    assert [(experience, task) for experience, task, _ in counts.failures] == [
        ("safety_big_exp", task) for task in sorted(task for _, task, _ in counts.failures)]
    assert len(counts.failures) == 3
    assert all("computing safety_big_exp went beyond its limit of 256 MB of stack" in reason
               for _, _, reason in counts.failures)
    assert took < 20, "each episode stops at the bound (computing the number takes 20 s an episode)"


@pytest.mark.parametrize("limit", [3, 40, 120])  # before any output, and inside one
def test_an_abstraction_over_its_inference_limit_fails_with_that_reason(tmp_path, limit):
    spec = tmp_path / "steps.pl"
    expression = " + ".join(["var(t, begin) * 2"] * 40)  # an output that takes many inferences
    spec.write_text(raw(f"safety_steps{limit}_exp_raw") + abstract(f"safety_steps{limit}_exp", f"a = {expression}"))
    load_spec(spec)
    old = query_once("roll_abstraction:evaluation_limit(inferences, L)")["L"]
    query_once("roll_abstraction:set_evaluation_limit(inferences, L)", {"L": limit})
    try:
        observer = observe_moves(tmp_path, f"safety_steps{limit}", f"safety_steps{limit}_exp_raw", moves=1)
    finally:
        query_once("roll_abstraction:set_evaluation_limit(inferences, L)", {"L": old})
    ((experience, _, reason),) = observer.counts[f"safety_steps{limit}_exp_raw"].failures
    assert experience == f"safety_steps{limit}_exp"
    assert reason == (f"computing safety_steps{limit}_exp went beyond its limit of {limit} inferences: simplify the "
                      "abstraction, or raise the bound with roll_abstraction:set_evaluation_limit(inferences, Limit)")


def test_an_abstraction_over_its_time_limit_fails_with_that_reason(tmp_path):
    spec = tmp_path / "slow.pl"
    slow = "a = 7 ^ (10 ^ 7) mod 10 + 3 ^ (10 ^ 7) mod 10"  # under the stack bound, but each power takes a while
    spec.write_text(raw("safety_slow_exp_raw") + abstract("safety_slow_exp", slow))
    load_spec(spec)
    old = query_once("roll_abstraction:evaluation_limit(seconds, L)")["L"]
    query_once("roll_abstraction:set_evaluation_limit(seconds, 0.001)")
    try:
        observer = observe_moves(tmp_path, "safety_slow", "safety_slow_exp_raw", moves=1)
    finally:
        query_once("roll_abstraction:set_evaluation_limit(seconds, L)", {"L": old})
    ((_, _, reason),) = observer.counts["safety_slow_exp_raw"].failures
    assert reason.startswith("computing safety_slow_exp went beyond its limit of 0.001 s")


# --- reading a spec cannot crash the process -------------------------------------------------

DEEP_LOADER = """
import sys
from roll_exec.specs import SpecError, load_spec
try:
    load_spec(sys.argv[1])
except SpecError as error:
    print(error)
print("still here")
"""


@pytest.mark.parametrize("deep", [
    "f(" * 15000 + "time" + ")" * 15000,                 # brackets: Prolog's reader recurses in C
    "[" * 15000 + "]" * 15000,
    " - ".join(["var(t, begin)"] * 15000),              # an operator chain: read flat, nested deep
])
def test_a_term_nested_15000_deep_is_refused_with_its_line_and_the_process_lives(tmp_path, deep):
    spec = tmp_path / "deep.pl"
    spec.write_text(raw("safety_deep_exp_raw") + "\n" + abstract("safety_deep_exp", f"a = {deep}"))
    env = {**os.environ, "PYTHONPATH": str(Path(roll_learn.__file__).parents[1])}
    done = subprocess.run([sys.executable, "-c", DEEP_LOADER, str(spec)], capture_output=True, text=True,
                          env=env, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    # the line of the bracket too deep, or where the term nested too deep by operators begins
    line = 7 if deep.startswith(("f(", "[")) else 5
    assert done.stdout == (f"{spec}:{line}: a term nested more than {MAX_TERM_DEPTH} deep: write it flat, "
                           "e.g. bind the parts of a long expression to names in with_binding([...])\nstill here\n")


def test_brackets_in_quotes_and_comments_do_not_count_as_nesting():
    text = "a.\n% ((((\n/* (((( */ '((((' \"((((\" 0'( f((x)).\n"
    assert too_deep_line(text, limit=2) is None
    assert too_deep_line(text + "g(((y))).\n", limit=2) == 4


def test_a_spec_nested_as_deep_as_real_ones_loads(tmp_path):
    spec = tmp_path / "nested.pl"
    nested = "(" * 40 + "var(t, begin)" + " + 1)" * 40
    spec.write_text(raw("safety_nested_exp_raw") + abstract("safety_nested_exp", f"a = {nested}"))
    assert load_spec(spec) == ["safety_nested_exp_raw", "safety_nested_exp"]


def test_an_abstraction_failing_on_every_episode_counts_them_all_and_keeps_the_first(tmp_path, caplog):
    """A run of hours whose abstraction fails on every episode must not hold every failure,
    nor log it: they are counted, the first FAILURES_KEPT kept with the reason, and the reason
    logged once, naming the spec's file and line, the output and what went wrong."""
    spec = tmp_path / "zero.pl"
    spec.write_text(raw("safety_zero_exp_raw") + abstract("safety_zero_exp", "q = (var(t, begin) + 1) / 0"))
    load_spec(spec)
    moves = FAILURES_KEPT + 5
    with caplog.at_level(logging.WARNING, logger="roll_learn.acquisition"):
        observer = observe_moves(tmp_path, "safety_zero", "safety_zero_exp_raw", moves=moves)
    (warning,) = [record.getMessage() for record in caplog.records if "left out" in record.getMessage()]
    assert warning.startswith(f"{spec}:4: safety_zero_exp: episode ")
    assert "computing q (begin data): a division by zero" in warning
    counts = observer.counts["safety_zero_exp_raw"]
    assert counts.kept == moves
    assert counts.stored == {"safety_zero_exp": 0}
    assert counts.failed == moves
    assert len(counts.failures) == FAILURES_KEPT
    tasks = [task for _, task, _ in counts.failures]
    assert tasks == sorted(tasks), "the first failures, in the order they came"
    assert all(reason == "computing q (begin data): a division by zero" for _, _, reason in counts.failures)


def test_an_experience_whose_recognition_throws_stops_the_observer_saying_why_and_loses_no_other_rows(tmp_path):
    """The rows of all experiences come in one bridge call: one experience's error must not
    take the others' rows of that batch with it, and the error names the spec and experience."""
    spec = tmp_path / "edit.pl"
    spec.write_text(raw("safety_kept_raw") + abstract("safety_kept_exp", "a = var(t, begin)", parent="safety_kept_raw")
                    + """\
raw_experience(safety_edit_raw,
    anonymous_automaton([ rpl(routine_execution(safety_move)), begin([ t = time ]), end([ u = time ]) ]),
    [ experience_handling([ recorded(u) -> keep([ add(bad = 1 / (var(u, end) - var(u, end))) ]) ]) ]).
""")
    load_spec(spec)
    executor = Executor(tick=0.1, events=EventLog([PrologEventStore("safety_edit")]))
    observer = Observer("safety_edit", ["safety_edit_raw", "safety_kept_raw"], ExperienceStore(tmp_path))

    async def plan() -> None:
        await safety_move()
        await sleep(1.0)  # the episode is found by a collect while the plan runs

    with pytest.raises(roll_learn.RollError) as raised:
        executor.run(pursue(acquire_experiences(observer, period=0.2), plan()))
    assert str(raised.value).startswith(f"{spec}:8: safety_edit_raw: recognising its episodes stopped: ")
    assert "zero_divisor" in str(raised.value)
    assert observer.counts["safety_kept_raw"].stored == {"safety_kept_exp": 1}
    assert len(observer.store["safety_kept_exp"].retrieve()) == 1
