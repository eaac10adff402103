"""Learning systems: the model tree against WEKA, every system on small problems, the structures
they learn from, systems users register, and model files."""

import json
from pathlib import Path

import numpy as np
import pytest
import skops.io
from sklearn.dummy import DummyClassifier, DummyRegressor
from sklearn.exceptions import ConvergenceWarning
from sklearn.linear_model import LogisticRegression
from sklearn.metrics import accuracy_score, mean_absolute_error
from sklearn.neighbors import KNeighborsRegressor
from sklearn.neural_network import MLPClassifier, MLPRegressor
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.tree import DecisionTreeClassifier, DecisionTreeRegressor
from sklearn.utils.estimator_checks import parametrize_with_checks

from roll_learn import (
    LEARNING_SYSTEMS,
    TRUSTED_TYPES,
    ConfigError,
    ExperienceStructure,
    ModelTreeRegressor,
    NotEnoughExperiences,
    RollError,
    StructureMismatch,
    check_structure,
    class_probability,
    compare_to_mean,
    fit_learner,
    fitting_systems,
    load_model,
    make_learner,
    register_learning_system,
    save_model,
    structure_of,
)
from roll_learn.errors import UninformativeExperiences
from roll_learn.model_checks import DamagedModel

REFERENCE = json.loads((Path(__file__).parent / "fixtures" / "m5p_weka_reference.json").read_text())
REGRESSORS = ["regression_tree", "model_tree", "neural_network", "mean"]
CLASSIFIERS = ["classification_tree", "neural_network_classifier", "majority_class"]


def linear_data(n, seed):
    """y = 2 * x0 + x1, x2 irrelevant."""
    X = np.random.default_rng(seed).uniform(0.0, 10.0, size=(n, 3))
    return X, 2 * X[:, 0] + X[:, 1]


def piecewise_data(n, seed):
    """A roof in x0 (up to 5, then down) plus x1 / 2, x2 irrelevant, a little noise."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(0.0, 10.0, size=(n, 3))
    y = np.where(X[:, 0] < 5, 2 * X[:, 0], 20 - 2 * X[:, 0]) + 0.5 * X[:, 1]
    return X, y + rng.normal(0.0, 0.3, n)


def success_data(n, seed):
    """A grasp succeeds (True) when the object is near, x0 < 4, in 90% of the cases."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(0.0, 10.0, size=(n, 2))
    return X, (X[:, 0] < 4) ^ (rng.uniform(size=n) < 0.1)


@pytest.fixture
def own_table():
    """Registrations a test makes are undone after it."""
    saved = dict(LEARNING_SYSTEMS)
    yield LEARNING_SYSTEMS
    LEARNING_SYSTEMS.clear()
    LEARNING_SYSTEMS.update(saved)


# --- the model tree -------------------------------------------------------------------------

# Two checks are about input containers roll never passes (pandas frames, the array API), and
# need packages roll does not install: they would only be skipped, so they are left out.
_INPUT_CONTAINER_CHECKS = {"check_array_api_input", "check_regressor_data_not_an_array"}
_MODEL_TREE_CHECKS = parametrize_with_checks(
    [ModelTreeRegressor(), ModelTreeRegressor(pruning=False, smoothing=False),
     ModelTreeRegressor(regression_tree=True, min_samples_split=10)])


@pytest.mark.parametrize(
    _MODEL_TREE_CHECKS.args[0],
    [case for case in _MODEL_TREE_CHECKS.args[1]
     if getattr(case[1], "func", case[1]).__name__ not in _INPUT_CONTAINER_CHECKS],
    **_MODEL_TREE_CHECKS.kwargs)
def test_the_model_tree_follows_the_sklearn_protocol(estimator, check):
    check(estimator)


WEKA_FLAGS = {"-U": {"smoothing": False}, "-N": {"pruning": False}, "-R": {"regression_tree": True}}


def parameters_of(weka_options):
    parameters, options = {}, list(weka_options)
    while options:
        option = options.pop(0)
        if option == "-M":
            parameters["min_samples_split"] = int(options.pop(0))
        else:
            parameters.update(WEKA_FLAGS[option])
    return parameters


@pytest.mark.parametrize("fit", REFERENCE["fits"], ids=lambda f: f"{f['data']}{''.join(f['weka_options'])}")
def test_the_model_tree_predicts_what_weka_m5p_predicts(fit):
    # tests/weka/make_m5p_reference.py made these with WEKA 3.8.7
    data = REFERENCE["datasets"][fit["data"]]
    tree = ModelTreeRegressor(**parameters_of(fit["weka_options"])).fit(data["X"], data["y"])
    assert tree.predict(data["X_test"]) == pytest.approx(fit["predictions"], abs=1e-9)


def test_the_model_tree_beats_a_regression_tree_of_its_depth_on_a_piecewise_linear_target():
    X, y = piecewise_data(500, seed=1)
    X_test, y_test = piecewise_data(500, seed=2)

    def error(model):
        return mean_absolute_error(y_test, model.fit(X, y).predict(X_test))

    unsmoothed = ModelTreeRegressor(smoothing=False).fit(X, y)
    same_depth = DecisionTreeRegressor(max_depth=unsmoothed.get_depth(), random_state=0)
    assert error(unsmoothed) < 0.5 * error(same_depth)  # 0.29 against 0.68; the noise alone is 0.24
    # Smoothing blends in the root's one straight line across the roof's ridge (WEKA's M5P does
    # the same: 0.47 here), still far better than a regression tree of as many leaves.
    smoothed = ModelTreeRegressor().fit(X, y)
    assert error(smoothed) < 0.5 * error(DecisionTreeRegressor(max_leaf_nodes=smoothed.n_leaves_, random_state=0))


def test_pruning_leaves_fewer_leaves_and_regression_tree_constant_ones():
    X, y = piecewise_data(300, seed=1)
    pruned, unpruned = ModelTreeRegressor().fit(X, y), ModelTreeRegressor(pruning=False).fit(X, y)
    assert pruned.n_leaves_ < unpruned.n_leaves_
    constant = ModelTreeRegressor(regression_tree=True).fit(X, y)
    assert not constant.coef_.any()


def test_smoothing_blends_a_leaf_with_the_models_above_it():
    X, y = piecewise_data(300, seed=1)
    smoothed = ModelTreeRegressor().fit(X, y)
    unsmoothed = ModelTreeRegressor(smoothing=False).fit(X, y)
    assert smoothed.n_leaves_ == unsmoothed.n_leaves_
    assert not np.allclose(smoothed.predict(X), unsmoothed.predict(X))
    assert np.allclose(ModelTreeRegressor(smoothing_constant=0.0).fit(X, y).predict(X), unsmoothed.predict(X))


def test_fewer_than_four_examples_are_one_leaf_predicting_their_mean():
    tree = ModelTreeRegressor().fit([[0.0], [1.0], [2.0]], [1.0, 2.0, 6.0])
    assert tree.n_leaves_ == 1 and tree.predict([[10.0]]).tolist() == [pytest.approx(3.0)]


# --- make_learner ---------------------------------------------------------------------------

def test_regression_tree_gets_its_options_and_random_state_0():
    tree = make_learner("regression_tree", {"min_samples_leaf": 3, "max_depth": 4})
    assert isinstance(tree, DecisionTreeRegressor)
    assert (tree.min_samples_leaf, tree.max_depth, tree.random_state) == (3, 4, 0)


def test_model_tree_gets_its_options():
    tree = make_learner("model_tree", {"smoothing": False, "min_samples_split": 8})
    assert isinstance(tree, ModelTreeRegressor)
    assert (tree.smoothing, tree.pruning, tree.min_samples_split) == (False, True, 8)


@pytest.mark.parametrize(("system", "network"), [("neural_network", MLPRegressor),
                                                  ("neural_network_classifier", MLPClassifier)])
def test_neural_networks_are_scaled_mlps_with_their_options(system, network):
    pipeline = make_learner(system, {"hidden_layer_sizes": [8], "max_iter": 50})
    assert isinstance(pipeline, Pipeline)
    scale, mlp = (step for _, step in pipeline.steps)
    assert isinstance(scale, StandardScaler) and isinstance(mlp, network)
    assert (mlp.hidden_layer_sizes, mlp.max_iter, mlp.random_state) == ([8], 50, 0)
    assert make_learner(system, {}).named_steps["mlp"].max_iter == 2000


def test_the_averages_are_sklearn_dummies_without_options():
    mean, majority = make_learner("mean", {}), make_learner("majority_class", {})
    assert isinstance(mean, DummyRegressor) and mean.strategy == "mean"
    assert isinstance(majority, DummyClassifier) and majority.strategy == "prior"
    with pytest.raises(ConfigError, match="mean has no option strategy; its options: none"):
        make_learner("mean", {"strategy": "median"})


def test_classification_tree_is_a_decision_tree_classifier():
    tree = make_learner("classification_tree", {"max_depth": 3})
    assert isinstance(tree, DecisionTreeClassifier) and (tree.max_depth, tree.random_state) == (3, 0)


def test_unknown_learning_system_names_the_known_ones():
    with pytest.raises(ConfigError) as error:
        make_learner("svm", {})
    assert str(error.value) == ("unknown learning system 'svm'; known: classification_tree, majority_class, "
                                "mean, model_tree, neural_network, neural_network_classifier, regression_tree")


def test_unknown_option_names_the_known_ones():
    with pytest.raises(ConfigError) as error:
        make_learner("regression_tree", {"min_leaf": 3})
    message = str(error.value)
    assert message.startswith("learning system regression_tree has no option min_leaf; its options: ")
    assert "max_depth" in message and "min_samples_leaf" in message


def test_make_learner_gives_a_new_estimator_each_call():
    assert make_learner("regression_tree", {}) is not make_learner("regression_tree", {})


# --- fit_learner: every system on a small problem -------------------------------------------

@pytest.mark.filterwarnings("ignore", category=ConvergenceWarning)
@pytest.mark.parametrize("system", REGRESSORS)
def test_every_regressor_learns_a_piecewise_linear_target_at_least_as_well_as_the_mean(system):
    X, y = piecewise_data(300, seed=1)
    X_test, y_test = piecewise_data(200, seed=2)
    model = fit_learner(system, {}, X, y, problem_id="roof")
    result = compare_to_mean(model, X, y, X_test, y_test)
    if system == "mean":
        assert result["model_mae"] == pytest.approx(result["mean_mae"])
    else:
        assert result["model_mae"] < 0.5 * result["mean_mae"]


@pytest.mark.filterwarnings("ignore", category=ConvergenceWarning)
@pytest.mark.parametrize("system", CLASSIFIERS)
def test_every_classifier_predicts_success_at_least_as_well_as_the_majority_with_probabilities(system):
    X, y = success_data(300, seed=1)
    X_test, y_test = success_data(200, seed=2)
    model = fit_learner(system, {}, X, y, problem_id="grasp")
    majority = accuracy_score(y_test, np.full(len(y_test), np.mean(y) > 0.5))
    accuracy = accuracy_score(y_test, model.predict(X_test))
    assert accuracy == pytest.approx(majority) if system == "majority_class" else accuracy > majority + 0.15
    success = class_probability(model, X_test, True)
    assert success.shape == (len(y_test),) and ((0.0 <= success) & (success <= 1.0)).all()
    assert success + class_probability(model, X_test, False) == pytest.approx(np.ones(len(y_test)))


def test_the_majority_class_gives_each_class_its_frequency_as_probability():
    model = fit_learner("majority_class", {}, [[0.0]] * 4, ["succeeded", "failed", "succeeded", "succeeded"],
                        problem_id="p", min_examples=4)
    assert model.predict([[9.0]]).tolist() == ["succeeded"]
    assert class_probability(model, [[9.0]], "succeeded").tolist() == [0.75]
    with pytest.raises(ValueError, match=r"knows the classes \['failed', 'succeeded'\], not 'success'"):
        class_probability(model, [[9.0]], "success")


def test_a_regression_tree_learns_a_linear_function_better_than_the_mean():
    X_train, y_train = linear_data(400, seed=1)
    X_test, y_test = linear_data(100, seed=2)
    tree = fit_learner("regression_tree", {"min_samples_leaf": 3}, X_train, y_train, problem_id="linear")
    result = compare_to_mean(tree, X_train, y_train, X_test, y_test)
    assert (result["n_train"], result["n_test"]) == (400, 100)
    assert result["mean_mae"] > 4.0 and result["model_mae"] < 0.25 * result["mean_mae"]


def test_compare_to_mean_computes_both_errors_on_the_test_set():
    tree = DecisionTreeRegressor().fit([[0.0], [1.0]], [1.0, 3.0])
    result = compare_to_mean(tree, [[0.0], [1.0]], [1.0, 3.0], [[0.0], [1.0]], [1.0, 4.0])
    assert result == {"model_mae": 0.5, "mean_mae": 1.5, "n_train": 2, "n_test": 2}


def test_nominal_inputs_are_one_hot_encoded_for_the_estimator():
    rng = np.random.default_rng(0)
    arms = rng.choice(["left", "right"], 60)
    X = np.empty((60, 2), dtype=object)
    X[:, 0], X[:, 1] = rng.uniform(0.0, 1.0, 60), arms
    y = X[:, 0].astype(float) + np.where(arms == "left", 0.0, 5.0)  # the right arm is slower
    model = fit_learner("model_tree", {}, X, y, problem_id="arm_time")
    assert model.predict(np.array([[0.5, "left"], [0.5, "right"]], dtype=object)) == pytest.approx([0.5, 5.5], abs=0.1)


# --- fit_learner: what cannot be learned ----------------------------------------------------

def test_too_few_experiences_say_which_problem_and_how_many():
    X, y = linear_data(3, seed=0)
    with pytest.raises(NotEnoughExperiences) as error:
        fit_learner("regression_tree", {}, X, y, problem_id="go2pose_time_model")
    assert str(error.value) == "learning go2pose_time_model needs at least 10 experiences, has 3"
    assert isinstance(error.value, RollError)


def test_min_examples_sets_how_many_are_enough():
    X, y = linear_data(3, seed=0)
    with pytest.raises(NotEnoughExperiences, match="needs at least 4 experiences, has 3"):
        fit_learner("mean", {}, X, y, problem_id="p", min_examples=4)
    model = fit_learner("mean", {}, X, y, problem_id="p", min_examples=3)
    assert model.predict(X[:1]).tolist() == [pytest.approx(y.mean())]


@pytest.mark.parametrize(("system", "y", "shown"), [("model_tree", [2.5] * 12, "y1 = 2.5"),
                                                     ("classification_tree", [True] * 12, "y1 = True")])
def test_constant_targets_leave_nothing_to_learn(system, y, shown):
    X, _ = linear_data(12, seed=0)
    with pytest.raises(UninformativeExperiences) as error:
        fit_learner(system, {}, X, np.array(y), problem_id="p")
    assert str(error.value) == f"learning p: all 12 experiences to learn from have {shown}; there is nothing to learn"
    assert isinstance(error.value, NotEnoughExperiences)


def test_configuration_errors_come_before_counting_experiences():
    with pytest.raises(ConfigError, match="unknown learning system"):
        fit_learner("svm", {}, [], [], problem_id="p")
    structure = ExperienceStructure({"dist": "numeric"}, {"arm": "nominal"})
    with pytest.raises(StructureMismatch):
        fit_learner("regression_tree", {}, [], [], problem_id="p", structure=structure)


def test_a_bad_option_value_is_a_config_error_naming_the_system():
    X, y = linear_data(20, seed=0)
    with pytest.raises(ConfigError, match="^learning system model_tree refused its options: The 'min_samples_split'"):
        fit_learner("model_tree", {"min_samples_split": 0}, X, y, problem_id="p")


def test_a_nominal_output_for_a_regressor_is_refused_naming_what_to_change():
    X = linear_data(20, seed=0)[0]
    with pytest.raises(StructureMismatch) as error:
        fit_learner("regression_tree", {}, X, ["left", "right"] * 10, problem_id="p")
    assert str(error.value) == ('learning system regression_tree needs numeric outputs; got nominal output y1: '
                                'write y1 as a number in the abstraction, or learning_system(classification_tree, '
                                '[]) instead (neural_network_classifier or majority_class would do too)')
    mismatch = error.value
    assert (mismatch.system, mismatch.needs, mismatch.got) == ("regression_tree", "numeric outputs", "nominal output y1")
    assert isinstance(mismatch, ConfigError)


def test_a_numeric_output_for_a_classifier_is_refused_naming_what_to_change():
    structure = ExperienceStructure({"dist": "numeric"}, {"navigation_time": "numeric"})
    with pytest.raises(StructureMismatch) as error:
        check_structure("classification_tree", structure)
    assert str(error.value) == ('learning system classification_tree needs nominal outputs; got numeric output '
                                'navigation_time: write navigation_time as a symbol in the abstraction, e.g. '
                                'if(X > 10, "long", "short"), or learning_system(regression_tree, []) instead '
                                '(model_tree, neural_network or mean would do too)')


def test_two_outputs_for_the_model_tree_are_refused():
    structure = ExperienceStructure({"dist": "numeric"}, {"rot": "numeric", "trans": "numeric"})
    with pytest.raises(StructureMismatch) as error:
        check_structure("model_tree", structure)
    assert str(error.value) == ("learning system model_tree needs one output; got 2 (rot, trans): write a learning "
                                "problem for each output, or learning_system(regression_tree, []) instead "
                                "(neural_network or mean would do too)")
    X, _ = linear_data(20, seed=0)
    model = fit_learner("regression_tree", {}, X, np.column_stack([X[:, 0], X[:, 1]]), problem_id="p")
    assert model.predict(X[:1]).shape == (1, 2)


def test_an_experience_with_sub_automata_is_refused():
    structure = ExperienceStructure({"dist": "numeric"}, {"time": "numeric"}, flat=False)
    with pytest.raises(StructureMismatch, match=r"^learning system neural_network needs a flat experience \(begin "
                                                r"and end data, no sub-automata\); got one with sub-automata: "
                                                r"write what it needs from the sub-automata in the abstraction"):
        check_structure("neural_network", structure)
    assert fitting_systems(structure) == []


def test_no_inputs_are_refused():
    with pytest.raises(StructureMismatch, match="needs at least one input; got none"):
        check_structure("mean", ExperienceStructure({}, {"time": "numeric"}))


def test_a_kind_not_known_yet_fits_every_system_and_a_known_one_is_still_checked():
    unknown = ExperienceStructure({"dist": None, "arm": None}, {"time": None})
    assert fitting_systems(unknown) == list(LEARNING_SYSTEMS)
    with pytest.raises(StructureMismatch, match="needs nominal outputs; got numeric output time"):
        check_structure("majority_class", ExperienceStructure({"dist": None}, {"time": "numeric"}))


def test_the_structure_is_read_off_the_data():
    X = np.array([[1.0, "left", True], [2.0, "right", False]], dtype=object)
    structure = structure_of(X, [0.5, 1.5], ["dist", "arm", "open"], ["time"])
    assert structure == ExperienceStructure({"dist": "numeric", "arm": "nominal", "open": "nominal"},
                                            {"time": "numeric"})
    assert structure_of(np.zeros((2, 2)), np.array([True, False])).outputs == {"y1": "nominal"}
    assert fitting_systems(structure) == REGRESSORS


# --- systems users register -----------------------------------------------------------------

def test_a_registered_estimator_is_used_by_its_name(own_table):
    register_learning_system("nearest_neighbours", KNeighborsRegressor, inputs=["numeric"], max_outputs=None)
    assert isinstance(make_learner("nearest_neighbours", {"n_neighbors": 3}), KNeighborsRegressor)
    X, y = linear_data(200, seed=1)
    X_test, y_test = linear_data(100, seed=2)
    model = fit_learner("nearest_neighbours", {"n_neighbors": 3}, X, y, problem_id="linear")
    assert isinstance(model, KNeighborsRegressor) and model.n_neighbors == 3
    result = compare_to_mean(model, X, y, X_test, y_test)
    assert result["model_mae"] < 0.5 * result["mean_mae"]
    assert "nearest_neighbours" in fitting_systems(structure_of(X, y))


def test_a_registered_system_refuses_what_it_does_not_take(own_table):
    register_learning_system("nearest_neighbours", KNeighborsRegressor, inputs=["numeric"])
    structure = ExperienceStructure({"dist": "numeric", "arm": "nominal"}, {"time": "numeric"})
    with pytest.raises(StructureMismatch, match="^learning system nearest_neighbours needs numeric inputs; got "
                                                "nominal input arm: write arm as a number in the abstraction, or "
                                                r"learning_system\(regression_tree, \[\]\) instead \(model_tree, "
                                                r"neural_network or mean would do too\)$"):
        check_structure("nearest_neighbours", structure)


def test_a_registered_classifier_is_a_success_probability_model(own_table):
    register_learning_system("logistic_regression", LogisticRegression, kind="classifier", options=["C"])
    X, y = success_data(200, seed=1)
    model = fit_learner("logistic_regression", {"C": 10.0}, X, y, problem_id="grasp")
    assert class_probability(model, [[0.0, 5.0], [10.0, 5.0]], True).round(1).tolist() == [1.0, 0.0]
    with pytest.raises(ConfigError, match="logistic_regression has no option penalty; its options: C$"):
        make_learner("logistic_regression", {"penalty": "l1"})


@pytest.mark.parametrize(("name", "factory", "kind", "message"), [
    ("Nearest", KNeighborsRegressor, "regressor", "'Nearest' is not a Prolog atom a spec can write"),
    ("mean", DummyRegressor, "regressor", "learning system mean exists; pass replace=True to replace it"),
    ("tree", DecisionTreeClassifier, "regressor", "tree: its factory builds a classifier (DecisionTreeClassifier); "
                                                  "register it with kind='classifier'"),
    ("nothing", object, "regressor", "nothing: its factory builds a object, which has no fit, predict, get_params, "
                                     "set_params: not a scikit-learn estimator"),
    ("tree", DecisionTreeRegressor, "ranker", "a learning system's kind is 'regressor' or 'classifier', not 'ranker'"),
])
def test_registering_refuses_what_a_spec_could_not_use(own_table, name, factory, kind, message):
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")):
        register_learning_system(name, factory, kind=kind)
    assert set(LEARNING_SYSTEMS) == set(REGRESSORS + CLASSIFIERS)


# --- model files ----------------------------------------------------------------------------

SYSTEM_VARIANTS = [
    ("regression_tree", {"min_samples_leaf": 3}),
    ("model_tree", {}),
    ("model_tree", {"pruning": False, "smoothing": False}),
    ("neural_network", {"hidden_layer_sizes": [8], "max_iter": 30}),
    ("neural_network", {"hidden_layer_sizes": [8], "max_iter": 30, "solver": "sgd"}),
    ("neural_network", {"hidden_layer_sizes": [8], "max_iter": 30, "solver": "lbfgs"}),
    ("mean", {}),
    ("classification_tree", {"max_depth": 3}),
    ("neural_network_classifier", {"hidden_layer_sizes": [8], "max_iter": 30}),
    ("neural_network_classifier", {"hidden_layer_sizes": [8], "max_iter": 30, "solver": "sgd"}),
    ("majority_class", {}),
]


def fitted(system, options):
    X, y = piecewise_data(60, seed=3)
    if system in CLASSIFIERS:
        y = np.where(y > 8, "slow", "fast")
    return fit_learner(system, options, X, y, problem_id="p")


def test_every_system_is_tried_in_the_model_file_tests():
    assert {system for system, _ in SYSTEM_VARIANTS} == set(LEARNING_SYSTEMS)


@pytest.mark.filterwarnings("ignore", category=ConvergenceWarning)
@pytest.mark.parametrize(("system", "options"), SYSTEM_VARIANTS)
def test_a_saved_model_loads_with_the_trusted_list_and_predicts_the_same(tmp_path, system, options):
    model = fitted(system, options)
    path = tmp_path / "model.skops"
    save_model(model, path)
    loaded = load_model(path)
    assert type(loaded) is type(model)
    X, _ = piecewise_data(20, seed=4)
    assert np.array_equal(loaded.predict(X), model.predict(X))
    if system in CLASSIFIERS:
        assert np.array_equal(loaded.predict_proba(X), model.predict_proba(X))
    assert list(tmp_path.iterdir()) == [path]


@pytest.mark.filterwarnings("ignore", category=ConvergenceWarning)
def test_each_systems_trusted_list_is_exactly_what_its_models_need(tmp_path):
    needed = {system: set() for system in LEARNING_SYSTEMS}
    for number, (system, options) in enumerate(SYSTEM_VARIANTS):
        path = tmp_path / f"{number}.skops"
        save_model(fitted(system, options), path)
        needed[system].update(skops.io.get_untrusted_types(file=path))
    assert needed == {name: set(system.trusted_types) for name, system in LEARNING_SYSTEMS.items()}
    assert set(TRUSTED_TYPES) == set().union(*needed.values())


def test_a_model_with_nominal_inputs_round_trips(tmp_path):
    X = np.array([[float(i), "left" if i % 3 else "right"] for i in range(30)], dtype=object)
    y = np.array([i + (5.0 if i % 3 == 0 else 0.0) for i in range(30)])
    model = fit_learner("regression_tree", {}, X, y, problem_id="p")
    save_model(model, tmp_path / "model.skops")
    assert np.array_equal(load_model(tmp_path / "model.skops").predict(X), model.predict(X))


def test_a_saved_tree_holds_no_type_skops_distrusts_and_a_tree_skops_would_build_is_refused(tmp_path):
    # scikit-learn's Tree indexes its arrays unchecked: roll saves its arrays and checks them itself
    path = tmp_path / "tree.skops"
    save_model(fitted("regression_tree", {}), path)
    assert skops.io.get_untrusted_types(file=path) == []
    skops.io.dump(fitted("regression_tree", {}), path)
    with pytest.raises(skops.io.exceptions.UntrustedTypesFoundException, match="sklearn.tree._tree.Tree"):
        load_model(path)
    with pytest.raises(DamagedModel, match="holds its tree in a form roll does not check"):
        load_model(path, extra_trusted=["sklearn.tree._tree.Tree"])


class ForeignRegressor(DummyRegressor):
    """A learner roll_learn does not know, as a user might write."""


def test_a_foreign_type_needs_extra_trust(tmp_path):
    path = tmp_path / "foreign.skops"
    save_model(ForeignRegressor().fit([[0.0], [1.0]], [1.0, 3.0]), path)
    with pytest.raises(skops.io.exceptions.UntrustedTypesFoundException):
        load_model(path)
    name = f"{__name__}.ForeignRegressor"
    assert load_model(path, extra_trusted=[name]).predict([[5.0]]).tolist() == [2.0]


def test_a_registered_systems_types_are_trusted(tmp_path, own_table):
    name = f"{__name__}.ForeignRegressor"
    register_learning_system("foreign", ForeignRegressor, trusted_types=[name])
    path = tmp_path / "foreign.skops"
    save_model(fit_learner("foreign", {}, [[0.0], [1.0]], [1.0, 3.0], problem_id="p", min_examples=2), path)
    assert load_model(path).predict([[5.0]]).tolist() == [2.0]
