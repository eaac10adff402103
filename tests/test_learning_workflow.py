"""How good a learned model is, and when it is put in use: its error per output beside its
baseline's (the mean) on the same held-out experiences, R², k-fold cross-validation for few
experiences, the refusal of a model no better than the mean (unless forced), and the gate
against the models in use, the executor's and the store's, by a paired t-test.

The experiences are synthetic, written into a memory store by hand; the learning is real.
"""

from __future__ import annotations

import logging
import random

import numpy as np
import pytest
from sklearn.tree import DecisionTreeRegressor

from roll_exec import Executor
from roll_exec.prolog import query_once
from roll_exec.specs import load_spec
from roll_learn.acquisition import ExperienceStore
from roll_learn.evaluation import paired_comparison
from roll_learn.experience import Experience
from roll_learn.model_files import ModelHistory, read_model_file, save_model_file
from roll_learn.problems import learn

WAITING = """\
raw_experience(wait_exp,
    anonymous_automaton([ rpl(routine_execution(wait)),
        begin([ t = time, load = arg(this, load) ]),
        end([ t = time ]) ]),
    []).

abstract_experience(wait_abstract_exp,
    parent_experience(wait_exp),
    anonymous_automaton([ begin([ load = var(load, begin) ]),
                          end([ duration = var(t, end) - var(t, begin) ]) ]),
    [ experience_class(memory_experience, []) ]).

% the time of wait from its load
learning_problem(function(model(wait, time)),
    use_experience(parent_experience(wait_abstract_exp),
        anonymous_automaton([ begin([ load = var(load, begin) ]),
                              end([ duration = var(duration, end) ]) ]),
        [ experience_class(memory_experience, []) ]),
    learning_system(regression_tree, []),
    input_conversion(generate(in_experience(wait_exp))),
    output_conversion(duration)).

% its mean and spread: two outputs in two units, seconds and square seconds
learning_problem(function(model(wait, spread)),
    use_experience(parent_experience(wait_abstract_exp),
        anonymous_automaton([ begin([ load = var(load, begin) ]),
                              end([ duration = var(duration, end),
                                    duration_sq = var(duration, end) * var(duration, end) ]) ]),
        [ experience_class(memory_experience, []) ]),
    learning_system(regression_tree, [min_samples_leaf(2)]),
    input_conversion(generate(in_experience(wait_exp))),
    output_conversion([duration, duration_sq])).
"""

TIME = "wait_time_model"
SPREAD = "wait_spread_model"


@pytest.fixture(scope="module")
def spec(tmp_path_factory):
    path = tmp_path_factory.mktemp("workflow") / "waiting.pl"
    path.write_text(WAITING)
    load_spec(path)
    yield path
    query_once("roll_spec:unload_spec_file(F)", {"F": str(path)})


def store_of(folder, durations) -> ExperienceStore:
    """A store of wait experiences with these (load, duration) pairs, one a second."""
    store = ExperienceStore(folder)
    store["wait_abstract_exp"].store(Experience(("synthetic", i), float(i), float(i) + duration,
                                                {"load": load}, {"duration": duration})
                                     for i, (load, duration) in enumerate(durations))
    return store


def proportional(n: int, seed: int = 1) -> list[tuple[float, float]]:
    """A duration that grows with the load: a tree learns it much better than the mean."""
    rng = random.Random(seed)
    return [(load, 2.0 * load + rng.gauss(0.0, 0.05)) for load in (rng.uniform(0.0, 10.0) for _ in range(n))]


def noise(n: int, seed: int = 2) -> list[tuple[float, float]]:
    """A duration that has nothing to do with the load: a tree fits the noise, worse than the mean."""
    rng = random.Random(seed)
    return [(rng.uniform(0.0, 10.0), 5.0 + rng.gauss(0.0, 1.0)) for _ in range(n)]


# -- the baseline, R² and cross-validation ------------------------------------------------------

def test_learn_reports_the_baseline_on_the_same_rows_r2_and_cross_validation(spec, tmp_path, caplog) -> None:
    with caplog.at_level(logging.WARNING):
        result = learn(TIME, store_of(tmp_path, proportional(24)), Executor(), models_dir=tmp_path / "m")
    y, X = result.validation.y, result.validation.X
    assert len(result.validation) == 6 and result.replaced
    mean = float(np.mean(result.training.y))
    assert result.scores.baseline_errors == {"duration": pytest.approx(float(np.mean(np.abs(y - mean))))}
    assert result.scores.errors == {"duration": pytest.approx(float(np.mean(np.abs(result.model.predict(X) - y))))}
    assert result.scores.errors["duration"] < result.scores.baseline_errors["duration"]
    assert 0.9 < result.scores.fit["duration"] <= 1.0 and result.scores.fit_name == "R²"
    cv = result.cross_validation  # fewer than 50 experiences: 5-fold over all 24
    assert (cv.folds, cv.rows) == (5, 24) and cv.errors["duration"] < cv.baseline_errors["duration"]
    record = read_model_file(tmp_path / "m" / f"{TIME}.skops")[1]
    assert record.baseline_errors == result.scores.baseline_errors and record.cross_validation == cv.to_dict()
    assert "only 6 held-out experiences" in caplog.text  # under 10: warned about
    text = "\n".join(result.describe())
    assert f"mean absolute error {result.scores.errors['duration']:.4g} (predicting the mean: " in text
    assert "cross-validation (5 folds over 24)" in text and "R² " in text


def test_fifty_experiences_or_more_are_not_cross_validated_nor_warned_about(spec, tmp_path, caplog) -> None:
    with caplog.at_level(logging.WARNING):
        result = learn(TIME, store_of(tmp_path, proportional(60)), Executor(), models_dir=tmp_path / "m")
    assert result.cross_validation is None and len(result.validation) == 15
    assert "held-out experiences" not in caplog.text


# -- a model no better than its baseline -------------------------------------------------------

def test_a_model_no_better_than_the_mean_is_refused_and_force_puts_it_in_use(spec, tmp_path) -> None:
    store = store_of(tmp_path, noise(40))
    executor = Executor()
    refused = learn(TIME, store, executor, models_dir=tmp_path / "m")
    error, mean = refused.scores.errors["duration"], refused.scores.baseline_errors["duration"]
    assert error >= mean  # the tree fits noise
    assert refused.refused and not refused.replaced and refused.function is None
    assert executor.models.get("wait", "time") is None
    assert not (tmp_path / "m" / f"{TIME}.skops").exists()  # nothing in use; the model is in the history
    assert f"no better than predicting the mean: duration {error:.4g} against {mean:.4g} on the same 10" \
           in refused.reason
    entry = ModelHistory(tmp_path / "m").entries(TIME)[-1]
    assert entry.outcome == "refused" and (tmp_path / "m" / entry.file).is_file()
    forced = learn(TIME, store, executor, models_dir=tmp_path / "m", force=True)
    assert forced.replaced and not forced.refused and "put in use as forced" in forced.reason
    assert executor.models.get("wait", "time") is forced.function
    assert read_model_file(tmp_path / "m" / f"{TIME}.skops")[1] == forced.record


# -- errors per output, in the output's unit -----------------------------------------------------

def test_each_output_has_its_own_error_and_baseline_not_an_average_of_units(spec, tmp_path) -> None:
    result = learn(SPREAD, store_of(tmp_path, proportional(40)), Executor(), models_dir=tmp_path / "m")
    predicted, y = result.model.predict(result.validation.X), result.validation.y
    by_output = np.mean(np.abs(predicted - y), axis=0)
    assert result.errors == {"duration": pytest.approx(by_output[0]), "duration_sq": pytest.approx(by_output[1])}
    assert result.validation_error == pytest.approx(by_output[0])  # the first output's, in seconds
    assert result.validation_error != pytest.approx(float(np.mean(by_output)))
    assert set(result.scores.baseline_errors) == {"duration", "duration_sq"}
    assert read_model_file(tmp_path / "m" / f"{SPREAD}.skops")[1].output_errors == result.errors
    assert ModelHistory(tmp_path / "m").entries(SPREAD)[-1].errors == result.errors


# -- the gate: against every model in use, beyond noise --------------------------------------------

def oracle(result) -> DecisionTreeRegressor:
    """Fit on every experience, held-out ones too: no model validates better than it."""
    X = np.vstack([result.training.X, result.validation.X])
    return DecisionTreeRegressor(random_state=0).fit(X, np.concatenate([result.training.y, result.validation.y]))


def test_a_worse_model_is_not_put_in_use_when_the_executor_has_none_but_the_store_has_one(spec, tmp_path) -> None:
    store = store_of(tmp_path, proportional(40))
    first = learn(TIME, store, Executor(), models_dir=tmp_path / "m")
    better = oracle(first)
    save_model_file(better, first.record, tmp_path / "m" / f"{TIME}.skops")  # the store's model in use
    executor = Executor()  # a plan's executor that loaded no model
    second = learn(TIME, store, executor, models_dir=tmp_path / "m")
    assert not second.replaced and second.previous_error == 0.0 < second.validation_error
    assert f"worse than the model in use in {tmp_path / 'm' / f'{TIME}.skops'}'s 0" in second.reason
    assert second.record.held_out == first.record.held_out  # validated on the store model's held-out rows
    assert read_model_file(tmp_path / "m" / f"{TIME}.skops")[1] == first.record  # untouched
    in_use = executor.models.get("wait", "time")  # the store's model, now the executor's too
    assert in_use is second.function and in_use.model.get_depth() == better.get_depth()
    assert ModelHistory(tmp_path / "m").entries(TIME)[-1].outcome == "kept"


def test_the_paired_test_needs_a_consistent_difference_not_a_lower_mean() -> None:
    new = np.array([[0.1], [0.2], [0.1], [2.0]])
    old = np.array([[0.2], [0.3], [0.2], [1.8]])  # better on three rows, by less than it is worse on one
    assert not paired_comparison(new, old, ["t"]).better_beyond_noise()
    steady = paired_comparison(old - 0.05, old, ["t"])  # lower by the same on every row
    assert steady.better_beyond_noise() and steady.p_better["t"] == 0.0
    assert not paired_comparison(old[:1] - 1.0, old[:1], ["t"]).better_beyond_noise()  # one row proves nothing
    mixed = np.array([[0.1, 5.0], [0.1, 5.0], [0.2, 5.0]])
    base = np.array([[0.3, 1.0], [0.4, 1.0], [0.5, 1.2]])
    assert not paired_comparison(mixed, base, ["t", "t_sq"]).better_beyond_noise()  # worse on another output


# -- learning from a Parquet store, poses in flat columns -------------------------------------------

HEADING = """\
raw_experience(turn_exp,
    anonymous_automaton([ rpl(routine_execution(turn)),
        begin([ t = time, goal = arg(this, goal) ]),
        end([ t = time ]) ]),
    []).

abstract_experience(turn_abstract_exp,
    parent_experience(turn_exp),
    anonymous_automaton([ begin([ goal = var(goal, begin) ]),
                          end([ duration = var(t, end) - var(t, begin) ]) ]),
    [ experience_class(parquet_experience, []) ]).

% the time of turn from the heading of its goal pose, stored as begin_goal_x, _y, _theta
learning_problem(function(model(turn, time)),
    use_experience(parent_experience(turn_abstract_exp),
        anonymous_automaton([ begin([ heading = az(var(goal, begin)) ]),
                              end([ duration = var(duration, end) ]) ]),
        [ experience_class(memory_experience, []) ]),
    learning_system(regression_tree, []),
    input_conversion(generate(in_experience(turn_exp))),
    output_conversion(duration)).
"""


def test_a_model_is_learned_from_poses_read_back_from_a_parquet_store(tmp_path) -> None:
    import pyarrow.parquet as pq

    spec = tmp_path / "heading.pl"
    spec.write_text(HEADING)
    load_spec(spec)
    try:
        rng = random.Random(3)
        headings = [rng.uniform(-3.0, 3.0) for _ in range(30)]
        first = ExperienceStore(tmp_path)
        first["turn_abstract_exp"].store(
            Experience(("synthetic", i), float(i), float(i) + 1.0 + abs(h), {"goal": ("pose", 1.0, 2.0, h)},
                       {"duration": 1.0 + abs(h)}) for i, h in enumerate(headings))
        first.close()
        assert "begin_goal_theta" in pq.read_table(tmp_path / "turn_abstract_exp.parquet").column_names
        result = learn("turn_time_model", ExperienceStore(tmp_path), Executor(), models_dir=tmp_path / "m")
        assert sorted(result.training.X[:, 0].tolist() + result.validation.X[:, 0].tolist()) == sorted(headings)
        assert result.replaced and result.scores.errors["duration"] < result.scores.baseline_errors["duration"]
    finally:
        query_once("roll_spec:unload_spec_file(F)", {"F": str(spec)})


def test_several_outputs_beat_the_baseline_by_their_errors_relative_to_its_not_by_adding_units() -> None:
    from roll_learn.evaluation import HeldOutScores

    def scores(errors, baseline):
        return HeldOutScores("mean_absolute_error", "the mean", errors, baseline, "R²", {}, np.zeros((1, 2)))

    # seconds much better, square seconds a little worse: better in all (0.25 + 1.1) / 2 < 1
    assert scores({"duration": 1.0, "duration_sq": 330.0}, {"duration": 4.0, "duration_sq": 300.0}).beats_baseline()
    assert not scores({"duration": 3.9, "duration_sq": 400.0}, {"duration": 4.0, "duration_sq": 300.0}).beats_baseline()
    assert not scores({"duration": 0.1}, {"duration": 0.0}).beats_baseline()  # an exact baseline cannot be beaten
