"""Specs loaded from Python: mistakes refused with file and line, the running plan unharmed."""

from __future__ import annotations

import pytest

from roll_exec import EventLog, Executor, routine, sleep
from roll_exec.prolog import PrologEventStore, query_once
from roll_exec.specs import SpecError, bundled_spec, load_spec

GOOD = """\
raw_experience(wait_exp,
    anonymous_automaton([ rpl(routine_execution(wait)),
                          begin([ t = time ]), end([ t = time ]) ]),
    []).
"""

UNDEFINED = """\
raw_experience(wait_exp,
    anonymous_automaton([ rpl(routine_execution(wait)),
                          begin([ t = time ]), end([ t = time ]) ]),
    []).

abstract_experience(wait_abstract_exp,
    parent_experience(wait_exp),
    with_binding([ d = var(t, end) - start ],
        anonymous_automaton([ end([ duration = d ]) ])),
    [ experience_class(memory_experience, []) ]).
"""


@routine
async def wait(seconds: float) -> None:
    await sleep(seconds)


def test_the_bundled_navigation_spec_defines_the_papers_three_parts() -> None:
    names = load_spec(bundled_spec("navigation_time"))
    assert names == ["navigation_time_exp", "navigation_time_abstract_exp", "go2pose_time_model"]


def test_an_undefined_variable_is_refused_with_file_line_and_what_to_write(tmp_path) -> None:
    spec = tmp_path / "wait.pl"
    spec.write_text(UNDEFINED)
    with pytest.raises(SpecError) as refused:
        load_spec(spec)
    (mistake,) = refused.value.mistakes
    assert (mistake.file, mistake.line) == (str(spec), 8)
    assert "undefined variable start" in mistake.message and "bind it before d" in mistake.message


def test_a_syntax_error_names_its_line(tmp_path) -> None:
    spec = tmp_path / "broken.pl"
    spec.write_text(GOOD + "\nraw_experience(other_exp,\n    anonymous_automaton([ rpl(routine_execution(x)) ]\n    []).\n")
    with pytest.raises(SpecError) as refused:
        load_spec(spec)
    assert refused.value.mistakes[0].line == 8 and "syntax error" in refused.value.mistakes[0].message


def test_a_refused_spec_leaves_the_running_plan_and_the_loaded_specs_alone(tmp_path) -> None:
    good, bad = tmp_path / "wait.pl", tmp_path / "wait_typo.pl"
    good.write_text(GOOD)
    bad.write_text(GOOD.replace("routine_execution(wait)", "routine_exec(wait)").replace("wait_exp", "typo_exp"))
    load_spec(good)
    executor = Executor(tick=0.1, events=EventLog([PrologEventStore("specs_run")]))
    refusals = []

    async def plan() -> None:
        await wait(0.5)
        try:
            load_spec(bad)
        except SpecError as error:
            refusals.append(str(error))
        await wait(0.3)

    executor.run(plan())
    assert refusals == [f"{bad}:2: unknown anchor routine_exec(wait): write rpl(routine_execution(Name)), "
                        "rpl(goal_achievement(Goal)) or rpl(tagged(Tag)), or navigate from one with "
                        "child(Anchor, Name), subtask(Anchor, N), descendant(Anchor, Name) or parent(Anchor)"]
    answer = query_once("findall(_T0-_T1, roll_automata:episode(specs_run, wait_exp, "
                        "episode(_, _T0, _T1, _, _, _)), Spans)")
    assert answer["Spans"] == [(0.0, 0.5), (0.5, pytest.approx(0.8))]
