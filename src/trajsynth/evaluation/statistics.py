"""Intervals for the evaluation: bootstrap over test pairs (scipy.stats.bootstrap).

Every score of the cross-validated evaluation is one number per test pair (a pair is in the
test split of exactly one fold), so a method's interval is the percentile bootstrap of the
mean over all pairs pooled over folds, and a model's difference from a baseline is the
bootstrap of the mean per-pair difference (paired: both scored on the same pairs).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.stats import bootstrap

CONFIDENCE = 0.95


def mean_ci(
    values, *, confidence: float = CONFIDENCE, n_resamples: int = 2000, seed: int = 0
) -> tuple[float, float, float, int]:
    """(mean, low, high, n) of the finite ``values``: the percentile bootstrap interval of the mean.

    NaN entries (a pair a method cannot score, e.g. same-pair spread of a one-demonstration
    pair) are left out and not counted in n. With fewer than two values the interval is NaN.
    """
    x = np.asarray(values, dtype=float).ravel()
    x = x[np.isfinite(x)]
    if len(x) == 0:
        return math.nan, math.nan, math.nan, 0
    m = float(x.mean())
    if len(x) == 1:
        return m, math.nan, math.nan, 1
    res = bootstrap(
        (x,),
        np.mean,
        confidence_level=confidence,
        n_resamples=n_resamples,
        method="percentile",
        random_state=np.random.default_rng(seed),
    )
    return m, float(res.confidence_interval.low), float(res.confidence_interval.high), len(x)


def paired_difference_ci(a, b, **kwargs) -> tuple[float, float, float, int]:
    """mean_ci of the per-pair differences a - b, over the pairs where both are finite."""
    return mean_ci(np.asarray(a, dtype=float) - np.asarray(b, dtype=float), **kwargs)
