"""Figures over training seeds, as the field reports them (Agarwal et al., NeurIPS 2021, ``rliable``).

A cell of the matrix is trained on several seeds; one number hides how much they differ. So a
cell is reported by its seeds' mean, the interquartile mean (IQM: the mean of the middle 50% of
the values, robust to one odd seed yet using more than the median), the worst seed, and a 95%
percentile bootstrap interval of the mean (resampling the seeds; with one task per cell the
stratified bootstrap of ``rliable`` is this plain one)::

    summary = over_seeds([0.97, 0.91, 0.96, 1.0, 0.88], higher_is_better=True)
    summary["mean"], summary["iqm"], summary["worst"], summary["ci95"]
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def iqm(values: Sequence[float]) -> float:
    """The interquartile mean: the mean of the values between the 25th and 75th percentiles, each
    value weighted by the share of it that lies inside (``scipy.stats.trim_mean(x, 0.25)``, and
    rliable's, for n divisible by 4; for any n, the trimmed mean with fractional end weights)."""
    x = np.sort(np.asarray(values, dtype=float))
    n = len(x)
    if n == 0:
        raise ValueError("iqm needs at least one value")
    cut = n / 4  # the quarter of the values to drop at each end, possibly fractional
    weights = np.clip(np.minimum(np.arange(1, n + 1) - cut, n - cut - np.arange(n)), 0.0, 1.0)
    return float(np.sum(weights * x) / np.sum(weights))


def bootstrap_ci(values: Sequence[float], level: float = 0.95, resamples: int = 10_000, seed: int = 0) -> list[float]:
    """A percentile bootstrap interval of the mean: resample the seeds with replacement ``resamples``
    times (a fixed generator seed, so the same values give the same interval)."""
    x = np.asarray(values, dtype=float)
    if len(x) == 0:
        raise ValueError("bootstrap_ci needs at least one value")
    if not 0 < level < 1:
        raise ValueError(f"level must be between 0 and 1, got {level}")
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, len(x), size=(resamples, len(x)))].mean(axis=1)
    alpha = (1 - level) / 2
    return [float(np.quantile(means, alpha)), float(np.quantile(means, 1 - alpha))]


def over_seeds(values: Sequence[float], higher_is_better: bool = True) -> dict:
    """Mean, IQM, worst seed (lowest, or highest where lower is better), 95% bootstrap interval."""
    x = [float(v) for v in values]
    if not x or not all(math.isfinite(v) for v in x):
        raise ValueError(f"over_seeds needs finite values, got {values!r}")
    return {
        "values": x,
        "mean": float(np.mean(x)),
        "iqm": iqm(x),
        "worst": min(x) if higher_is_better else max(x),
        "ci95": bootstrap_ci(x),
        "seeds": len(x),
    }
