"""Judging a learned model against the simplest one, predicting the training mean."""

from __future__ import annotations

from typing import Any

from sklearn.dummy import DummyRegressor
from sklearn.metrics import mean_absolute_error


def compare_to_mean(model: Any, X_train: Any, y_train: Any, X_test: Any,
                    y_test: Any) -> dict[str, float | int]:
    """Test-set MAE of the fitted `model` and of the mean of `y_train`, and the set sizes.

    `model` is used as it is (fitted on the training set by the caller); it is not refitted.
    """
    baseline = DummyRegressor(strategy="mean").fit(X_train, y_train)
    return {
        "model_mae": float(mean_absolute_error(y_test, model.predict(X_test))),
        "mean_mae": float(mean_absolute_error(y_test, baseline.predict(X_test))),
        "n_train": len(y_train),
        "n_test": len(y_test),
    }
