"""Learning systems, model files and the comparison with the mean."""

import numpy as np
import pytest
import skops.io
from sklearn.exceptions import ConvergenceWarning, NotFittedError
from sklearn.neural_network import MLPRegressor
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.tree import DecisionTreeRegressor
from sklearn.utils.estimator_checks import check_estimator

from roll_learn import (
    TRUSTED_TYPES,
    ConfigError,
    MeanRegressor,
    NotEnoughExperiences,
    RollError,
    compare_to_mean,
    fit_learner,
    load_model,
    make_learner,
    save_model,
)


def linear_data(n, seed):
    """y = 2 * x0 + x1, x2 irrelevant."""
    X = np.random.default_rng(seed).uniform(0.0, 10.0, size=(n, 3))
    return X, 2 * X[:, 0] + X[:, 1]


def test_mean_regressor_follows_the_sklearn_protocol():
    # Checks that need optional packages (pandas, the array API) are left out, not skipped.
    check_estimator(MeanRegressor(), on_skip=None)


def test_mean_regressor_predicts_the_training_mean():
    model = MeanRegressor().fit([[0.0], [5.0], [9.0]], [1.0, 2.0, 6.0])
    assert model.predict([[100.0], [-3.0]]).tolist() == [3.0, 3.0]


def test_mean_regressor_refuses_to_predict_unfitted():
    with pytest.raises(NotFittedError):
        MeanRegressor().predict([[1.0]])


# --- make_learner ---------------------------------------------------------------------------

def test_regression_tree_gets_its_options_and_random_state_0():
    tree = make_learner("regression_tree", {"min_samples_leaf": 3, "max_depth": 4})
    assert isinstance(tree, DecisionTreeRegressor)
    assert (tree.min_samples_leaf, tree.max_depth, tree.random_state) == (3, 4, 0)


def test_neural_network_is_a_scaled_mlp_with_its_options():
    network = make_learner("neural_network", {"hidden_layer_sizes": (8,), "max_iter": 50})
    assert isinstance(network, Pipeline)
    scale, mlp = (step for _, step in network.steps)
    assert isinstance(scale, StandardScaler) and isinstance(mlp, MLPRegressor)
    assert (mlp.hidden_layer_sizes, mlp.max_iter, mlp.random_state) == ((8,), 50, 0)


def test_mean_is_our_mean_regressor():
    assert isinstance(make_learner("mean", {}), MeanRegressor)


def test_unknown_learning_system_names_the_known_ones():
    with pytest.raises(ConfigError) as error:
        make_learner("model_tree", {})
    assert str(error.value) == ("unknown learning system 'model_tree'; known: "
                                "mean, neural_network, regression_tree")


def test_unknown_option_names_the_known_ones():
    with pytest.raises(ConfigError) as error:
        make_learner("regression_tree", {"min_leaf": 3})
    message = str(error.value)
    assert message.startswith("learning system regression_tree has no option min_leaf; "
                              "its options: ")
    assert "max_depth" in message and "min_samples_leaf" in message


def test_mean_has_no_options():
    with pytest.raises(ConfigError, match="mean has no option max_depth; its options: none"):
        make_learner("mean", {"max_depth": 2})


def test_make_learner_gives_a_new_estimator_each_call():
    assert make_learner("regression_tree", {}) is not make_learner("regression_tree", {})


# --- fit_learner ----------------------------------------------------------------------------

def test_too_few_experiences_say_which_problem_and_how_many():
    X, y = linear_data(3, seed=0)
    with pytest.raises(NotEnoughExperiences) as error:
        fit_learner("regression_tree", {}, X, y, problem_id="go2pose_time_model")
    assert str(error.value) == ("learning go2pose_time_model needs at least 10 experiences, "
                                "has 3")
    assert isinstance(error.value, RollError)


def test_min_examples_sets_how_many_are_enough():
    X, y = linear_data(3, seed=0)
    with pytest.raises(NotEnoughExperiences, match="needs at least 4 experiences, has 3"):
        fit_learner("mean", {}, X, y, problem_id="p", min_examples=4)
    model = fit_learner("mean", {}, X, y, problem_id="p", min_examples=3)
    assert model.predict(X[:1]).tolist() == [pytest.approx(y.mean())]


def test_configuration_errors_come_before_counting_experiences():
    with pytest.raises(ConfigError, match="unknown learning system"):
        fit_learner("svm", {}, [], [], problem_id="p")


def test_regression_tree_learns_a_linear_function_better_than_the_mean():
    X_train, y_train = linear_data(400, seed=1)
    X_test, y_test = linear_data(100, seed=2)
    tree = fit_learner("regression_tree", {"min_samples_leaf": 3}, X_train, y_train,
                       problem_id="linear")
    result = compare_to_mean(tree, X_train, y_train, X_test, y_test)
    assert (result["n_train"], result["n_test"]) == (400, 100)
    assert result["mean_mae"] > 4.0
    assert result["model_mae"] < 0.25 * result["mean_mae"]


def test_compare_to_mean_computes_both_errors_on_the_test_set():
    tree = DecisionTreeRegressor().fit([[0.0], [1.0]], [1.0, 3.0])
    result = compare_to_mean(tree, [[0.0], [1.0]], [1.0, 3.0], [[0.0], [1.0]], [1.0, 4.0])
    assert result == {"model_mae": 0.5, "mean_mae": 1.5, "n_train": 2, "n_test": 2}


# --- model files ----------------------------------------------------------------------------

SYSTEMS = [("regression_tree", {"min_samples_leaf": 3}),
           ("neural_network", {"hidden_layer_sizes": (8,), "max_iter": 30}),
           ("neural_network", {"hidden_layer_sizes": (8,), "max_iter": 30, "solver": "sgd"}),
           ("neural_network", {"hidden_layer_sizes": (8,), "max_iter": 30, "solver": "lbfgs"}),
           ("mean", {})]


def fitted(system, options):
    X, y = linear_data(60, seed=3)
    return fit_learner(system, options, X, y, problem_id="p")


@pytest.mark.filterwarnings("ignore", category=ConvergenceWarning)
@pytest.mark.parametrize(("system", "options"), SYSTEMS)
def test_saved_model_loads_with_the_explicit_trust_list_and_predicts_the_same(
        tmp_path, system, options):
    model = fitted(system, options)
    path = tmp_path / "model.skops"
    save_model(model, path)
    loaded = load_model(path)
    assert type(loaded) is type(model)
    X, _ = linear_data(20, seed=4)
    assert np.array_equal(loaded.predict(X), model.predict(X))
    assert list(tmp_path.iterdir()) == [path]


@pytest.mark.filterwarnings("ignore", category=ConvergenceWarning)
def test_trust_list_is_exactly_what_the_systems_need(tmp_path):
    needed = set()
    for number, (system, options) in enumerate(SYSTEMS):
        path = tmp_path / f"{number}.skops"
        save_model(fitted(system, options), path)
        needed.update(skops.io.get_untrusted_types(file=path))
    assert needed == set(TRUSTED_TYPES)


def test_loading_without_trust_is_refused(tmp_path):
    path = tmp_path / "tree.skops"
    save_model(fitted("regression_tree", {}), path)
    with pytest.raises(skops.io.exceptions.UntrustedTypesFoundException,
                       match="sklearn.tree._tree.Tree"):
        skops.io.load(path, trusted=[])


class ForeignRegressor(MeanRegressor):
    """A learner roll_learn does not know, as a user might add."""


def test_a_foreign_type_needs_extra_trust(tmp_path):
    path = tmp_path / "foreign.skops"
    save_model(ForeignRegressor().fit([[0.0], [1.0]], [1.0, 3.0]), path)
    with pytest.raises(skops.io.exceptions.UntrustedTypesFoundException):
        load_model(path)
    name = f"{__name__}.ForeignRegressor"
    assert load_model(path, extra_trusted=[name]).predict([[5.0]]).tolist() == [2.0]
