"""M5' model trees as WEKA's M5P builds them, as a scikit-learn regressor.

A model tree is a regression tree whose leaves hold linear models (Quinlan 1992; Wang and
Witten 1997, M5'). `ModelTreeRegressor` follows WEKA 3.8's `weka.classifiers.trees.M5P`
(classes `RuleNode`, `YongSplitInfo`, `Impurity` and `LinearRegression`) step by step:

1. grow: a node of at least `min_samples_split` experiences whose output deviates by at least
   5% of the whole set's is split where the fifth root of the variance falls most, each side
   keeping more than a fifth of the node's experiences;
2. models: every inner node gets a linear model of the inputs tested below it, fitted with
   WEKA's M5 attribute selection (colinear inputs dropped, then inputs dropped by their
   standardised coefficient while Akaike's criterion improves, ridge 1e-8); a grown leaf
   predicts its mean;
3. prune, from the leaves up: a subtree is replaced by its node's model when the model's
   training error, multiplied by (n + 2v) / (n - v) for n experiences and v parameters, is
   no worse than the subtree's so multiplied;
4. smooth: each leaf's model is blended with the models on its path to the root,
   (n * leaf + k * parent) / (n + k) for the n experiences below and k = 15, folded into
   one linear model per leaf, so predicting costs one dot product.

`regression_tree=True` is WEKA's `-R`: constant models everywhere. Inputs are numeric;
missing values are refused rather than replaced.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from numbers import Integral, Real
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils._param_validation import Interval
from sklearn.utils.validation import check_is_fitted, validate_data

# WEKA's constants, fixed there too (RuleNode, LinearRegression, YongSplitInfo).
DEVIATION_FRACTION = 0.05  # a node deviating less than this share of the root's is a leaf
PRUNING_MULTIPLIER = 2.0  # the 2 of (n + 2v) / (n - v)
TOO_FEW_FOR_MODEL = 10.0  # the pruning factor when n <= v ("caution says Yong in his code")
SPLIT_IMPURITY_ORDER = 5  # splits reduce the fifth root of the variance
SPLIT_MIN_NODE = 4  # YongSplitInfo does not split fewer experiences
EQUAL = 1e-10  # WEKA's Utils.SMALL: closer input values are one value
RIDGE = 1e-8
COLINEAR_COEFFICIENT = 1.5  # a standardised coefficient above this marks a colinear input


@dataclass(eq=False)
class _Node:
    """A node while the tree is built; `coef` and `intercept` are its linear model."""

    rows: np.ndarray
    parent: _Node | None
    feature: int = -1
    threshold: float = 0.0
    left: _Node | None = None
    right: _Node | None = None
    model_features: list[int] = field(default_factory=list)
    coef: np.ndarray | None = None
    intercept: float = 0.0
    n_parameters: int = 1  # the constant counts, as in WEKA

    @property
    def is_leaf(self) -> bool:
        return self.left is None


class ModelTreeRegressor(RegressorMixin, BaseEstimator):
    """M5' model tree (WEKA's M5P): a pruned regression tree with smoothed linear leaf models.

    Parameters
    ----------
    min_samples_split : int, default=4
        A node with fewer training samples is not split (WEKA's `-M`).
    pruning : bool, default=True
        Replace subtrees by linear models where that does not raise the adjusted error
        (WEKA's `-N` is `pruning=False`).
    smoothing : bool, default=True
        Blend each leaf's model with those above it (WEKA's `-U` is `smoothing=False`).
    smoothing_constant : float, default=15.0
        The weight k of a parent's model when smoothing.
    regression_tree : bool, default=False
        Constant models instead of linear ones (WEKA's `-R`).

    Attributes
    ----------
    n_features_in_ : int
    feature_, threshold_, left_, right_ : ndarray of shape (node_count_,)
        The tree in preorder; `left_[i] == -1` marks a leaf; samples with
        `X[:, feature_[i]] <= threshold_[i]` go left.
    coef_ : ndarray of shape (node_count_, n_features_in_), intercept_ : ndarray
        The (smoothed) linear model of each leaf; zero for inner nodes.
    node_count_, n_leaves_ : int
    """

    _parameter_constraints: dict = {
        "min_samples_split": [Interval(Integral, 2, None, closed="left")],
        "pruning": ["boolean"],
        "smoothing": ["boolean"],
        "smoothing_constant": [Interval(Real, 0, None, closed="left")],
        "regression_tree": ["boolean"],
    }

    def __init__(self, min_samples_split: int = 4, pruning: bool = True, smoothing: bool = True,
                 smoothing_constant: float = 15.0, regression_tree: bool = False) -> None:
        self.min_samples_split = min_samples_split
        self.pruning = pruning
        self.smoothing = smoothing
        self.smoothing_constant = smoothing_constant
        self.regression_tree = regression_tree

    def fit(self, X: Any, y: Any) -> ModelTreeRegressor:
        self._validate_params()
        X, y = validate_data(self, X, y, y_numeric=True, dtype=np.float64)
        root_deviation = float(np.std(y))
        root = _Node(np.arange(len(y)), None)
        self._grow(root, X, y, root_deviation)
        predictions = np.empty(len(y))
        if self.pruning:
            self._prune(root, X, y, predictions, root_deviation)
        else:
            self._install_models(root, X, y)
        if self.smoothing:
            self._smooth(root)
        self._store(root)
        return self

    def predict(self, X: Any) -> np.ndarray:
        check_is_fitted(self)
        X = validate_data(self, X, reset=False, dtype=np.float64)
        leaves = self.apply(X)
        return np.einsum("ij,ij->i", X, self.coef_[leaves]) + self.intercept_[leaves]

    def apply(self, X: Any) -> np.ndarray:
        """The index of the leaf each row of X falls into."""
        check_is_fitted(self)
        X = validate_data(self, X, reset=False, dtype=np.float64)
        nodes = np.zeros(len(X), dtype=np.intp)
        inner = self.left_[nodes] >= 0
        while inner.any():
            at = nodes[inner]
            goes_left = X[inner, self.feature_[at]] <= self.threshold_[at]
            nodes[inner] = np.where(goes_left, self.left_[at], self.right_[at])
            inner = self.left_[nodes] >= 0
        return nodes

    def get_depth(self) -> int:
        """The number of splits on the longest path from the root to a leaf."""
        check_is_fitted(self)
        depths = np.zeros(self.node_count_, dtype=np.intp)
        for node in range(self.node_count_):  # preorder: a parent comes before its children
            if self.left_[node] >= 0:
                depths[[self.left_[node], self.right_[node]]] = depths[node] + 1
        return int(depths.max())

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = False
        return tags

    # -- 1. growing ------------------------------------------------------------------------

    def _grow(self, node: _Node, X: np.ndarray, y: np.ndarray, root_deviation: float) -> None:
        rows = node.rows
        if len(rows) < self.min_samples_split or np.std(y[rows]) < root_deviation * DEVIATION_FRACTION:
            return
        split = _best_split(X[rows], y[rows])
        if split is None:
            return
        node.feature, node.threshold = split
        goes_left = X[rows, node.feature] <= node.threshold
        node.left = _Node(rows[goes_left], node)
        node.right = _Node(rows[~goes_left], node)
        self._grow(node.left, X, y, root_deviation)
        self._grow(node.right, X, y, root_deviation)
        if not self.regression_tree:
            node.model_features = sorted(_features_tested(node))

    # -- 2. and 3. models and pruning ------------------------------------------------------

    def _prune(self, node: _Node, X: np.ndarray, y: np.ndarray, predictions: np.ndarray,
               root_deviation: float) -> None:
        """WEKA's RuleNode.prune: `predictions[node.rows]` end as the kept subtree's."""
        rows = node.rows
        if node.is_leaf:
            _fit_node_model(node, X, y)
            predictions[rows] = _node_predict(node, X[rows])
            return
        assert node.left is not None and node.right is not None
        self._prune(node.left, X, y, predictions, root_deviation)
        self._prune(node.right, X, y, predictions, root_deviation)
        model_parameters = _fit_node_model(node, X, y)
        model_predictions = _node_predict(node, X[rows])
        model_error = _rmse(model_predictions, y[rows]) * _pruning_factor(len(rows), model_parameters + 1)
        subtree_parameters = node.left.n_parameters + node.right.n_parameters + 1
        subtree_error = _rmse(predictions[rows], y[rows]) * _pruning_factor(len(rows), subtree_parameters)
        if model_error <= subtree_error or model_error < root_deviation * 1e-5:
            node.left = node.right = None
            node.n_parameters = model_parameters + 1
            predictions[rows] = model_predictions
        else:
            node.n_parameters = subtree_parameters

    def _install_models(self, node: _Node, X: np.ndarray, y: np.ndarray) -> None:
        """Models at every node without pruning (WEKA's installLinearModels)."""
        _fit_node_model(node, X, y)
        if not node.is_leaf:
            assert node.left is not None and node.right is not None
            self._install_models(node.left, X, y)
            self._install_models(node.right, X, y)

    # -- 4. smoothing ----------------------------------------------------------------------

    def _smooth(self, root: _Node) -> None:
        """WEKA's installSmoothedModels: each leaf's model blended up to the root."""
        k = float(self.smoothing_constant)
        for leaf in _leaves(root):
            assert leaf.coef is not None
            coef, intercept = leaf.coef.copy(), leaf.intercept
            below = leaf
            while below.parent is not None:
                n, parent = len(below.rows), below.parent
                assert parent.coef is not None
                coef = (n * coef + k * parent.coef) / (n + k)
                intercept = (n * intercept + k * parent.intercept) / (n + k)
                below = parent
            leaf.coef, leaf.intercept = coef, intercept

    # -- the fitted tree as arrays ---------------------------------------------------------

    def _store(self, root: _Node) -> None:
        nodes = list(_preorder(root))
        index = {id(node): number for number, node in enumerate(nodes)}
        self.feature_ = np.array([node.feature for node in nodes], dtype=np.intp)
        self.threshold_ = np.array([node.threshold for node in nodes])
        self.left_ = np.array([index[id(n.left)] if n.left else -1 for n in nodes], dtype=np.intp)
        self.right_ = np.array([index[id(n.right)] if n.right else -1 for n in nodes], dtype=np.intp)
        zeros = np.zeros(self.n_features_in_)
        self.coef_ = np.array([node.coef if node.is_leaf else zeros for node in nodes])
        self.intercept_ = np.array([node.intercept if node.is_leaf else 0.0 for node in nodes])
        self.node_count_ = len(nodes)
        self.n_leaves_ = int(np.sum(self.left_ < 0))


# -- splits (YongSplitInfo, Impurity) --------------------------------------------------------

def _best_split(X: np.ndarray, y: np.ndarray) -> tuple[int, float] | None:
    """(feature, threshold) of the largest impurity reduction, or None where none is allowed.

    A later feature wins only by more than 1e-6, as in WEKA.
    """
    best, best_reduction = None, -1e20
    for feature in range(X.shape[1]):
        found = _feature_split(X[:, feature], y)
        if found is not None and found[1] > best_reduction + 1e-6:
            best, best_reduction = (feature, found[0]), found[1]
    return best


def _feature_split(x: np.ndarray, y: np.ndarray) -> tuple[float, float] | None:
    """(threshold, reduction) of the best split of one input; each side keeps n // 5 + 1 rows."""
    n = len(y)
    if n < SPLIT_MIN_NODE:
        return None
    order = np.argsort(x, kind="stable")
    x, y = x[order], y[order] - np.mean(y)  # centred: the same variances, less cancellation
    margin = max(1, n // 5)
    last_left = np.arange(margin, n - margin - 1)  # the last row on the left of each candidate
    last_left = last_left[np.abs(x[last_left + 1] - x[last_left]) >= EQUAL]
    if len(last_left) == 0:
        return None
    n_left = last_left + 1.0
    n_right = n - n_left
    sums, squares = np.cumsum(y), np.cumsum(y * y)
    left_var = np.abs(n_left * squares[last_left] - sums[last_left] ** 2) / n_left ** 2
    right_sum, right_squares = sums[-1] - sums[last_left], squares[-1] - squares[last_left]
    right_var = np.abs(n_right * right_squares - right_sum ** 2) / n_right ** 2
    root = 1.0 / SPLIT_IMPURITY_ORDER
    reduction = (np.var(y) ** root - n_left / n * left_var ** root - n_right / n * right_var ** root)
    best = int(np.argmax(reduction))
    at = last_left[best]
    return float((x[at] + x[at + 1]) / 2), float(reduction[best])


def _features_tested(node: _Node) -> set[int]:
    if node.is_leaf:
        return set()
    assert node.left is not None and node.right is not None
    return {node.feature} | _features_tested(node.left) | _features_tested(node.right)


# -- linear models (LinearRegression with M5 attribute selection) ----------------------------

def _fit_node_model(node: _Node, X: np.ndarray, y: np.ndarray) -> int:
    """Fits the node's linear model on its rows; returns its number of nonzero coefficients."""
    rows = node.rows
    coef, intercept = _m5_linear_regression(X[np.ix_(rows, node.model_features)], y[rows])
    node.coef = np.zeros(X.shape[1])
    node.coef[node.model_features] = coef
    node.intercept = intercept
    return int(np.count_nonzero(coef))


def _node_predict(node: _Node, X: np.ndarray) -> np.ndarray:
    assert node.coef is not None
    return X @ node.coef + node.intercept


def _m5_linear_regression(X: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, float]:
    """Coefficients (zero for dropped inputs) and intercept, as WEKA's LinearRegression -S 0."""
    n, p = X.shape
    coef = np.zeros(p)
    y_mean = float(np.mean(y))
    if n < 2 or p == 0 or np.std(y) == 0:
        return coef, y_mean
    means = X.mean(axis=0)
    deviations = X.std(axis=0, ddof=1)
    y_deviation = float(np.std(y, ddof=1))
    selected = deviations > 0
    Z = (X - means) / np.where(selected, deviations, 1.0)

    def standardised(chosen: np.ndarray) -> np.ndarray:
        beta = np.zeros(p)
        if chosen.any():
            beta[chosen] = _ridge(Z[:, chosen], y)
        return beta

    def squared_error(beta: np.ndarray) -> float:
        return float(np.sum((Z @ beta + y_mean - y) ** 2))

    beta = standardised(selected)
    while (scores := np.abs(beta) / y_deviation).max(initial=0.0) > COLINEAR_COEFFICIENT:
        selected[int(np.argmax(scores))] = False
        beta = standardised(selected)
    beta = _m5_selection(selected, beta, standardised, squared_error, n, y_deviation)
    coef[selected] = beta[selected] / deviations[selected]
    return coef, y_mean - float(coef @ means)


def _m5_selection(selected: np.ndarray, beta: np.ndarray, standardised: Any, squared_error: Any,
                  n: int, y_deviation: float) -> np.ndarray:
    """Drops the input of smallest standardised coefficient while Akaike's criterion falls."""
    n_parameters = int(selected.sum()) + 1
    full_error = squared_error(beta)
    if full_error == 0:
        return beta  # a perfect fit: every reduced model compares as infinitely worse
    akaike = (n - n_parameters) + 2.0 * n_parameters
    remaining = n_parameters
    while selected.any():
        remaining -= 1
        scores = np.where(selected, np.abs(beta) / y_deviation, np.inf)
        weakest = int(np.argmin(scores))
        selected[weakest] = False
        candidate = standardised(selected)
        candidate_akaike = squared_error(candidate) / full_error * (n - n_parameters) + 2.0 * remaining
        if candidate_akaike >= akaike:
            selected[weakest] = True
            break
        akaike, beta = candidate_akaike, candidate
    return beta


def _ridge(Z: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Least squares of centred y on standardised Z with WEKA's ridge, solved stably."""
    k = Z.shape[1]
    augmented = np.vstack([Z, np.sqrt(RIDGE) * np.eye(k)])
    target = np.concatenate([y - np.mean(y), np.zeros(k)])
    return np.linalg.lstsq(augmented, target, rcond=None)[0]


# -- small helpers ---------------------------------------------------------------------------

def _pruning_factor(n: int, parameters: int) -> float:
    if n <= parameters:
        return TOO_FEW_FOR_MODEL
    return (n + PRUNING_MULTIPLIER * parameters) / (n - parameters)


def _rmse(predictions: np.ndarray, y: np.ndarray) -> float:
    return float(np.sqrt(np.mean((predictions - y) ** 2)))


def _preorder(node: _Node) -> Any:
    yield node
    if node.left is not None and node.right is not None:
        yield from _preorder(node.left)
        yield from _preorder(node.right)


def _leaves(node: _Node) -> Any:
    return (n for n in _preorder(node) if n.is_leaf)
