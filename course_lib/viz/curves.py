"""Learning curves from the training logs that the agents return (``agent.learn(...)``).

    from course_lib.viz.curves import plot_returns, plot_seeds, plot_losses
    plot_returns(log, window=20)                       # one run: raw returns and a moving mean
    plot_seeds({"PPO": ppo_logs, "PPO+SIL": sil_logs})  # several seeds: mean and 95 % band
    plot_losses(log)                                   # every logged loss, one panel each

Each helper takes a ``TrainingLog``, its dict, a ``.json`` file or a checkpoint path, and
returns the matplotlib axes it drew on (pass ``ax=`` to draw into your own figure).
"""

from __future__ import annotations

import math
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt

from course_lib.agents.logs import TrainingLog

# Two-sided 95 % Student-t critical values by degrees of freedom (n seeds - 1); 1.96 beyond 30.
_T95 = [
    12.706,
    4.303,
    3.182,
    2.776,
    2.571,
    2.447,
    2.365,
    2.306,
    2.262,
    2.228,
    2.201,
    2.179,
    2.160,
    2.145,
    2.131,
    2.120,
    2.110,
    2.101,
    2.093,
    2.086,
    2.080,
    2.074,
    2.069,
    2.064,
    2.060,
    2.056,
    2.052,
    2.048,
    2.045,
    2.042,
]


def smooth(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing moving average: point i is the mean of the last ``window`` values up to i."""
    values = np.asarray(values, float)
    if window <= 1 or len(values) == 0:
        return values
    c = np.cumsum(np.insert(values, 0, 0.0))
    i = np.arange(1, len(values) + 1)
    lo = np.maximum(0, i - window)
    return (c[i] - c[lo]) / (i - lo)


def mean_band(curves: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows = runs, columns = common x points -> (mean, lower, upper): the 95 % confidence
    interval of the mean over runs (Student t). One run gives a band of zero width."""
    runs = np.asarray(curves, float)
    if runs.ndim != 2 or runs.shape[0] < 1:
        raise ValueError(f"curves must be a 2-D array (runs x points), got shape {runs.shape}")
    mean = runs.mean(0)
    n = len(runs)
    if n < 2:
        return mean, mean, mean
    t = _T95[n - 2] if n - 1 <= len(_T95) else 1.96
    half = t * runs.std(0, ddof=1) / math.sqrt(n)
    return mean, mean - half, mean + half


def seed_band(logs: Any, window: int = 20, points: int = 200) -> tuple:
    """Smoothed return curves of several runs on a common step grid -> (steps, mean, lower, upper).

    The band is the 95 % confidence interval of the mean over runs (Student t). The grid
    ends at the shortest run, so every point averages every seed.
    """
    logs = [TrainingLog.load(log) for log in logs]
    logs = [log for log in logs if len(log) > 0]
    if not logs:
        raise ValueError("no finished episodes in these logs")
    end = min(log.steps[-1] for log in logs)
    start = max(log.steps[0] for log in logs)
    grid = np.linspace(start, end, points)
    curves = np.stack([np.interp(grid, log.steps, smooth(log.returns, window)) for log in logs])
    return (grid, *mean_band(curves))


def plot_returns(log: Any, window: int = 20, ax: Any = None, label: str | None = None, color: Any = None) -> Any:
    """Episode returns against training steps: faint raw points and their moving mean."""
    log = TrainingLog.load(log)
    ax = ax or plt.figure(figsize=(6, 3.5)).gca()
    line = ax.plot(log.steps, smooth(log.returns, window), label=label or f"mean of last {window}", color=color)[0]
    ax.scatter(log.steps, log.returns, s=4, alpha=0.25, color=line.get_color())
    ax.set(xlabel="environment steps", ylabel="episode return")
    ax.legend()
    return ax


def plot_seeds(runs: dict, window: int = 20, ax: Any = None, points: int = 200) -> Any:
    """``{label: [log, log, ...]}``: each label's mean curve over its seeds with a 95 % band."""
    ax = ax or plt.figure(figsize=(6, 3.5)).gca()
    for label, logs in runs.items():
        grid, mean, lo, hi = seed_band(logs, window, points)
        line = ax.plot(grid, mean, label=f"{label} ({len(logs)} seeds)")[0]
        ax.fill_between(grid, lo, hi, alpha=0.25, color=line.get_color())
    ax.set(xlabel="environment steps", ylabel=f"episode return (mean of last {window})")
    ax.legend()
    return ax


def plot_losses(log: Any, names: Any = None, axes: Any = None, window: int = 1) -> Any:
    """One panel per logged loss (or the given ``names``), against training steps."""
    log = TrainingLog.load(log)
    names = list(log.losses) if names is None else list(names)
    missing = [n for n in names if n not in log.losses]
    if missing:
        raise ValueError(f"no losses named {missing} in this log; it has {sorted(log.losses)}")
    if axes is None:
        cols = min(3, max(1, len(names)))
        rows = math.ceil(len(names) / cols)
        _, axes = plt.subplots(rows, cols, figsize=(4 * cols, 2.8 * rows), squeeze=False)
        for ax in axes.flat[len(names) :]:
            ax.set_visible(False)
        axes = list(axes.flat)
    for ax, name in zip(axes, names, strict=False):  # a grid may hold more axes than names (hidden above)
        entry = log.losses[name]
        ax.plot(entry["step"], smooth(entry["value"], window))
        ax.set(title=name, xlabel="environment steps")
    return axes


def plot_curriculum(run: dict, ax: Any = None) -> Any:
    """One ``humanoid_walk_*.json`` run across its curriculum: the speed over 10 s on the validation seeds
    against the 0.5 m/s aim, the standing share ``w``, the helping hand's share of its force (gone at
    ``fade`` of training) and the step of the kept policy. Returns the axes."""
    steps = [p["step"] for p in run["curve"]]
    fade = (run["assist"] or {}).get("fade", 0.7)
    if ax is None:
        _, ax = plt.subplots(figsize=(8, 3.4))
    ax.plot(steps, [p["mean_speed"] for p in run["curve"]], "o-", ms=3, label="speed over 10 s, validation seeds")
    ax.axhline(0.5, color="k", ls=":", label="aim 0.5 m/s")
    ax.plot(steps, [p["stand_weight"] for p in run["curve"]], color="tab:gray", label="standing share w")
    hand = [max(0.0, 1 - s / run["steps"] / fade) for s in steps]
    ax.plot(steps, hand, color="tab:orange", label="helping hand (share of its force)")
    ax.axvline(run["best"]["step"], color="tab:green", ls="--", lw=1, label="kept policy")
    title = f"PPO walking across the curriculum, {run['wall_clock_s'] / 60:.0f} min on the 2-core machine"
    ax.set(xlabel="environment steps", ylim=(-0.5, 1.05), title=title)
    ax.legend(fontsize=7, loc="lower right")
    return ax
