"""Learning problem classes (RoLL paper, 5.1): each learned from synthetic experiences in a memory
store and integrated in an executor without the simulation, the way its class says.

- a success probability, `function(model(pick_up, success))`, learned by a classifier;
- a decision learned as a classifier over the alternatives, `function(decision(...))`, and a
  decision rule that minimises a prediction model, `decision_function(...)`;
- a parameterisation with two outputs, `function(parameterisation(approach))`;
- a control routine whose commands an output conversion computes, run in a control loop;
- a class a user adds in Python.
"""

from __future__ import annotations

import hashlib
import math
import random
import shutil

import pytest
from sklearn.linear_model import LinearRegression

from roll_exec import Executor
from roll_exec.control import control_loop
from roll_exec.models import NoLearnedFunction
from roll_exec.prolog import query_once
from roll_exec.specs import SpecError, bundled_spec, load_spec
from roll_learn import LEARNING_SYSTEMS, ConfigError, RollError, register_learning_system
from roll_learn.acquisition import ExperienceStore
from roll_learn.errors import ModelFileError
from roll_learn.experience import Experience
from roll_learn.learners import UnseenNominalValue
from roll_learn.model_files import ModelHistory, read_model_file, read_rule_file
from roll_learn.problem_classes import PROBLEM_CLASSES, register_problem_class, use_decision_rule
from roll_learn.problems import learn, learning_problem, load_models, training_set

PICKING = """\
raw_experience(pick_exp,
    anonymous_automaton([ rpl(routine_execution(pick_up)),
        begin([ t = time, distance = arg(this, distance), bearing = arg(this, bearing), arm = arg(this, arm) ]),
        end([ t = time, succeeded = local(this, succeeded) ]) ]),
    []).

abstract_experience(pick_abstract_exp,
    parent_experience(pick_exp),
    anonymous_automaton([
        begin([ distance = var(distance, begin), bearing = var(bearing, begin), arm = var(arm, begin) ]),
        end([ time = var(t, end) - var(t, begin), succeeded = var(succeeded, end) ]) ]),
    [ experience_class(memory_experience, []) ]).

% the probability that pick_up succeeds from this far away
learning_problem(function(model(pick_up, success)),
    use_experience(parent_experience(pick_abstract_exp),
        anonymous_automaton([ begin([ distance = var(distance, begin) ]),
                              end([ succeeded = var(succeeded, end) ]) ]),
        [ experience_class(memory_experience, []) ]),
    learning_system(classification_tree, [min_samples_leaf(5)]),
    input_conversion(generate(in_experience(pick_exp))),
    output_conversion(succeeded)).

% which hand the robot grips with, as it chose before: a classifier over the alternatives
learning_problem(function(decision(pick_up, hand, [left, right])),
    use_experience(parent_experience(pick_abstract_exp),
        anonymous_automaton([ begin([ bearing = var(bearing, begin) ]),
                              end([ hand = var(arm, begin) ]) ]),
        [ experience_class(memory_experience, []) ]),
    learning_system(classification_tree, []),
    input_conversion(generate(in_experience(pick_exp))),
    output_conversion(hand)).

% the time of pick_up: the further the object lies to the other side of the arm, the longer
learning_problem(function(model(pick_up, time)),
    use_experience(parent_experience(pick_abstract_exp),
        with_binding([ side = if(var(arm, begin) == "left", 1, -1) ],
            anonymous_automaton([ begin([ reach = side * var(bearing, begin) ]),
                                  end([ time = var(time, end) ]) ])),
        [ experience_class(memory_experience, []) ]),
    learning_system(model_tree, []),
    input_conversion(generate(in_experience(pick_exp))),
    output_conversion(time)).

% which arm: the one whose time model predicts the shortest pick_up, no learning of its own
decision_function(function(decision(pick_up, arm, [left, right])), minimise(model(pick_up, time))).

% the time of pick_up from the bearing and the arm as a symbol, which the model one-hot encodes
learning_problem(function(model(pick_up, duration)),
    use_experience(parent_experience(pick_abstract_exp),
        anonymous_automaton([ begin([ bearing = var(bearing, begin), arm = var(arm, begin) ]),
                              end([ time = var(time, end) ]) ]),
        [ experience_class(memory_experience, []) ]),
    learning_system(regression_tree, [min_samples_leaf(2)]),
    input_conversion(generate(in_experience(pick_exp))),
    output_conversion(time)).
"""

APPROACH = """\
raw_experience(approach_exp,
    anonymous_automaton([ rpl(routine_execution(approach)),
        begin([ distance = arg(this, distance) ]),
        end([ c1 = local(this, c1), c2 = local(this, c2) ]) ]),
    []).

abstract_experience(approach_abstract_exp,
    parent_experience(approach_exp),
    anonymous_automaton([ begin([ distance = var(distance, begin) ]),
                          end([ c1 = var(c1, end), c2 = var(c2, end) ]) ]),
    [ experience_class(memory_experience, []) ]).

% the two Bezier parameters approach is called with, from the distance to go
learning_problem(function(parameterisation(approach)),
    use_experience(parent_experience(approach_abstract_exp),
        anonymous_automaton([ begin([ distance = var(distance, begin) ]),
                              end([ c1 = var(c1, end), c2 = var(c2, end) ]) ]),
        [ experience_class(memory_experience, []) ]),
    learning_system(regression_tree, [min_samples_leaf(2)]),
    input_conversion(generate(in_experience(approach_exp))),
    output_conversion([c1, c2])).

% the same two numbers as a prediction model of several outputs
learning_problem(function(model(approach, shape)),
    use_experience(parent_experience(approach_abstract_exp),
        anonymous_automaton([ begin([ distance = var(distance, begin) ]),
                              end([ c1 = var(c1, end), c2 = var(c2, end) ]) ]),
        [ experience_class(memory_experience, []) ]),
    learning_system(regression_tree, [min_samples_leaf(2)]),
    input_conversion(generate(in_experience(approach_exp))),
    output_conversion([c2, c1])).
"""

STEPPING = """\
raw_experience(step_exp,
    anonymous_automaton([ rpl(routine_execution(step)),
        begin([ x = fluent(x), y = fluent(y), tx = arg(this, tx), ty = arg(this, ty) ]),
        end([ vx = local(this, vx), vy = local(this, vy) ]) ]),
    []).

abstract_experience(step_abstract_exp,
    parent_experience(step_exp),
    anonymous_automaton([ begin([ x = var(x, begin), y = var(y, begin), tx = var(tx, begin), ty = var(ty, begin) ]),
                          end([ vx = var(vx, end), vy = var(vy, end) ]) ]),
    [ experience_class(memory_experience, []) ]).

% a control routine: the velocity towards the target, learned from the errors to it; the output
% conversion turns the learned velocity into the commands speed and heading
learning_problem(function(control(step)),
    use_experience(parent_experience(step_abstract_exp),
        anonymous_automaton([ begin([ ex = var(tx, begin) - var(x, begin), ey = var(ty, begin) - var(y, begin) ]),
                              end([ vx = var(vx, end), vy = var(vy, end) ]) ]),
        [ experience_class(memory_experience, []) ]),
    learning_system(linear_regression, []),
    input_conversion(generate(in_experience(step_exp))),
    output_conversion([ speed = sqrt(vx * vx + vy * vy), heading = atan2(vy, vx) ])).
"""

TIMEOUT_CLASS = """\
% a user's class: how long go2pose may take, from its time model
learning_problem(function(timeout(go2pose, 1.5)),
    use_experience(parent_experience(navigation_time_abstract_exp),
        anonymous_automaton([ begin([ dist = var(dist, begin) ]),
                              end([ navigation_time = var(navigation_time, end) ]) ]),
        [ experience_class(memory_experience, []) ]),
    learning_system(model_tree, []),
    input_conversion(generate(in_experience(navigation_time_exp), set_var(goal_pose), to(arg(goal)))),
    output_conversion(navigation_time)).
"""


@pytest.fixture(scope="module")
def linear_regression():
    """A learning system of several numeric outputs that fits a proportional controller exactly."""
    register_learning_system("linear_regression", LinearRegression, inputs=["numeric"], max_outputs=None,
                             replace=True)
    yield
    del LEARNING_SYSTEMS["linear_regression"]


@pytest.fixture(scope="module")
def specs(tmp_path_factory, linear_regression):
    folder = tmp_path_factory.mktemp("class_specs")
    files = []
    for name, text in [("picking", PICKING), ("approach", APPROACH), ("stepping", STEPPING)]:
        files.append(folder / f"{name}.pl")
        files[-1].write_text(text)
        load_spec(files[-1])
    yield folder
    for file in files:  # other tests may define these names again
        unload(file)


def unload(file) -> None:
    query_once("roll_spec:unload_spec_file(F)", {"F": str(file)})


def stored(folder, experience: str, rows) -> ExperienceStore:
    """A store holding synthetic experiences, written by hand rather than observed."""
    store = ExperienceStore(folder)
    store[experience].store(Experience(("synthetic", i), float(i), float(i) + 1.0, begin, end)
                            for i, (begin, end) in enumerate(rows))
    return store


def picking(folder, n: int = 80) -> ExperienceStore:
    """pick_up succeeds closer than a metre, chose the arm on the object's side (a few times the
    other arm, one time a 'both' that is no alternative), and takes longer reaching across."""
    rng = random.Random(3)
    rows = []
    for i in range(n):
        distance, bearing = rng.uniform(0.0, 2.0), rng.uniform(-1.0, 1.0)
        arm = ("left" if bearing > 0 else "right") if i % 5 else rng.choice(["left", "right"])
        arm = "both" if i == 7 else arm
        reach = bearing if arm == "left" else -bearing
        rows.append(({"distance": distance, "bearing": bearing, "arm": arm},
                     {"time": 3.0 - 2.0 * reach, "succeeded": distance < 1.0}))
    return stored(folder, "pick_abstract_exp", rows)


# -- prediction models ----------------------------------------------------------------------

def test_a_success_model_returns_the_probability_of_success(specs, tmp_path) -> None:
    executor = Executor()
    result = learn("pick_up_success_model", picking(tmp_path), executor, models_dir=tmp_path / "m")
    assert result.problem.problem_class == "model" and result.problem.kind == "success"
    success = executor.models.get("pick_up", "success")
    near, far = success(distance=0.3), success(distance=1.8)
    assert isinstance(near, float) and 0.9 <= near <= 1.0 and 0.0 <= far <= 0.1
    assert result.record.metric == "error_rate"


def test_a_success_model_learned_by_a_regressor_is_refused_saying_to_use_a_classifier(specs, tmp_path) -> None:
    spec = tmp_path / "regressing.pl"
    spec.write_text("""\
learning_problem(function(model(grip, success)),
    use_experience(parent_experience(pick_abstract_exp),
        anonymous_automaton([ begin([ distance = var(distance, begin) ]),
                              end([ succeeded = var(succeeded, end) ]) ]),
        [ experience_class(memory_experience, []) ]),
    learning_system(mean, []),
    input_conversion(generate(in_experience(pick_exp))),
    output_conversion(succeeded)).
""")
    load_spec(spec)
    try:
        with pytest.raises(ConfigError) as refused:
            learn("grip_success_model", picking(tmp_path), Executor(), models_dir=tmp_path / "m")
        assert str(refused.value) == (
            f"{spec}:1: learning problem grip_success_model: a success probability has a symbol as output, which "
            "learning system mean (a regressor) cannot learn; write learning_system(classification_tree, []) instead "
            "(neural_network_classifier or majority_class would do too)")
    finally:
        unload(spec)


# -- decisions ------------------------------------------------------------------------------

def test_a_learned_decision_chooses_among_its_alternatives(specs, tmp_path) -> None:
    executor = Executor()
    result = learn("pick_up_hand_decision", picking(tmp_path), executor, models_dir=tmp_path / "m")
    assert result.problem.alternatives == ["left", "right"]
    assert len(result.training) + len(result.validation) == 79  # the 'both' is left out
    assert executor.models.decide("pick_up", "hand", bearing=0.6) == "left"
    assert executor.models.decide("pick_up", "hand", bearing=-0.6) == "right"


def test_a_saved_decision_is_registered_by_the_next_executor(specs, tmp_path) -> None:
    learn("pick_up_hand_decision", picking(tmp_path), Executor(), models_dir=tmp_path / "m")
    restarted = Executor()
    report = load_models(tmp_path / "m", restarted, ["pick_up_hand_decision"])
    assert list(report.registered) == ["pick_up_hand_decision"]
    assert restarted.models.functions() == [("decision", "pick_up", "hand")]
    assert restarted.models.decide("pick_up", "hand", bearing=-0.4) == "right"


def test_an_experience_whose_decision_is_no_alternative_is_left_out_and_said_why(specs, tmp_path) -> None:
    problem = learning_problem("pick_up_hand_decision")
    rows = training_set(problem, picking(tmp_path)["pick_abstract_exp"].retrieve())
    assert rows.left_out == [(("synthetic", 7), "hand is 'both', not one of the alternatives ['left', 'right']")]


def test_a_decision_rule_takes_the_alternative_its_model_predicts_least_for(specs, tmp_path) -> None:
    executor = Executor()
    rule = use_decision_rule("pick_up_arm_decision", executor)
    with pytest.raises(ConfigError, match="learn pick_up_time_model first"):
        executor.models.decide("pick_up", "arm", bearing=0.5)
    learn("pick_up_time_model", picking(tmp_path), executor, models_dir=tmp_path / "m")
    values = rule.values(bearing=0.5)
    assert values["left"] == pytest.approx(2.0, abs=0.1) and values["right"] == pytest.approx(4.0, abs=0.1)
    assert executor.models.decide("pick_up", "arm", bearing=0.5) == "left"
    assert executor.models.decide("pick_up", "arm", bearing=-0.5) == "right"


def test_a_plan_asking_for_a_decision_nothing_registered_is_told_which(specs) -> None:
    with pytest.raises(NoLearnedFunction, match="no decision hand of pick_up is registered"):
        Executor().models.decide("pick_up", "hand", bearing=0.1)


def test_a_decision_rule_saved_beside_the_models_is_registered_by_the_next_executor(specs, tmp_path) -> None:
    executor = Executor()
    learn("pick_up_time_model", picking(tmp_path), executor, models_dir=tmp_path / "m")
    rule = use_decision_rule("pick_up_arm_decision", executor, models_dir=tmp_path / "m")
    assert rule.path == tmp_path / "m" / "pick_up_arm_decision.skops"
    saved = read_rule_file(rule.path)
    assert (saved.rule, saved.routine, saved.parameter, saved.alternatives, saved.goal, saved.model_problem) == (
        "pick_up_arm_decision", "pick_up", "arm", ("left", "right"), "minimise", "pick_up_time_model")
    assert saved.spec_file == str(specs / "picking.pl")
    assert saved.spec_sha256 == hashlib.sha256((specs / "picking.pl").read_bytes()).hexdigest()
    restarted = Executor()
    report = load_models(tmp_path / "m", restarted, ["pick_up_time_model", "pick_up_arm_decision"])
    assert list(report.registered) == ["pick_up_time_model", "pick_up_arm_decision"] and not report.refused
    assert report.registered["pick_up_arm_decision"].record == saved
    assert restarted.models.decide("pick_up", "arm", bearing=0.5) == "left"
    assert restarted.models.decide("pick_up", "arm", bearing=-0.5) == "right"


OTHER_RULE = """\
decision_function(function(decision(pick_up, pace, [slow, fast])), maximise(model(pick_up, time))).
"""


def test_a_decision_rule_file_made_for_another_rule_or_a_model_file_is_refused(specs, tmp_path) -> None:
    folder = tmp_path / "m"
    learn("pick_up_time_model", picking(tmp_path), Executor(), models_dir=folder)
    other = tmp_path / "other_rule.pl"
    other.write_text(OTHER_RULE)
    load_spec(other)
    try:
        use_decision_rule("pick_up_pace_decision", Executor(), models_dir=folder)
        shutil.copy(folder / "pick_up_pace_decision.skops", folder / "pick_up_arm_decision.skops")
        restarted = Executor()
        report = load_models(folder, restarted, ["pick_up_arm_decision"])
        assert report.refused == {"pick_up_arm_decision": f"{folder / 'pick_up_arm_decision.skops'}: is the "
                                                          "decision rule pick_up_pace_decision, not pick_up_arm_decision"}
        shutil.copy(folder / "pick_up_time_model.skops", folder / "pick_up_arm_decision.skops")
        report = load_models(folder, restarted, ["pick_up_arm_decision"])
        assert report.refused["pick_up_arm_decision"].endswith(
            "pick_up_arm_decision.skops: is not a roll decision rule file: it holds a roll model")
        with pytest.raises(ModelFileError, match="is not a roll model file: it holds a roll decision rule$"):
            read_model_file(folder / "pick_up_pace_decision.skops")
        assert restarted.models.functions() == []
    finally:
        unload(other)


def test_a_decision_rule_saved_from_another_version_of_its_spec_is_refused(specs, tmp_path) -> None:
    spec = tmp_path / "rule.pl"
    spec.write_text(OTHER_RULE)
    load_spec(spec)
    try:
        use_decision_rule("pick_up_pace_decision", Executor(), models_dir=tmp_path / "m")
        spec.write_text(OTHER_RULE.replace("maximise", "minimise"))
        load_spec(spec)
        report = load_models(tmp_path / "m", Executor(), ["pick_up_pace_decision"])
        assert "was saved from another version of the spec of pick_up_pace_decision" in \
            report.refused["pick_up_pace_decision"]
    finally:
        unload(spec)


# -- nominal inputs -------------------------------------------------------------------------

def arm_rows(n: int, arms: list[str], seed: int) -> list[tuple[dict, dict]]:
    """pick_up's time by bearing and arm: reaching across takes longer."""
    rng = random.Random(seed)
    rows = []
    for i in range(n):
        bearing, arm = rng.uniform(-1.0, 1.0), arms[i % len(arms)]
        reach = bearing if arm == "left" else -bearing
        rows.append(({"distance": 1.0, "bearing": bearing, "arm": arm}, {"time": 3.0 - 2.0 * reach, "succeeded": True}))
    return rows


DURATION = "pick_up_duration_model"


def test_a_nominal_input_is_one_hot_encoded_and_its_symbols_kept_with_the_model(specs, tmp_path) -> None:
    executor = Executor()
    result = learn(DURATION, stored(tmp_path, "pick_abstract_exp", arm_rows(120, ["left", "right"], 1)), executor,
                   models_dir=tmp_path / "m")
    assert result.training.X.dtype == object and set(result.training.X[:, 1]) == {"left", "right"}
    assert result.record.input_kinds == {"bearing": "numeric", "arm": "nominal"}
    assert result.record.categories == {"arm": ["left", "right"]}
    duration = executor.models.get("pick_up", "duration")
    assert duration(bearing=0.5, arm="left") == pytest.approx(2.0, abs=0.3)  # a tree's steps of two experiences
    assert duration(bearing=0.5, arm="right") == pytest.approx(4.0, abs=0.3)
    restarted = Executor()
    load_models(tmp_path / "m", restarted, [DURATION])
    again = restarted.models.get("pick_up", "duration")
    assert again.record.categories == {"arm": ["left", "right"]}
    assert again(bearing=-0.5, arm="right") == duration(bearing=-0.5, arm="right")


def test_a_symbol_never_seen_in_learning_is_refused_naming_the_problem_the_input_and_the_value(specs, tmp_path) -> None:
    executor = Executor()
    learn(DURATION, stored(tmp_path, "pick_abstract_exp", arm_rows(40, ["left", "right"], 2)), executor,
          models_dir=tmp_path / "m")
    with pytest.raises(UnseenNominalValue) as error:
        executor.models.get("pick_up", "duration")(bearing=0.5, arm="both")
    assert str(error.value) == (f"{DURATION}: input arm is 'both', a value never seen in learning (it knows 'left', "
                                f"'right'): learn {DURATION} again from experiences with arm = 'both'")
    assert isinstance(error.value, RollError)


def test_a_held_out_symbol_the_training_experiences_lack_fails_learning_and_the_model_in_use_stays(specs,
                                                                                                  tmp_path) -> None:
    executor = Executor()
    first = learn(DURATION, stored(tmp_path, "pick_abstract_exp", arm_rows(40, ["left", "right"], 3)), executor,
                  models_dir=tmp_path / "m")
    # picking()'s only 'both' is its eighth experience, which every fourth held out takes
    with pytest.raises(UnseenNominalValue) as error:
        learn(DURATION, picking(tmp_path), executor, models_dir=tmp_path / "m")
    assert str(error.value) == (f"learning {DURATION}: input arm is 'both' in the held-out experience ('synthetic', 7), "
                                "a value never seen in learning (it knows 'left', 'right'): it needs more experiences "
                                "with arm = 'both', to learn from as well as to validate on")
    assert executor.models.get("pick_up", "duration") is first.function
    assert [e.outcome for e in ModelHistory(tmp_path / "m").entries(DURATION)] == ["registered", "failed"]


def test_a_model_in_use_that_never_saw_a_symbol_of_the_held_out_experiences_is_replaced(specs, tmp_path) -> None:
    executor = Executor()
    before = arm_rows(40, ["left", "right"], 4)
    learn(DURATION, stored(tmp_path, "pick_abstract_exp", before), executor, models_dir=tmp_path / "m")
    result = learn(DURATION, stored(tmp_path, "pick_abstract_exp", before + arm_rows(40, ["left", "right", "both"], 5)),
                   executor, models_dir=tmp_path / "m")
    assert result.replaced and result.previous_error is None
    assert result.reason.startswith("the model in use never saw arm = 'both' of the held-out experiences")
    assert executor.models.get("pick_up", "duration")(bearing=0.5, arm="both") == pytest.approx(4.0, abs=0.3)


def test_a_number_where_the_other_experiences_have_symbols_is_left_out_and_said_why(specs, tmp_path) -> None:
    rows = arm_rows(12, ["left", "right"], 6)
    rows[4][0]["arm"] = 2.0
    data = training_set(learning_problem(DURATION), stored(tmp_path, "pick_abstract_exp", rows)["pick_abstract_exp"]
                        .retrieve())
    assert data.left_out == [(("synthetic", 4), "arm is 2.0, not a symbol as in the other experiences")]
    assert len(data) == 11


# -- parameterisation -----------------------------------------------------------------------

def approaches(folder) -> ExperienceStore:
    """Two Bezier parameters of approach, a quarter and three quarters of the distance."""
    rng = random.Random(5)
    rows = []
    for _ in range(60):
        distance = rng.uniform(0.0, 4.0)
        rows.append(({"distance": distance}, {"c1": 0.25 * distance, "c2": 0.75 * distance}))
    return stored(folder, "approach_abstract_exp", rows)


def test_a_parameterisation_returns_the_parameters_by_name(specs, tmp_path) -> None:
    executor = Executor()
    result = learn("approach_parameterisation", approaches(tmp_path), executor, models_dir=tmp_path / "m")
    assert result.problem.outputs == ["c1", "c2"] and result.record.outputs == ("c1", "c2")
    parameters = executor.models.parameters("approach", distance=2.0)
    assert list(parameters) == ["c1", "c2"]
    assert parameters["c1"] == pytest.approx(0.5, abs=0.1) and parameters["c2"] == pytest.approx(1.5, abs=0.2)


def test_a_model_of_several_outputs_returns_them_in_the_order_of_its_output_conversion(specs, tmp_path) -> None:
    executor = Executor()
    learn("approach_shape_model", approaches(tmp_path), executor, models_dir=tmp_path / "m")
    shape = executor.models.get("approach", "shape")(distance=2.0)
    assert list(shape) == ["c2", "c1"] and shape["c2"] == pytest.approx(1.5, abs=0.2)


# -- control routines -----------------------------------------------------------------------

def test_a_learned_controller_drives_a_point_to_its_target_in_a_control_loop(specs, tmp_path) -> None:
    rng = random.Random(7)
    rows = []
    for _ in range(40):
        x, y, tx, ty = (rng.uniform(-3.0, 3.0) for _ in range(4))
        rows.append(({"x": x, "y": y, "tx": tx, "ty": ty}, {"vx": 0.8 * (tx - x), "vy": 0.8 * (ty - y)}))
    executor = Executor(tick=0.05)
    learn("step_control", stored(tmp_path, "step_abstract_exp", rows), executor, models_dir=tmp_path / "m")
    x, y = executor.fluent("x", 0.0), executor.fluent("y", 0.0)
    target = {"tx": 2.0, "ty": -1.0}
    commands = []

    def move(command: dict) -> None:
        commands.append(command)
        x.set(x.value + command["speed"] * math.cos(command["heading"]) * executor.tick)
        y.set(y.value + command["speed"] * math.sin(command["heading"]) * executor.tick)

    def arrived() -> bool:
        return math.hypot(target["tx"] - x.value, target["ty"] - y.value) < 0.05

    ticks = executor.run(control_loop(executor.models.controller("step"), move, arrived, lambda: target, timeout=20.0))
    assert arrived() and 50 < ticks < 150 and len(commands) == ticks
    first = commands[0]
    assert list(first) == ["speed", "heading"]
    assert first["speed"] == pytest.approx(0.8 * math.hypot(2.0, 1.0)) and first["heading"] == pytest.approx(
        math.atan2(-1.0, 2.0))


# -- users' classes -------------------------------------------------------------------------

def test_a_class_a_user_adds_is_written_in_specs_and_answers_its_way(specs, tmp_path) -> None:
    def timeout(function, features) -> float:
        factor = function.problem.arguments[0]  # after the routine: timeout(go2pose, 1.5)
        return factor * function.outputs(features)["navigation_time"] + 1.0

    registered = []
    register_problem_class("timeout", 2, timeout, name_of=lambda problem: "",
                           integrate=lambda function, executor: registered.append(function.problem.id),
                           replace=True)
    try:
        load_spec(bundled_spec("navigation_time"))
        spec = tmp_path / "timeout.pl"
        spec.write_text(TIMEOUT_CLASS)
        assert load_spec(spec) == ["go2pose_timeout"]
        rows = [({"dist": d, "start_phi": 0.0, "end_phi": 0.0}, {"navigation_time": 0.5 + 0.8 * d})
                for d in (0.25 * i for i in range(20))]
        executor = Executor()
        executor.fluent("robot_pose", ("pose", 0.0, 0.0, 0.0))
        learn("go2pose_timeout", stored(tmp_path, "navigation_time_abstract_exp", rows), executor,
              models_dir=tmp_path / "m")
        assert registered == ["go2pose_timeout"]
        limit = executor.models.function("timeout", "go2pose")
        assert limit(goal=("pose", 3.0, 4.0, 0.0)) == pytest.approx(1.5 * (0.5 + 0.8 * 5.0) + 1.0, abs=0.05)
    finally:
        unload(tmp_path / "timeout.pl")
        del PROBLEM_CLASSES["timeout"]


def test_a_spec_of_a_class_that_no_one_added_is_refused_listing_the_classes(tmp_path) -> None:
    spec = tmp_path / "unknown.pl"
    spec.write_text(TIMEOUT_CLASS.replace("timeout(go2pose, 1.5)", "guess(go2pose)"))
    with pytest.raises(SpecError) as refused:
        load_spec(spec)
    (mistake, *_) = refused.value.mistakes
    assert mistake.line == 2 and mistake.message.startswith(
        "guess(go2pose) is no learning problem class: write one of model(Routine, Kind), "
        "decision(Routine, Parameter, [Alternative, ...]), parameterisation(Routine), control(Routine)")
