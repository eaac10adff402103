"""Judging a learned model: against the simplest one (the training mean, the majority class) on
the same rows, by k-fold cross-validation, and against another model by a paired test."""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import RollError

log = logging.getLogger(__name__)


def compare_to_mean(model: Any, X_train: Any, y_train: Any, X_test: Any,
                    y_test: Any) -> dict[str, float | int]:
    """Test-set MAE of the fitted `model` and of the mean of `y_train`, and the set sizes.

    `model` is used as it is (fitted on the training set by the caller); it is not refitted.
    """
    from sklearn.dummy import DummyRegressor
    from sklearn.metrics import mean_absolute_error

    baseline = DummyRegressor(strategy="mean").fit(X_train, y_train)
    return {
        "model_mae": float(mean_absolute_error(y_test, model.predict(X_test))),
        "mean_mae": float(mean_absolute_error(y_test, baseline.predict(X_test))),
        "n_train": len(y_train),
        "n_test": len(y_test),
    }


# -- how good a learned model is: against its baseline, on the same rows ------------------------
# scikit-learn and scipy are imported inside the functions below: the commands that only read
# experiences (roll observe, episodes, query, check, models) never import them.

SIGNIFICANCE = 0.05  # a one-sided paired t-test must reach this for a difference to count
FEW_HELD_OUT = 10  # fewer held-out rows than this give a rough figure: warned about
CROSS_VALIDATION_BELOW = 50  # fewer rows than this are also cross-validated, k-fold
CROSS_VALIDATION_FOLDS = 5
BASELINE_SYSTEMS = ("mean", "majority_class")  # learning systems that are their own baseline


def is_numeric(y: Any) -> bool:
    """Numbers are predicted (a regression); anything else, symbols or booleans, are classes."""
    return np.asarray(y).dtype.kind == "f"


def row_losses(predicted: Any, y: Any) -> np.ndarray:
    """A row per example, a column per output: the absolute error of a number, in the output's
    unit, or 1.0 for a wrong class and 0.0 for a right one."""
    actual = np.asarray(y)
    actual = actual.reshape(len(actual), -1)
    guessed = np.asarray(predicted).reshape(actual.shape)
    if is_numeric(actual):
        return np.abs(guessed.astype(float) - actual)
    return (guessed != actual).astype(float)


def fit_baseline(X: Any, y: Any) -> Any:
    """The simplest model of the training rows: their mean for numbers, their most frequent class
    for symbols."""
    from sklearn.dummy import DummyClassifier, DummyRegressor

    if is_numeric(y):
        return DummyRegressor(strategy="mean").fit(X, y)
    return DummyClassifier(strategy="most_frequent").fit(X, y)


def baseline_name(y: Any) -> str:
    return "the mean" if is_numeric(y) else "the majority class"


@dataclass(frozen=True)
class HeldOutScores:
    """A model's error on held-out rows and its baseline's on the same rows, per output, each in
    the output's unit (`metric`: mean_absolute_error of numbers, error_rate of classes); `fit`
    is R² of a number, accuracy of a class (None where it is undefined, e.g. one row).
    `losses` are the model's per-row losses, for the paired comparison with another model."""

    metric: str
    baseline: str
    errors: dict[str, float]
    baseline_errors: dict[str, float]
    fit_name: str
    fit: dict[str, float | None]
    losses: np.ndarray = field(repr=False, compare=False)

    def relative_error(self) -> float:
        """The error relative to the baseline's, averaged over the outputs: unit-free, so that
        seconds and square seconds are never added up; below 1 is better than the baseline."""
        return float(np.mean([_ratio(self.errors[name], self.baseline_errors[name]) for name in self.errors]))

    def beats_baseline(self) -> bool:
        """Better than the baseline: for one output a lower error, for several a relative error below 1."""
        return self.relative_error() < 1.0


def _ratio(error: float, baseline: float) -> float:
    if baseline > 0.0:
        return error / baseline
    return 1.0 if error == 0.0 else float("inf")  # the baseline is exact: nothing can beat it


def held_out_scores(model: Any, outputs: Sequence[str], X_train: Any, y_train: Any, X_test: Any,
                    y_test: Any) -> HeldOutScores:
    """The scores of the fitted `model` and of the baseline fit on the training rows, on the
    held-out rows."""
    predicted = model.predict(X_test)
    losses = row_losses(predicted, y_test)
    baseline_losses = row_losses(fit_baseline(X_train, y_train).predict(X_test), y_test)
    numeric = is_numeric(y_test)
    return HeldOutScores(
        metric="mean_absolute_error" if numeric else "error_rate", baseline=baseline_name(y_test),
        errors=dict(zip(outputs, map(float, losses.mean(axis=0)), strict=True)),
        baseline_errors=dict(zip(outputs, map(float, baseline_losses.mean(axis=0)), strict=True)),
        fit_name="R²" if numeric else "accuracy",
        fit=dict(zip(outputs, _fit_scores(predicted, y_test, numeric), strict=True)), losses=losses)


def _fit_scores(predicted: Any, y: Any, numeric: bool) -> list[float | None]:
    actual = np.asarray(y)
    actual = actual.reshape(len(actual), -1)
    guessed = np.asarray(predicted).reshape(actual.shape)
    if not numeric:
        return [float(np.mean(guessed[:, i] == actual[:, i])) for i in range(actual.shape[1])]
    from sklearn.metrics import r2_score

    # R² compares with the variance of the held-out values: undefined for one row or equal values
    return [float(r2_score(actual[:, i], guessed[:, i].astype(float)))
            if len(actual) > 1 and np.ptp(actual[:, i]) > 0 else None for i in range(actual.shape[1])]


@dataclass(frozen=True)
class CrossValidation:
    """k-fold cross-validation over every row: the mean error of the model and of its baseline
    over the folds, per output, in the output's unit."""

    folds: int
    rows: int
    errors: dict[str, float]
    baseline_errors: dict[str, float]

    def to_dict(self) -> dict[str, Any]:
        return {"folds": self.folds, "rows": self.rows, "errors": self.errors, "baseline_errors": self.baseline_errors}


def cross_validate(fit: Callable[[Any, Any], Any], X: Any, y: Any, outputs: Sequence[str],
                   folds: int = CROSS_VALIDATION_FOLDS) -> CrossValidation | None:
    """`fit(X, y)` (a fitted model) cross-validated by shuffled k-fold over the rows, beside the
    baseline on the same folds; None when a fold cannot be fit or answered (too few rows, a class
    or symbol only some folds have): the held-out figures then stand alone."""
    from sklearn.model_selection import KFold

    splits = min(folds, len(X))
    if splits < 2:
        return None
    errors, baseline_errors = [], []
    try:
        for train, test in KFold(n_splits=splits, shuffle=True, random_state=0).split(X):
            model = fit(X[train], y[train])
            errors.append(row_losses(model.predict(X[test]), y[test]).mean(axis=0))
            baseline = fit_baseline(X[train], y[train])
            baseline_errors.append(row_losses(baseline.predict(X[test]), y[test]).mean(axis=0))
    except (ValueError, TypeError, RollError) as error:
        log.info("no cross-validation: %s", error)
        return None
    return CrossValidation(splits, len(X), dict(zip(outputs, map(float, np.mean(errors, axis=0)), strict=True)),
                           dict(zip(outputs, map(float, np.mean(baseline_errors, axis=0)), strict=True)))


@dataclass(frozen=True)
class PairedComparison:
    """The new model's per-row losses against another's on the same rows, per output: the mean
    difference (new minus other; negative is better) and one-sided paired t-test p-values."""

    rows: int
    differences: dict[str, float]
    p_better: dict[str, float]
    p_worse: dict[str, float]

    def better_beyond_noise(self) -> bool:
        """Better on some output at the SIGNIFICANCE level, and worse at that level on none."""
        return (any(p < SIGNIFICANCE for p in self.p_better.values())
                and not any(p < SIGNIFICANCE for p in self.p_worse.values()))

    def p_value(self) -> float:
        return min(self.p_better.values())


def paired_comparison(new_losses: np.ndarray, other_losses: np.ndarray, outputs: Sequence[str]) -> PairedComparison:
    """A one-sided paired t-test per output on the per-row losses of two models on the same rows.

    Equal losses on every row are no difference (p = 1); a difference the same on every row is
    taken as certain (p = 0) when there are two rows or more, and one row proves nothing."""
    better, worse, differences = {}, {}, {}
    for i, name in enumerate(outputs):
        difference = new_losses[:, i] - other_losses[:, i]
        differences[name] = float(difference.mean())
        better[name], worse[name] = _one_sided(difference)
    return PairedComparison(len(new_losses), differences, better, worse)


def _one_sided(difference: np.ndarray) -> tuple[float, float]:
    """(p that the new losses are lower, p that they are higher)."""
    if len(difference) < 2 or np.allclose(difference, 0.0, rtol=0.0, atol=1e-12):
        return 1.0, 1.0
    if np.ptp(difference) <= 1e-9 * max(1.0, float(np.abs(difference).max())):  # no spread: t is infinite
        return (0.0, 1.0) if difference[0] < 0 else (1.0, 0.0)
    from scipy.stats import ttest_1samp

    return (float(ttest_1samp(difference, 0.0, alternative="less").pvalue),
            float(ttest_1samp(difference, 0.0, alternative="greater").pvalue))
