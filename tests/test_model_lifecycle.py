"""Learned models over their life: saved with their record, loaded on start, refused when they do
not fit, replaced only by a model that validates at least as well, kept in a history, and
re-learned while the plan runs, without a failing learner ever stopping the plan.

The plan is a stand-in for the robot's: `go2pose` takes 0.5 s plus 0.8 s a metre, without
the simulation, so the navigation time spec of the paper finds its episodes in milliseconds.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import random
import shutil
from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np
import pytest
import skops.io
from sklearn.dummy import DummyRegressor
from sklearn.metrics import mean_absolute_error
from sklearn.neighbors import KNeighborsRegressor
from sklearn.tree import DecisionTreeRegressor

import roll_learn.problems
from roll_exec import EventLog, Executor, MemorySink, current_executor, pursue, routine, sleep
from roll_exec.prolog import PrologEventStore
from roll_exec.specs import bundled_spec, load_spec
from roll_learn import TRUSTED_TYPES, ConfigError, NotEnoughExperiences, save_model
from roll_learn.acquisition import ExperienceStore, Observer, acquire_experiences
from roll_learn.continual import LearningOptions, learn_continually, learn_in_plan, relearn_every
from roll_learn.errors import ModelFileError, UninformativeExperiences
from roll_learn.experience import Experience
from roll_learn.model_files import ModelHistory, read_model_file, save_model_file
from roll_learn.problems import learn, learning_problem, load_models, read_model, register, training_set

RAW, ABSTRACT = "navigation_time_exp", "navigation_time_abstract_exp"
TIME, MEAN = "go2pose_lifecycle_time_model", "go2pose_lifecycle_mean_model"


def problem_spec(kind: str, system: str) -> str:
    """A learning problem over the paper's navigation experiences, of its own kind."""
    return f"""\
learning_problem(
    function(model(go2pose, {kind})),
    use_experience(
        parent_experience(navigation_time_abstract_exp),
        anonymous_automaton([ begin([ dist = var(dist, begin), start_phi = var(start_phi, begin),
                                      end_phi = var(end_phi, begin) ]),
                              end([ navigation_time = var(navigation_time, end) ]) ]),
        [ experience_class(memory_experience, []) ]),
    learning_system({system}),
    input_conversion(generate(in_experience(navigation_time_exp), set_var(goal_pose), to(arg(goal)))),
    output_conversion(navigation_time)).
"""


@pytest.fixture(scope="module")
def specs(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("specs")
    load_spec(bundled_spec("navigation_time"))
    spec = folder / "lifecycle.pl"
    spec.write_text(problem_spec("lifecycle_time", "regression_tree, [min_samples_leaf(2)]")
                    + problem_spec("lifecycle_mean", "mean, []"))
    load_spec(spec)
    return spec


@routine
async def go2pose(goal: tuple) -> None:
    executor = current_executor()
    _, x, y, _ = executor.fluents["robot_pose"].value
    await sleep(0.5 + 0.8 * math.hypot(goal[1] - x, goal[2] - y))
    executor.fluent("robot_pose").set(goal)


async def errands(navigations: int, seed: int) -> str:
    rng = random.Random(seed)
    current_executor().fluent("robot_pose", ("pose", 0.0, 0.0, 0.0))
    for _ in range(navigations):
        await go2pose(("pose", rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(-3, 3)))
    return "errands done"


class Errands:
    """An executor without simulation whose navigations an observer stores under `folder`."""

    def __init__(self, folder: Path, run: str) -> None:
        self.memory = MemorySink()
        self.executor = Executor(tick=0.05, events=EventLog([PrologEventStore(run), self.memory]))
        self.store = ExperienceStore(folder)
        self.observer = Observer(run, [RAW], self.store)

    def run(self, *plans) -> object:
        return self.executor.run(pursue(*plans, acquire_experiences(self.observer)))


@pytest.fixture(scope="module")
def observed(specs, tmp_path_factory) -> Errands:
    errands_run = Errands(tmp_path_factory.mktemp("observed"), "lifecycle_observed")
    errands_run.run(errands(40, seed=1))
    return errands_run


def fresh_executor() -> Executor:
    executor = Executor()
    executor.fluent("robot_pose", ("pose", 0.0, 0.0, 0.0))
    return executor


def model_in_use(executor: Executor, kind: str = "lifecycle_time"):
    return executor.models.get("go2pose", kind)


# -- the model file -------------------------------------------------------------------------

def test_a_saved_model_holds_the_estimator_with_its_record(observed, specs, tmp_path) -> None:
    result = learn(TIME, observed.store, fresh_executor(), models_dir=tmp_path)
    assert result.model_path == tmp_path / f"{TIME}.skops"
    estimator, record = read_model_file(result.model_path)
    assert record == result.record
    assert (record.problem, record.routine, record.kind) == (TIME, "go2pose", "lifecycle_time")
    assert (record.inputs, record.outputs) == (("dist", "start_phi", "end_phi"), ("navigation_time",))
    assert record.spec_file == str(specs) and record.spec_sha256 == hashlib.sha256(specs.read_bytes()).hexdigest()
    navigation = bundled_spec("navigation_time")
    digest = hashlib.sha256(navigation.read_bytes()).hexdigest()
    assert record.experience_specs == ((RAW, str(navigation), digest), (ABSTRACT, str(navigation), digest))
    assert (record.system, record.system_options) == ("regression_tree", {"min_samples_leaf": 2})
    stored = {e.key for e in observed.store[ABSTRACT].retrieve()}
    assert set(record.experiences) | set(record.held_out) == stored and len(stored) == 40
    assert not set(record.experiences) & set(record.held_out) and len(record.held_out) == 10
    validation = result.validation
    assert record.validation_error == mean_absolute_error(validation.y, estimator.predict(validation.X)) > 0.0
    assert datetime.now(UTC) - datetime.fromisoformat(record.learned_at) < timedelta(minutes=5)
    assert np.array_equal(estimator.predict(validation.X), result.model.predict(validation.X))
    # loaded without executing code: skops needs to trust nothing beyond roll's list
    assert set(skops.io.get_untrusted_types(file=result.model_path)) <= set(TRUSTED_TYPES)


def test_models_saved_by_one_executor_are_registered_by_the_next_on_start(observed, tmp_path) -> None:
    first = fresh_executor()
    time_model = learn(TIME, observed.store, first, models_dir=tmp_path)
    mean_model = learn(MEAN, observed.store, first, models_dir=tmp_path)
    restarted = fresh_executor()
    report = load_models(tmp_path, restarted, [TIME, MEAN, "go2pose_time_model"])
    assert set(report.registered) == {TIME, MEAN} and not report.refused
    assert report.missing == ["go2pose_time_model"]
    loaded = model_in_use(restarted)
    assert loaded is report.registered[TIME] and loaded.record == time_model.record
    goal = ("pose", 2.0, -1.0, 0.5)
    assert loaded(goal=goal) == model_in_use(first)(goal=goal)
    assert model_in_use(restarted, "lifecycle_mean")(goal=goal) == pytest.approx(float(np.mean(mean_model.training.y)))


def test_a_model_of_another_problem_is_refused_and_the_others_still_load(observed, tmp_path) -> None:
    learn(MEAN, observed.store, fresh_executor(), models_dir=tmp_path)
    shutil.copy(tmp_path / f"{MEAN}.skops", tmp_path / f"{TIME}.skops")
    executor = fresh_executor()
    report = load_models(tmp_path, executor, [TIME, MEAN])
    assert report.refused == {TIME: f"{tmp_path / f'{TIME}.skops'}: is a model of {MEAN}, not of {TIME}"}
    assert set(report.registered) == {MEAN} and model_in_use(executor) is None
    with pytest.raises(ModelFileError) as error:
        read_model(tmp_path / f"{TIME}.skops", TIME)
    assert isinstance(error.value, ConfigError) and error.value.path == str(tmp_path / f"{TIME}.skops")


def test_a_model_of_an_older_version_of_its_spec_is_refused(observed, tmp_path) -> None:
    spec = tmp_path / "changing.pl"
    spec.write_text(problem_spec("changing_time", "regression_tree, [min_samples_leaf(2)]"))
    load_spec(spec)
    problem = "go2pose_changing_time_model"
    executor = fresh_executor()
    learned = learn(problem, observed.store, executor, models_dir=tmp_path)
    spec.write_text(problem_spec("changing_time", "regression_tree, [min_samples_leaf(4)]"))
    load_spec(spec)
    report = load_models(tmp_path, fresh_executor(), [problem])
    message = report.refused[problem]
    assert message.startswith(f"{tmp_path / f'{problem}.skops'}: was learned with another version of the spec "
                              f"of {problem}: {spec} had sha256 {learned.record.spec_sha256[:12]}")
    assert message.endswith(f"learn {problem} again") and not report.registered
    relearned = learn(problem, observed.store, executor, models_dir=tmp_path)  # the stale model does not compete
    assert relearned.replaced and relearned.previous_error is None and "another version" in relearned.reason
    assert relearned.record.system_options == {"min_samples_leaf": 4}


class Unknown:
    """A type no model file of roll holds."""


def bare_estimator(path: Path) -> str:
    save_model(DecisionTreeRegressor().fit([[0.0], [1.0]], [0.0, 1.0]), path)
    return "is not a roll model file: it holds a DecisionTreeRegressor, with no record of what it was learned from"


def untrusted(path: Path) -> str:
    skops.io.dump({"format": "roll-model", "format_version": 1, "estimator": Unknown(), "record": {}}, path)
    return "holds types roll does not trust, so it is not loaded"


def garbage(path: Path) -> str:
    path.write_bytes(b"not a model at all")
    return "is not a readable model file (BadZipFile"


def truncated(path: Path) -> str:
    content = path.read_bytes()
    path.write_bytes(content[: len(content) // 2])
    return "is not a readable model file ("


@pytest.mark.parametrize("damage", [garbage, truncated, bare_estimator, untrusted])
def test_a_corrupt_file_or_one_that_is_not_a_model_is_refused(observed, tmp_path, damage) -> None:
    learn(TIME, observed.store, fresh_executor(), models_dir=tmp_path)
    learn(MEAN, observed.store, fresh_executor(), models_dir=tmp_path)
    path = tmp_path / f"{TIME}.skops"
    expected = damage(path)
    with pytest.raises(ModelFileError) as error:
        read_model(path, TIME)
    assert str(error.value).startswith(f"{path}: {expected}")
    executor = fresh_executor()
    report = load_models(tmp_path, executor, [TIME, MEAN])
    assert report.refused[TIME] == str(error.value)
    assert model_in_use(executor) is None and model_in_use(executor, "lifecycle_mean") is not None


def another_problem(path: Path) -> str:
    shutil.copy(path.with_name(f"{MEAN}.skops"), path)
    return f"is a model of {MEAN}, not of {TIME}"


def older_spec(path: Path) -> str:
    estimator, record = read_model_file(path)
    save_model_file(estimator, dataclasses.replace(record, spec_sha256="0" * 64), path)
    return f"was learned with another version of the spec of {TIME}"


@pytest.mark.parametrize("damage", [garbage, truncated, bare_estimator, untrusted, another_problem, older_spec])
def test_a_file_refused_on_loading_leaves_the_registered_model_in_use(observed, tmp_path, damage) -> None:
    executor = fresh_executor()
    in_use = learn(TIME, observed.store, executor, models_dir=tmp_path / "running").function
    learn(TIME, observed.store, fresh_executor(), models_dir=tmp_path)
    learn(MEAN, observed.store, fresh_executor(), models_dir=tmp_path)
    expected = damage(tmp_path / f"{TIME}.skops")
    report = load_models(tmp_path, executor, [TIME, MEAN])
    assert report.refused[TIME].startswith(f"{tmp_path / f'{TIME}.skops'}: {expected}")
    assert model_in_use(executor) is in_use and list(report.registered) == [MEAN]
    assert in_use(goal=("pose", 1.0, 1.0, 0.0)) > 0.0


def test_a_problem_whose_spec_is_not_loaded_is_refused_by_name(tmp_path) -> None:
    report = load_models(tmp_path, fresh_executor(), ["go2pose_unheard_of_model"])
    assert report.refused == {"go2pose_unheard_of_model": f"{tmp_path / 'go2pose_unheard_of_model.skops'}: no "
                                                          "learning problem 'go2pose_unheard_of_model' is loaded: "
                                                          "load its spec first"}


# -- replace only if better -----------------------------------------------------------------

def oracle(result) -> KNeighborsRegressor:
    """Fit on every experience, held-out ones too: no model validates better than it."""
    X = np.vstack([result.training.X, result.validation.X])
    return KNeighborsRegressor(n_neighbors=1).fit(X, np.concatenate([result.training.y, result.validation.y]))


def test_a_worse_model_does_not_replace_the_one_in_use(observed, tmp_path) -> None:
    executor = fresh_executor()
    first = learn(TIME, observed.store, executor, models_dir=tmp_path)
    better = oracle(first)
    register(first.problem, better, executor, first.record, first.model_path)
    second = learn(TIME, observed.store, executor, models_dir=tmp_path)
    assert not second.replaced and model_in_use(executor).model is better
    assert second.previous_error == 0.0 < second.validation_error == first.validation_error
    assert second.record.held_out == first.record.held_out  # validated on the same experiences
    assert "worse than the model in use" in second.reason
    assert read_model_file(tmp_path / f"{TIME}.skops")[1] == first.record  # the file in use is untouched


def test_an_equal_model_is_kept_and_one_better_beyond_noise_replaces_the_one_in_use(observed, tmp_path) -> None:
    executor = fresh_executor()
    first = learn(TIME, observed.store, executor, models_dir=tmp_path)
    equal = learn(TIME, observed.store, executor, models_dir=tmp_path)
    assert not equal.replaced and equal.previous_error == equal.validation_error == first.validation_error
    assert "not better beyond noise on the same 10 held-out experiences (paired t-test p = 1" in equal.reason
    assert model_in_use(executor).model is first.model
    worse = DummyRegressor(strategy="constant", constant=100.0).fit([[0.0, 0.0, 0.0]], [100.0])
    register(first.problem, worse, executor, first.record)
    better = learn(TIME, observed.store, executor, models_dir=tmp_path)
    assert better.replaced and better.previous_error > 90.0 > better.validation_error
    assert "better beyond noise, replaced" in better.reason
    assert model_in_use(executor).model is better.model
    assert read_model_file(tmp_path / f"{TIME}.skops")[1] == better.record


def test_new_experiences_join_the_held_out_set_the_model_in_use_never_saw(observed, specs, tmp_path) -> None:
    later = ExperienceStore(tmp_path)
    stored = observed.store[ABSTRACT].retrieve()
    later[ABSTRACT].store(stored[:20])
    executor = fresh_executor()
    first = learn(TIME, later, executor, models_dir=tmp_path)
    later[ABSTRACT].store(stored[20:])
    second = learn(TIME, later, executor, models_dir=tmp_path)
    new_held_out = set(second.record.held_out) - set(first.record.held_out)
    assert set(first.record.held_out) <= set(second.record.held_out) and len(new_held_out) == 5
    assert not new_held_out & set(first.record.experiences)  # unseen by the model it is compared with
    assert not set(second.record.held_out) & set(second.record.experiences)


def test_the_history_keeps_every_model_and_its_error(observed, tmp_path) -> None:
    executor = fresh_executor()
    first = learn(TIME, observed.store, executor, models_dir=tmp_path)
    register(first.problem, oracle(first), executor, first.record)
    kept = learn(TIME, observed.store, executor, models_dir=tmp_path)
    with pytest.raises(NotEnoughExperiences):
        learn(TIME, observed.store, executor, 100, models_dir=tmp_path)
    learn(MEAN, observed.store, executor, models_dir=tmp_path)
    entries = ModelHistory(tmp_path).entries(TIME)  # read back from history.jsonl
    assert [e.outcome for e in entries] == ["registered", "kept", "failed"]
    assert [e.validation_error for e in entries] == [first.validation_error, kept.validation_error, None]
    assert [e.previous_error for e in entries] == [None, 0.0, None]
    assert entries[2].reason == f"NotEnoughExperiences: learning {TIME} needs at least 100 experiences, has 40"
    assert (entries[0].training, entries[0].held_out) == (30, 10)
    for entry, result in zip(entries[:2], [first, kept], strict=True):
        assert read_model_file(tmp_path / entry.file)[1] == result.record
    assert [e.problem for e in ModelHistory(tmp_path).entries()] == [TIME, TIME, TIME, MEAN]
    with (tmp_path / "history.jsonl").open("a") as history:
        history.write('{"problem": "cut short by a kill\n')
    assert len(ModelHistory(tmp_path).entries()) == 4


# -- bad input --------------------------------------------------------------------------------

def hand_made(folder: Path, times: list[float], begin: dict | None = None) -> ExperienceStore:
    """A store whose navigation experiences are written by hand, not observed."""
    store = ExperienceStore(folder)
    store[ABSTRACT].store(
        Experience(("by_hand", i), float(i), float(i) + t,
                   begin if begin is not None else {"dist": t, "start_phi": 0.1 * i, "end_phi": 0.0},
                   {"navigation_time": t})
        for i, t in enumerate(times))
    return store


@pytest.fixture()
def in_use(observed, tmp_path):
    """An executor whose time model was learned before the bad input comes."""
    executor = fresh_executor()
    learned = learn(TIME, observed.store, executor, models_dir=tmp_path / "models")
    return executor, learned.function


def test_too_few_experiences_name_the_problem_and_keep_the_model_in_use(specs, tmp_path, in_use) -> None:
    executor, function = in_use
    store = hand_made(tmp_path, [1.0, 2.0, 3.0])
    with pytest.raises(NotEnoughExperiences, match=f"^learning {TIME} needs at least 10 experiences, has 3$"):
        learn(TIME, store, executor)
    assert model_in_use(executor) is function


def test_constant_targets_are_refused_as_nothing_to_learn(specs, tmp_path, in_use) -> None:
    executor, function = in_use
    store = hand_made(tmp_path, [2.5] * 12)
    with pytest.raises(UninformativeExperiences) as error:
        learn(TIME, store, executor)
    assert str(error.value) == (f"learning {TIME}: all 9 experiences to learn from have navigation_time = 2.5; "
                                "there is nothing to learn")
    assert isinstance(error.value, NotEnoughExperiences) and model_in_use(executor) is function


def test_experiences_with_missing_features_are_left_out_and_said_why(specs, tmp_path, in_use) -> None:
    executor, function = in_use
    store = hand_made(tmp_path, [1.0 + i for i in range(12)], begin={"dist": 1.0, "end_phi": 0.0})
    with pytest.raises(NotEnoughExperiences) as error:
        learn(TIME, store, executor)
    assert str(error.value).startswith(f"learning {TIME} needs at least 10 experiences, has 0 "
                                       "(12 more left out: ('by_hand', 0): start_phi is missing; ")
    assert model_in_use(executor) is function


@pytest.mark.parametrize(("bad", "why"), [({"dist": math.nan}, "dist is nan"), ({"dist": math.inf}, "dist is inf"),
                                           ({"dist": "far"}, "dist is 'far', not a number")])
def test_features_that_are_no_finite_number_leave_too_few_and_the_model_in_use_stays(specs, tmp_path, in_use, bad,
                                                                                     why) -> None:
    executor, function = in_use
    good = {"dist": 1.0, "start_phi": 0.0, "end_phi": 0.0}
    store = ExperienceStore(tmp_path)
    store[ABSTRACT].store(Experience(("by_hand", i), float(i), float(i) + 1.0 + i, good if i < 8 else {**good, **bad},
                                     {"navigation_time": 1.0 + i}) for i in range(12))
    with pytest.raises(NotEnoughExperiences) as error:
        learn(TIME, store, executor)
    assert str(error.value).startswith(f"learning {TIME} needs at least 10 experiences, has 8 "
                                       f"(4 more left out: ('by_hand', 8): {why}; ")
    assert model_in_use(executor) is function


def test_nan_features_give_no_training_row(specs) -> None:
    problem = learning_problem(TIME)
    good = {"dist": 1.0, "start_phi": 0.0, "end_phi": 0.0}
    experiences = [Experience(("by_hand", 0), 0.0, 1.0, good, {"navigation_time": 1.0}),
                   Experience(("by_hand", 1), 0.0, 1.0, {**good, "dist": math.nan}, {"navigation_time": 1.0}),
                   Experience(("by_hand", 2), 0.0, 1.0, good, {"navigation_time": math.inf}),
                   Experience(("by_hand", 3), 0.0, 1.0, {**good, "end_phi": "left"}, {"navigation_time": 1.0})]
    rows = training_set(problem, experiences)
    assert rows.keys() == [("by_hand", 0)] and rows.X.tolist() == [[1.0, 0.0, 0.0]]
    assert rows.left_out == [(("by_hand", 1), "dist is nan"), (("by_hand", 2), "navigation_time is inf"),
                             (("by_hand", 3), "end_phi is 'left', not a number")]


def test_a_learning_system_option_the_spec_gets_wrong_names_its_file_and_line(observed, tmp_path, in_use) -> None:
    executor, function = in_use
    spec = tmp_path / "misconfigured.pl"
    spec.write_text("% a learning system option that does not exist\n"
                    + problem_spec("misconfigured_time", "regression_tree, [min_leaf(2)]"))
    load_spec(spec)
    with pytest.raises(ConfigError) as error:
        learn("go2pose_misconfigured_time_model", observed.store, executor)
    assert str(error.value).startswith(f"{spec}:2: learning problem go2pose_misconfigured_time_model: "
                                       "learning system regression_tree has no option min_leaf")
    assert model_in_use(executor) is function


# -- learning while the plan runs ------------------------------------------------------------

def test_the_continual_loop_relearns_every_n_new_experiences_with_its_curve(specs, tmp_path) -> None:
    errands_run = Errands(tmp_path, "lifecycle_continual")
    options = LearningOptions(models_dir=tmp_path / "models")
    curve = learn_continually(errands_run.executor, errands(40, seed=2), errands_run.observer, TIME, every=10,
                              options=options)
    points = curve.points
    assert [p.experiences for p in points] == [10, 20, 30] and all(p.error is None for p in points)
    assert [p.training + p.held_out for p in points] == [10, 20, 30]
    # the held-out set grows with the experiences the model in use never saw: a quarter of them
    assert [p.held_out for p in points] == [2, 4, 6 if points[1].replaced else 7]
    assert points[0].replaced and points[0].previous_error is None
    for point in points[1:]:  # replaced only when better, on the same held-out experiences
        assert not point.replaced or point.validation_error < point.previous_error
    assert curve.errors() == [(p.experiences, p.validation_error) for p in points]
    history = ModelHistory(tmp_path / "models").entries(TIME)
    assert [e.validation_error for e in history] == [p.validation_error for p in points]
    last_registered = [e for e in history if e.outcome == "registered"][-1]
    assert model_in_use(errands_run.executor).record == read_model_file(tmp_path / "models" / last_registered.file)[1]
    relearnings = [e for e in errands_run.memory.events if e[0] == "task_begin" and e[5] == "relearn"]
    assert len(relearnings) == 3  # each re-learning is a routine in the task tree


def test_a_failing_relearn_leaves_the_old_model_and_the_plan_running(specs, tmp_path, monkeypatch, caplog) -> None:
    fits = []
    real_fit = roll_learn.problems.fit_learner

    def crashing_on_the_third(*args, **kwargs):
        fits.append(1)
        if len(fits) == 3:
            raise RuntimeError("the learner crashed")
        return real_fit(*args, **kwargs)

    monkeypatch.setattr(roll_learn.problems, "fit_learner", crashing_on_the_third)
    errands_run = Errands(tmp_path, "lifecycle_failing")
    relearning = relearn_every(10, TIME, errands_run.store, options=LearningOptions(models_dir=tmp_path / "m"))
    outcome = errands_run.run(errands(50, seed=3), relearning.loop())
    assert outcome == "errands done"
    points = relearning.curve.points
    assert [p.experiences for p in points] == [10, 20, 30, 40]
    assert [p.error for p in points] == [None, None, "RuntimeError: the learner crashed", None]
    assert "learning go2pose_lifecycle_time_model failed, the model in use stays" in caplog.text
    history = ModelHistory(tmp_path / "m").entries(TIME)
    assert [e.outcome for e in history][2] == "failed"
    # the fourth was compared with the model in use before the third failed, on its own held-out set
    in_use_before = history[1] if history[1].outcome == "registered" else history[0]
    estimator, _ = read_model_file(tmp_path / "m" / in_use_before.file)
    _, fourth = read_model_file(tmp_path / "m" / history[3].file)
    held_out = training_set(learning_problem(TIME), errands_run.store[ABSTRACT].retrieve()).subset(fourth.held_out)
    assert points[3].previous_error == mean_absolute_error(held_out.y, estimator.predict(held_out.X))


def test_learn_in_plan_never_fails_the_plan(specs, tmp_path) -> None:
    errands_run = Errands(tmp_path, "lifecycle_in_plan")

    async def plan() -> tuple:
        too_early = await learn_in_plan(TIME, errands_run.store)  # nothing observed yet
        await errands(12, seed=4)
        await sleep(1.5)  # the observer stores the last episodes
        return too_early, await learn_in_plan(TIME, errands_run.store)

    too_early, learned = errands_run.run(plan())
    assert too_early is None
    assert learned is not None and learned.replaced == (not learned.refused)
    # the first model is in use unless it was no better than predicting the mean
    assert model_in_use(errands_run.executor) is learned.function
    assert (learned.function is None) == learned.refused
