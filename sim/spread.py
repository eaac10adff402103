"""A figure's spread over seeds: the mean and its 95 % interval (Student's t)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from scipy import stats

LEVEL = 0.95


def interval(values: Sequence[float], level: float = LEVEL) -> dict[str, Any]:
    """The mean of ``values`` and the ``level`` confidence interval of that mean, from the t
    distribution with n - 1 degrees of freedom; one value has no interval (low and high None)."""
    n = len(values)
    if n == 0:
        raise ValueError("an interval needs at least one value")
    mean = sum(values) / n
    if n == 1:
        return {"mean": mean, "low": None, "high": None, "n": 1, "values": list(values)}
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1))
    half = float(stats.t.ppf(0.5 + level / 2, n - 1)) * sd / math.sqrt(n)
    return {"mean": round(mean, 4), "low": round(mean - half, 4), "high": round(mean + half, 4), "n": n,
            "values": list(values)}


def spreads(samples: Sequence[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """For every figure that is a number in each of ``samples`` (one a seed), its interval."""
    keys = [key for key, value in samples[0].items() if _number(value)]
    return {key: interval([float(sample[key]) for sample in samples])
            for key in keys if all(_number(sample.get(key)) for sample in samples)}


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def shown(figure: dict[str, Any], digits: int = 2) -> str:
    """A figure as the table shows it: the mean [low, high]."""
    if figure["low"] is None:
        return f"{figure['mean']:.{digits}f}"
    return f"{figure['mean']:.{digits}f} [{figure['low']:.{digits}f}, {figure['high']:.{digits}f}]"
