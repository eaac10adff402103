"""What a model read from a file must be before roll calls it, so that a damaged or tampered
file is refused with a message rather than crashing or hanging the process.

skops builds objects without running code from the file, but it cannot say whether their
content is sound. scikit-learn's `Tree` indexes its own arrays without bounds checks: a node
whose child or feature index is out of range makes `predict` read outside memory (a
segmentation fault), a node that is its own child makes it loop for ever. So roll never lets
skops build a `Tree`: `packed_trees` writes each decision tree's arrays as plain NumPy arrays
in a dict, and `unpacked_trees` checks them (`check_binary_tree` and the rest) before it builds
the `Tree` itself. The other estimators roll's learning systems make are checked for what
their prediction reads: the M5' model tree's arrays like a tree's, a neural network's layer
shapes, the one-hot encoder's categories against the model's record.

Every failed check raises `DamagedModel`, whose message says what is wrong.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
from sklearn.compose import ColumnTransformer
from sklearn.neural_network import MLPClassifier, MLPRegressor
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import OneHotEncoder, StandardScaler
from sklearn.tree._classes import BaseDecisionTree
from sklearn.tree._tree import NODE_DTYPE, TREE_LEAF, TREE_UNDEFINED, Tree

from .errors import DamagedModel
from .model_tree import ModelTreeRegressor

PACKED_TREE = "roll-tree"  # the `form` of a tree packed by packed_trees
_NODE_FIELDS: tuple[str, ...] = tuple(NODE_DTYPE.names)
_INTEGER_FIELDS = ("left_child", "right_child", "feature", "n_node_samples")
_ACTIVATIONS = ("identity", "logistic", "tanh", "relu", "softmax")


# -- decision trees as plain arrays -------------------------------------------------------------

def packed_trees(estimator: Any) -> Any:
    """A copy of `estimator` in which every decision tree's `tree_` is a dict of plain arrays;
    the estimator itself is left as it is."""
    if not any(True for _ in _decision_trees(estimator)):
        return estimator
    packed = copy.deepcopy(estimator)
    for tree in _decision_trees(packed):
        if isinstance(tree.tree_, Tree):
            tree.tree_ = _packed(tree.tree_)
    return packed


def _packed(tree: Tree) -> dict[str, Any]:
    state = tree.__getstate__()
    nodes = state["nodes"]
    return {"form": PACKED_TREE, "n_features": int(tree.n_features), "n_outputs": int(tree.n_outputs),
            "n_classes": np.asarray(tree.n_classes, dtype=np.int64), "max_depth": int(state["max_depth"]),
            "node_count": int(state["node_count"]), "values": np.asarray(state["values"], dtype=np.float64),
            **{name: np.ascontiguousarray(nodes[name]) for name in _NODE_FIELDS}}


def unpacked_trees(estimator: Any) -> Any:
    """`estimator` with every packed tree checked and built as scikit-learn's Tree again.

    Raises DamagedModel for a tree that is not a sound tree of its estimator, and for a tree
    in any other form (a Tree skops would have built is never accepted)."""
    for tree in _decision_trees(estimator):
        name = type(tree).__name__
        state = getattr(tree, "tree_", None)
        if not isinstance(state, dict) or state.get("form") != PACKED_TREE:
            raise DamagedModel(f"its {name} holds its tree in a form roll does not check "
                               f"({type(state).__name__}), not as roll saves it")
        tree.tree_ = _checked_tree(state, name)
        _check_tree_estimator(tree, name)
    return estimator


def _decision_trees(estimator: Any, depth: int = 0) -> Iterator[BaseDecisionTree]:
    """The decision trees in an estimator: itself, its pipeline's steps, an ensemble's members."""
    if depth > 20:
        raise DamagedModel("its estimators are nested more than 20 deep")
    if isinstance(estimator, BaseDecisionTree):
        yield estimator
    elif isinstance(estimator, Pipeline):
        for step in _steps(estimator):
            yield from _decision_trees(step[1], depth + 1)
    elif isinstance(estimator, ColumnTransformer):
        for entry in getattr(estimator, "transformers_", []) or []:
            if isinstance(entry, tuple | list) and len(entry) == 3:
                yield from _decision_trees(entry[1], depth + 1)
    elif isinstance(getattr(estimator, "estimators_", None), list):
        for member in estimator.estimators_:
            yield from _decision_trees(member, depth + 1)


def _steps(pipeline: Pipeline) -> list[tuple[str, Any]]:
    steps = getattr(pipeline, "steps", None)
    if not isinstance(steps, list) or not all(isinstance(s, tuple | list) and len(s) == 2 for s in steps):
        raise DamagedModel("its pipeline's steps are not a list of (name, estimator) pairs")
    return [tuple(step) for step in steps]


def _checked_tree(state: dict[str, Any], name: str) -> Tree:
    what = f"the tree of its {name}"
    node_count = _count(state, "node_count", what, at_least=1)
    n_features = _count(state, "n_features", what, at_least=1)
    n_outputs = _count(state, "n_outputs", what, at_least=1)
    max_depth = _count(state, "max_depth", what, at_least=0)
    n_classes = _array(state, "n_classes", what, (n_outputs,), "i")
    if (n_classes < 1).any():
        raise DamagedModel(f"{what} has an output of {int(n_classes.min())} classes")
    fields = {field: _array(state, field, what, (node_count,), "iu" if field in _INTEGER_FIELDS else "fbiu")
              for field in _NODE_FIELDS}
    values = _array(state, "values", what, (node_count, n_outputs, int(n_classes.max())), "f")
    left, right, feature, threshold = (fields[f] for f in ("left_child", "right_child", "feature", "threshold"))
    depth = check_binary_tree(left, right, what, leaf=TREE_LEAF)
    inner = left != TREE_LEAF
    _check_features(feature[inner], n_features, what)
    if (feature[~inner] != TREE_UNDEFINED).any() or (threshold[~inner] != TREE_UNDEFINED).any():
        raise DamagedModel(f"{what} has a leaf with a feature or threshold (a leaf is marked by both {TREE_UNDEFINED})")
    _check_finite(threshold[inner], f"{what}'s thresholds")
    _check_finite(values, f"{what}'s leaf values")
    for field in ("impurity", "weighted_n_node_samples"):
        _check_finite(fields[field], f"{what}'s {field}")
    if not np.isin(fields["missing_go_to_left"], (0, 1)).all():
        raise DamagedModel(f"{what} has a missing_go_to_left that is neither 0 nor 1")
    if max_depth != depth:
        raise DamagedModel(f"{what} says it is {max_depth} deep, its nodes make it {depth}")
    nodes = np.empty(node_count, dtype=NODE_DTYPE)
    for field in _NODE_FIELDS:
        nodes[field] = fields[field]
    tree = Tree(n_features, n_classes.astype(np.intp), n_outputs)
    tree.__setstate__({"max_depth": max_depth, "node_count": node_count, "nodes": nodes,
                       "values": np.ascontiguousarray(values)})
    return tree


def _check_tree_estimator(tree: BaseDecisionTree, name: str) -> None:
    """The estimator's own attributes agree with its tree: predict reads both."""
    built: Tree = tree.tree_
    if getattr(tree, "n_features_in_", None) != built.n_features:
        raise DamagedModel(f"its {name} takes {getattr(tree, 'n_features_in_', None)!r} inputs, "
                           f"its tree {built.n_features}")
    if getattr(tree, "n_outputs_", None) != built.n_outputs:
        raise DamagedModel(f"its {name} has {getattr(tree, 'n_outputs_', None)!r} outputs, its tree {built.n_outputs}")
    if hasattr(tree, "classes_"):
        classes = tree.classes_ if built.n_outputs > 1 else [tree.classes_]
        counts = [len(np.asarray(c).reshape(-1)) for c in classes]
        if list(built.n_classes) != counts:
            raise DamagedModel(f"its {name} knows {counts} classes, its tree {list(built.n_classes)}")


# -- the checks shared by trees -------------------------------------------------------------------

def check_binary_tree(left: np.ndarray, right: np.ndarray, what: str, *, leaf: int) -> int:
    """The depth of the binary tree whose node i has the children left[i] and right[i] (both
    `leaf` for a leaf); DamagedModel unless it is a proper tree rooted at node 0, every node
    reached once: a node's children come after it (so no path can cycle), and every node but
    the root is the child of exactly one node."""
    n = len(left)
    is_leaf = left == leaf
    if (is_leaf != (right == leaf)).any():
        node = int(np.flatnonzero(is_leaf != (right == leaf))[0])
        raise DamagedModel(f"{what}: node {node} has one child (a leaf has none, an inner node two)")
    nodes = np.arange(n)
    children = np.concatenate([left[~is_leaf], right[~is_leaf]])
    parents = np.concatenate([nodes[~is_leaf], nodes[~is_leaf]])
    bad = (children <= parents) | (children >= n)
    if bad.any():
        at = int(np.flatnonzero(bad)[0])
        where = f"outside its {n} nodes" if not 0 <= children[at] < n else "not after it"
        raise DamagedModel(f"{what}: node {int(parents[at])} has the child {int(children[at])}, which is {where}")
    reached = np.bincount(children, minlength=n)
    if reached[0] != 0 or (reached[1:] != 1).any():
        node = int(np.flatnonzero(reached[1:] != 1)[0]) + 1 if (reached[1:] != 1).any() else 0
        raise DamagedModel(f"{what}: node {node} is the child of {int(reached[node])} nodes, not of one")
    depths = np.zeros(n, dtype=np.int64)
    for node in range(n):  # parents come before their children
        if not is_leaf[node]:
            depths[[left[node], right[node]]] = depths[node] + 1
    return int(depths.max())


def _check_features(features: np.ndarray, n_features: int, what: str) -> None:
    outside = (features < 0) | (features >= n_features)
    if outside.any():
        raise DamagedModel(f"{what} splits on input {int(features[outside][0])}; it has {n_features} inputs")


def _check_finite(values: np.ndarray, what: str) -> None:
    if not np.isfinite(values).all():
        raise DamagedModel(f"{what} include {values[~np.isfinite(values)].reshape(-1)[0]}")


def _count(state: dict[str, Any], key: str, what: str, *, at_least: int) -> int:
    value = state.get(key)
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < at_least:
        raise DamagedModel(f"{what} has {key} {value!r}, not a whole number of at least {at_least}")
    return int(value)


def _array(state: Any, key: str, what: str, shape: tuple[int, ...] | None, kinds: str) -> np.ndarray:
    value = state.get(key) if isinstance(state, dict) else getattr(state, key, None)
    if not isinstance(value, np.ndarray) or value.dtype.kind not in kinds:
        raise DamagedModel(f"{what}'s {key} is {_described(value)}, not an array of "
                           f"{'whole numbers' if kinds in ('i', 'iu') else 'numbers'}")
    if shape is not None and value.shape != shape:
        raise DamagedModel(f"{what}'s {key} has the shape {value.shape}, not {shape}")
    return value


def _described(value: Any) -> str:
    return f"an array of {value.dtype}" if isinstance(value, np.ndarray) else f"a {type(value).__name__}"


# -- the other estimators roll makes ---------------------------------------------------------------

def check_model_tree(model: ModelTreeRegressor) -> None:
    """The arrays `ModelTreeRegressor.predict` walks: a proper tree, features in range, finite
    thresholds and leaf models of the inputs' width."""
    what = "its model tree"
    n = _count(model.__dict__, "node_count_", what, at_least=1)
    width = _count(model.__dict__, "n_features_in_", what, at_least=1)
    left, right = _array(model, "left_", what, (n,), "i"), _array(model, "right_", what, (n,), "i")
    feature, threshold = _array(model, "feature_", what, (n,), "i"), _array(model, "threshold_", what, (n,), "f")
    coef, intercept = _array(model, "coef_", what, (n, width), "f"), _array(model, "intercept_", what, (n,), "f")
    check_binary_tree(left, right, what, leaf=-1)
    inner = left != -1
    _check_features(feature[inner], width, what)
    _check_finite(threshold[inner], f"{what}'s thresholds")
    _check_finite(coef, f"{what}'s leaf models")
    _check_finite(intercept, f"{what}'s leaf models")
    if getattr(model, "n_leaves_", None) != int((~inner).sum()):
        raise DamagedModel(f"{what} says it has {getattr(model, 'n_leaves_', None)!r} leaves, its nodes "
                           f"{int((~inner).sum())}")


def check_network(network: MLPRegressor | MLPClassifier) -> None:
    """Layer after layer, the weights of a neural network fit together and the inputs' width."""
    what = f"its {type(network).__name__}"
    coefs, intercepts = getattr(network, "coefs_", None), getattr(network, "intercepts_", None)
    if not isinstance(coefs, list) or not isinstance(intercepts, list) or not coefs or len(coefs) != len(intercepts):
        raise DamagedModel(f"{what}'s weights (coefs_, intercepts_) are not two lists of a layer's arrays each")
    width = _count(network.__dict__, "n_features_in_", what, at_least=1)
    for layer, (weights, bias) in enumerate(zip(coefs, intercepts, strict=True)):
        if not isinstance(weights, np.ndarray) or weights.ndim != 2 or weights.dtype.kind != "f":
            raise DamagedModel(f"{what}'s layer {layer} weights are {_described(weights)}, not a matrix of numbers")
        if weights.shape[0] != width:
            raise DamagedModel(f"{what}'s layer {layer} takes {weights.shape[0]} values, the layer before gives {width}")
        width = weights.shape[1]
        if not isinstance(bias, np.ndarray) or bias.shape != (width,) or bias.dtype.kind != "f":
            raise DamagedModel(f"{what}'s layer {layer} has {width} units but intercepts of "
                               f"{getattr(bias, 'shape', type(bias).__name__)}")
        _check_finite(weights, f"{what}'s weights")
        _check_finite(bias, f"{what}'s weights")
    if getattr(network, "n_layers_", None) != len(coefs) + 1 or getattr(network, "n_outputs_", None) != width:
        raise DamagedModel(f"{what} says it has {getattr(network, 'n_layers_', None)!r} layers and "
                           f"{getattr(network, 'n_outputs_', None)!r} outputs; its weights make "
                           f"{len(coefs) + 1} and {width}")
    for attribute in ("activation", "out_activation_"):
        if getattr(network, attribute, None) not in _ACTIVATIONS:
            raise DamagedModel(f"{what}'s {attribute} is {getattr(network, attribute, None)!r}, "
                               f"not one of {', '.join(_ACTIVATIONS)}")


def check_scaler(scaler: StandardScaler) -> None:
    what = "its StandardScaler"
    width = _count(scaler.__dict__, "n_features_in_", what, at_least=1)
    for name in ("mean_", "scale_"):
        value = getattr(scaler, name, None)
        if value is not None:
            _check_finite(_array(scaler, name, what, (width,), "f"), f"{what}'s {name}")


def check_encoder(encoder: OneHotEncoder) -> None:
    what = "its one-hot encoder"
    categories = getattr(encoder, "categories_", None)
    if not isinstance(categories, list) or not categories:
        raise DamagedModel(f"{what}'s categories are {_described(categories)}, not a list of an input's symbols each")
    for number, known in enumerate(categories):
        if not isinstance(known, np.ndarray) or known.ndim != 1 or not len(known) or known.dtype.kind not in "OU":
            raise DamagedModel(f"{what}'s categories of its input {number} are {_described(known)}, "
                               "not a list of symbols")
        symbols = known.tolist()
        if not all(isinstance(s, str) for s in symbols) or len(set(symbols)) != len(symbols):
            raise DamagedModel(f"{what}'s categories of its input {number} are not distinct symbols: {symbols[:5]}")
        if symbols != sorted(symbols):
            raise DamagedModel(f"{what}'s categories of its input {number} are not in order: {symbols[:5]}")
    if getattr(encoder, "n_features_in_", None) != len(categories):
        raise DamagedModel(f"{what} takes {getattr(encoder, 'n_features_in_', None)!r} inputs and has "
                           f"categories for {len(categories)}")


CHECKS: dict[type, Callable[[Any], None]] = {ModelTreeRegressor: check_model_tree, MLPRegressor: check_network,
                                             MLPClassifier: check_network, StandardScaler: check_scaler,
                                             OneHotEncoder: check_encoder}


def check_parts(estimator: Any, depth: int = 0) -> None:
    """Runs the check of each part of `estimator` roll knows (CHECKS), in pipelines and column
    transformers too."""
    if depth > 20:
        raise DamagedModel("its estimators are nested more than 20 deep")
    check = CHECKS.get(type(estimator))
    if check is not None:
        check(estimator)
    if isinstance(estimator, Pipeline):
        for _, step in _steps(estimator):
            check_parts(step, depth + 1)
    elif isinstance(estimator, ColumnTransformer):
        for entry in getattr(estimator, "transformers_", None) or []:
            if not (isinstance(entry, tuple | list) and len(entry) == 3):
                raise DamagedModel("its column transformer's parts are not (name, transformer, columns) triples")
            check_parts(entry[1], depth + 1)
