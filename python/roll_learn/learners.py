"""Learning systems (RoLL paper, 5.2): the spec's words for scikit-learn estimators; model files.

`learning_system(regression_tree, [min_samples_leaf(3)])` becomes
`make_learner("regression_tree", {"min_samples_leaf": 3})`. Add a system by mapping a word in
the plain dict `LEARNING_SYSTEMS` to a `LearningSystem`; its options are its estimator's
parameters. Models are saved with skops and loaded trusting only `TRUSTED_TYPES`.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import skops.io
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.neural_network import MLPRegressor
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.tree import DecisionTreeRegressor
from sklearn.utils.validation import check_is_fitted, validate_data

from roll_learn.errors import ConfigError, NotEnoughExperiences

logger = logging.getLogger(__name__)

DEFAULT_MIN_EXAMPLES = 10


class MeanRegressor(RegressorMixin, BaseEstimator):
    """Predicts the mean of the training targets whatever the input (the paper's "average")."""

    def fit(self, X: Any, y: Any) -> MeanRegressor:
        X, y = validate_data(self, X, y, y_numeric=True, multi_output=True)
        self.mean_ = np.mean(y, axis=0)
        return self

    def predict(self, X: Any) -> np.ndarray:
        check_is_fitted(self)
        X = validate_data(self, X, reset=False)
        return np.tile(self.mean_, (X.shape[0],) + (1,) * np.ndim(self.mean_))

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.regressor_tags.poor_score = True
        tags.target_tags.multi_output = True
        return tags


@dataclass(frozen=True)
class LearningSystem:
    """How to build a system's estimator; its options are the parameters named `prefix...`."""

    build: Callable[[], BaseEstimator]
    option_prefix: str = ""

    def option_names(self, estimator: BaseEstimator) -> list[str]:
        names = (name.removeprefix(self.option_prefix) for name in estimator.get_params()
                 if name.startswith(self.option_prefix))
        return sorted(name for name in names if "__" not in name)


def _scaled_neural_network() -> Pipeline:
    return Pipeline([("scale", StandardScaler()), ("mlp", MLPRegressor(random_state=0))])


LEARNING_SYSTEMS: dict[str, LearningSystem] = {
    "regression_tree": LearningSystem(lambda: DecisionTreeRegressor(random_state=0)),
    "neural_network": LearningSystem(_scaled_neural_network, option_prefix="mlp__"),
    "mean": LearningSystem(MeanRegressor),
}


def make_learner(system: str, options: Mapping[str, Any]) -> BaseEstimator:
    """An unfitted estimator for the spec's `learning_system(system, options)`.

    Raises ConfigError for an unknown system or option; option values are checked by fit.
    """
    learning_system = LEARNING_SYSTEMS.get(system)
    if learning_system is None:
        raise ConfigError(f"unknown learning system {system!r}; known: "
                          f"{', '.join(sorted(LEARNING_SYSTEMS))}")
    estimator = learning_system.build()
    known = learning_system.option_names(estimator)
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise ConfigError(f"learning system {system} has no option {', '.join(unknown)}; "
                          f"its options: {', '.join(known) or 'none'}")
    prefix = learning_system.option_prefix
    return estimator.set_params(**{prefix + name: value for name, value in options.items()})


def fit_learner(system: str, options: Mapping[str, Any], X: Any, y: Any, *, problem_id: str,
                min_examples: int = DEFAULT_MIN_EXAMPLES) -> BaseEstimator:
    """The estimator of `system` fitted to (X, y) for the learning problem `problem_id`.

    Raises NotEnoughExperiences when y has fewer than `min_examples` rows.
    """
    learner = make_learner(system, options)
    if len(y) < min_examples:
        raise NotEnoughExperiences(f"learning {problem_id} needs at least {min_examples} "
                                   f"experiences, has {len(y)}")
    logger.info("learning %s with %s on %d experiences", problem_id, system, len(y))
    return learner.fit(X, y)


# Every type in a model file of the systems above that skops does not trust by itself.
TRUSTED_TYPES: tuple[str, ...] = (
    "roll_learn.learners.MeanRegressor",
    "sklearn.neural_network._stochastic_optimizers.AdamOptimizer",
    "sklearn.neural_network._stochastic_optimizers.SGDOptimizer",
    "sklearn.tree._tree.Tree",
)


def save_model(estimator: BaseEstimator, path: str | os.PathLike[str]) -> None:
    """Write `estimator` to the skops file `path` (replaced whole, never left half written)."""
    path = Path(path)
    temporary = path.with_name(path.name + ".tmp")
    skops.io.dump(estimator, temporary)
    os.replace(temporary, path)


def load_model(path: str | os.PathLike[str], *, extra_trusted: Sequence[str] = ()) -> Any:
    """Read a model saved by `save_model`, trusting `TRUSTED_TYPES` and `extra_trusted` only.

    A file with another type raises skops' UntrustedTypesFoundException; add the type of a
    learning system of your own with `extra_trusted`.
    """
    return skops.io.load(path, trusted=[*TRUSTED_TYPES, *extra_trusted])
