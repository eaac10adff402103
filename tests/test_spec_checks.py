"""`check_specs`: what Python knows and a spec gets wrong, each mistake with the spec's file, the
line its term begins on, and what to write instead; `learn` and an observer refuse with the same
lines before they start."""

from __future__ import annotations

from pathlib import Path

import pytest
from sklearn.linear_model import LinearRegression

from roll_exec import Executor
from roll_exec.prolog import query_once
from roll_exec.specs import bundled_spec
from roll_learn import EXPERIENCE_CLASSES, LEARNING_SYSTEMS, ConfigError, register_learning_system
from roll_learn.acquisition import ExperienceStore, Observer
from roll_learn.experience import Experience
from roll_learn.model_files import ModelHistory
from roll_learn.problem_classes import PROBLEM_CLASSES, register_problem_class
from roll_learn.problems import learn
from roll_learn.spec_checks import check_specs

EXPERIENCES = """\
raw_experience(reach_exp,
    anonymous_automaton([ rpl(routine_execution(reach)),
        begin([ t = time, distance = arg(this, distance), arm = arg(this, arm) ]),
        end([ t = time ]) ]),
    []).

abstract_experience(reach_abstract_exp,
    parent_experience(reach_exp),
    anonymous_automaton([ begin([ distance = var(distance, begin), arm = var(arm, begin) ]),
                          end([ time = var(t, end) - var(t, begin) ]) ]),
    [ experience_class(memory_experience, []) ]).
"""

# line 1 of the text: its learning problem begins there
PROBLEM = """\
learning_problem(function(model(reach, time)),
    use_experience(parent_experience(reach_abstract_exp),
        anonymous_automaton([ begin([ distance = var(distance, begin), arm = var(arm, begin) ]),
                              end([ time = var(time, end) ]) ]),
        [ experience_class(memory_experience, []) ]),
    learning_system(regression_tree, []),
    input_conversion(generate(in_experience(reach_exp))),
    output_conversion(time)).
"""


@pytest.fixture()
def files(tmp_path):
    """Writes spec texts to files, the experiences first; unloads them after the test."""
    written: list[Path] = []

    def write(*texts: str) -> list[Path]:
        for text in [EXPERIENCES, *texts]:
            written.append(tmp_path / f"spec{len(written)}.pl")
            written[-1].write_text(text)
        return list(written)

    yield write
    for file in written:  # other tests define these names again
        query_once("roll_spec:unload_spec_file(F)", {"F": str(file)})


def test_the_specs_roll_ships_have_no_mistake() -> None:
    specs = sorted(bundled_spec("navigation_time").parent.glob("*.pl"))
    assert len(specs) >= 5 and check_specs(specs) == []


def test_a_learning_system_no_one_registered_names_the_problem_and_the_systems(files) -> None:
    spec_files = files(PROBLEM.replace("learning_system(regression_tree, [])", "learning_system(regresion_tree, [])"))
    spec = spec_files[1]
    assert check_specs(spec_files) == [
        f"{spec}:1: learning problem reach_time_model: no learning system regresion_tree is registered; write "
        "learning_system(System, Options) with System one of classification_tree, majority_class, mean, model_tree, "
        "neural_network, neural_network_classifier, regression_tree instead "
        "(roll_learn.register_learning_system adds one)"]


def test_a_system_a_user_registers_is_one_a_spec_may_name(files) -> None:
    spec_files = files("% a user's system\n" + PROBLEM.replace("regression_tree", "straight_line"))
    assert check_specs(spec_files)[0].startswith(f"{spec_files[1]}:2: learning problem reach_time_model: "
                                                 "no learning system straight_line is registered")
    register_learning_system("straight_line", LinearRegression, inputs=["numeric"])
    try:
        assert check_specs(spec_files) == []
    finally:
        del LEARNING_SYSTEMS["straight_line"]


def test_an_option_the_learning_system_lacks_is_named_with_its_options(files) -> None:
    spec_files = files(PROBLEM.replace("learning_system(regression_tree, [])",
                                       "learning_system(regression_tree, [min_leaf(3)])")
                       + PROBLEM.replace("model(reach, time)", "model(reach, average)")
                       .replace("learning_system(regression_tree, [])", "learning_system(mean, [strategy(median)])"))
    first, second = check_specs(spec_files)
    assert first.startswith(f"{spec_files[1]}:1: learning problem reach_time_model: learning system regression_tree "
                            "has no option min_leaf; write options among ccp_alpha, criterion, max_depth, ")
    assert first.endswith(" instead") and "min_samples_leaf" in first
    assert second == (f"{spec_files[1]}:9: learning problem reach_average_model: learning system mean has no option "
                      "strategy; write learning_system(mean, []) instead: it takes none")


def test_a_problem_class_prolog_knows_but_python_does_not_is_named(files) -> None:
    register_problem_class("budget", 1, lambda function, features: 0.0)
    del PROBLEM_CLASSES["budget"]  # as if the module that registers it were not imported
    spec_files = files(PROBLEM.replace("model(reach, time)", "budget(reach)"))
    assert check_specs(spec_files) == [
        f"{spec_files[1]}:1: learning problem reach_budget: its class budget is not registered in Python; write "
        "function(Signature) with one of the classes model/2, decision/3, parameterisation/1, control/1 instead "
        "(roll_learn.register_problem_class adds one)"]


def test_a_problem_class_no_one_registered_is_refused_by_prolog_with_its_line(files) -> None:
    spec_files = files("\n\n" + PROBLEM.replace("model(reach, time)", "guess(reach)"))
    (mistake,) = check_specs(spec_files)
    assert mistake.startswith(f"{spec_files[1]}:3: guess(reach) is no learning problem class: write one of "
                              "model(Routine, Kind), decision(Routine, Parameter, [Alternative, ...])")


def test_an_experience_class_no_one_registered_is_named_for_experiences_and_problems(files) -> None:
    spec_files = files(PROBLEM.replace("experience_class(memory_experience, [])", "experience_class(parquet, [])"))
    spec_files[0].write_text(EXPERIENCES.replace("memory_experience", "memory_experiences"))
    assert check_specs(spec_files) == [
        f"{spec_files[0]}:7: abstract experience reach_abstract_exp: no experience class memory_experiences is "
        f"registered; write experience_class(Class, Options) with Class one of {', '.join(sorted(EXPERIENCE_CLASSES))} "
        "instead (roll_learn.EXPERIENCE_CLASSES adds one)",
        f"{spec_files[1]}:1: learning problem reach_time_model: no experience class parquet is registered; write "
        f"experience_class(Class, Options) with Class one of {', '.join(sorted(EXPERIENCE_CLASSES))} instead "
        "(roll_learn.EXPERIENCE_CLASSES adds one)"]


def test_an_option_the_experience_class_refuses_is_named_and_checking_creates_no_file(files, tmp_path,
                                                                                      monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    target = Path("deep") / "reach.sqlite"  # inside a store's folder at run time, in no folder that exists now
    spec_files = files()
    weka = (EXPERIENCES.replace("reach_abstract_exp", "reach_weka_exp").split("\n\n")[1]
            .replace("memory_experience, []", "weka_experience, [file('reach.arff')]"))
    text = EXPERIENCES.replace("experience_class(memory_experience, [])",
                               f"experience_class(database_experience, [database('{target}')])") + "\n" + weka
    spec_files[0].write_text(text)
    line = text.count("\n") - weka.count("\n") + 1
    assert check_specs(spec_files) == [
        f"{spec_files[0]}:{line}: abstract experience reach_weka_exp: experience class weka_experience has no option "
        "file; its options: attribute_types; write experience_class(weka_experience, Options) with options it takes "
        "instead"]
    assert not target.parent.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["spec0.pl"]


def test_a_decision_learned_by_a_regressor_is_refused_naming_the_classifiers(files) -> None:
    decision = (PROBLEM.replace("model(reach, time)", "decision(reach, hand, [left, right])")
                .replace("arm = var(arm, begin) ]", "bearing = var(distance, begin) ]")
                .replace("time = var(time, end)", "hand = var(arm, begin)").replace("output_conversion(time)",
                                                                                    "output_conversion(hand)"))
    spec_files = files(decision)
    assert check_specs(spec_files) == [
        f"{spec_files[1]}:1: learning problem reach_hand_decision: a decision has a symbol as output, which learning "
        "system regression_tree (a regressor) cannot learn; write learning_system(classification_tree, []) instead "
        "(neural_network_classifier or majority_class would do too)"]


def test_outputs_a_system_cannot_learn_at_once_are_refused_naming_the_systems_that_can(files) -> None:
    two = (PROBLEM.replace("regression_tree", "model_tree")
           .replace("end([ time = var(time, end) ])", "end([ time = var(time, end), slower = var(time, end) * 2 ])")
           .replace("output_conversion(time)", "output_conversion([time, slower])"))
    spec_files = files(two)
    assert check_specs(spec_files) == [
        f"{spec_files[1]}:1: learning problem reach_time_model: learning system model_tree needs one output; got 2 "
        "(time, slower): write a learning problem for each output, or learning_system(regression_tree, []) instead "
        "(neural_network or mean would do too)"]


def test_a_problem_without_inputs_is_refused_saying_where_they_go(files) -> None:
    spec_files = files(PROBLEM.replace("begin([ distance = var(distance, begin), arm = var(arm, begin) ])",
                                       "begin([])"))
    assert check_specs(spec_files) == [
        f"{spec_files[1]}:1: learning problem reach_time_model: learning system regression_tree needs at least one "
        "input; got none: write the inputs in the begin data of the problem's experience"]


def test_kinds_a_weka_class_states_are_checked_against_what_the_system_takes(files) -> None:
    register_learning_system("straight_line", LinearRegression, inputs=["numeric"])
    stated = (PROBLEM.replace("regression_tree", "straight_line").replace(
        "experience_class(memory_experience, [])",
        "experience_class(weka_experience, [attribute_types([distance-numeric, arm-[left, right], time-numeric])])"))
    try:
        spec_files = files(stated)
        assert check_specs(spec_files) == [
            f"{spec_files[1]}:1: learning problem reach_time_model: learning system straight_line needs numeric "
            "inputs; got nominal input arm: write arm as a number in the abstraction, or "
            "learning_system(regression_tree, []) instead (model_tree, neural_network or mean would do too)"]
    finally:
        del LEARNING_SYSTEMS["straight_line"]


def test_a_decision_rule_whose_model_no_loaded_problem_learns_is_named(files) -> None:
    spec_files = files("decision_function(function(decision(reach, arm, [left, right])), "
                       "minimise(model(reach, effort))).\n" + PROBLEM)
    assert check_specs(spec_files) == [
        f"{spec_files[1]}:1: decision rule reach_arm_decision: no loaded learning problem learns model(reach, effort), "
        "whose values it would minimise; write learning_problem(function(model(reach, effort)), ...) in a spec "
        "checked with it, or the model its rule compares, instead"]


def test_learn_refuses_with_the_same_line_before_reading_any_experience(files, tmp_path) -> None:
    spec_files = files(PROBLEM.replace("regression_tree", "regresion_tree"))
    (expected,) = check_specs(spec_files)
    with pytest.raises(ConfigError) as refused:
        learn("reach_time_model", ExperienceStore(tmp_path), Executor(), models_dir=tmp_path / "m")
    assert str(refused.value) == expected
    (failure,) = ModelHistory(tmp_path / "m").entries("reach_time_model")
    assert failure.outcome == "failed" and failure.reason == f"ConfigError: {expected}"


def test_learn_refuses_an_option_of_the_problems_experience_class_with_the_same_line(files, tmp_path) -> None:
    spec_files = files(PROBLEM.replace("experience_class(memory_experience, [])",
                                       "experience_class(memory_experience, [size(3)])"))
    (expected,) = check_specs(spec_files)
    store = ExperienceStore(tmp_path)
    store["reach_abstract_exp"].store(Experience(("by_hand", i), float(i), float(i) + 1.0,
                                                 {"distance": 0.1 * i, "arm": "left"}, {"time": 1.0 + 0.2 * i})
                                      for i in range(12))
    executor = Executor()
    with pytest.raises(ConfigError) as refused:
        learn("reach_time_model", store, executor, models_dir=tmp_path / "m")
    assert str(refused.value) == expected and expected.endswith(
        "learning problem reach_time_model: experience class memory_experience has no option size; its options: none; "
        "write experience_class(memory_experience, Options) with options it takes instead")
    assert executor.models.functions() == []


def test_an_observer_refuses_with_the_same_line_before_the_plan_runs(files, tmp_path) -> None:
    spec_files = files()
    spec_files[0].write_text(EXPERIENCES.replace("experience_class(memory_experience, [])",
                                                 "experience_class(csv_experience, [path('reach.csv')])"))
    (expected,) = check_specs(spec_files)
    assert expected.startswith(f"{spec_files[0]}:7: abstract experience reach_abstract_exp: experience class "
                               "csv_experience has no option path; its options: file; write")
    with pytest.raises(ConfigError) as refused:
        Observer("checked_run", ["reach_exp"], ExperienceStore(tmp_path))
    assert str(refused.value) == expected
