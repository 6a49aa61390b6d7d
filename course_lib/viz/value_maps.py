"""Plots for tabular MDPs: a value map with the greedy policy's arrows, and convergence."""
from __future__ import annotations

from typing import Any

import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np

from course_lib.envs.gridworld import ACTIONS


def plot_value_map(env: gym.Env, V: np.ndarray, policy: Any = None, ax: Any = None, title: str = "State values V(s)", cmap: str = "viridis") -> Any:
    """Colour each cell by V(s), write the value in it, and draw the policy as arrows.

    ``env`` is a ``GridWorldEnv`` (or ``gym.make(...)`` of one); walls are grey, goal
    and trap cells are labelled.
    """
    env = getattr(env, "unwrapped", env)
    grid = env.to_grid(V)
    if ax is None:
        _, ax = plt.subplots(figsize=(1.1 * env.n_cols + 1.5, 1.1 * env.n_rows))
    masked = np.ma.masked_invalid(grid)
    image = ax.imshow(masked, cmap=cmap)
    image.cmap.set_bad("0.35")
    plt.colorbar(image, ax=ax, fraction=0.046, pad=0.04)
    for s, (r, c) in enumerate(env.cells):
        kind = env.grid[r, c]
        label = {"G": "GOAL", "T": "TRAP"}.get(kind, f"{V[s]:.2f}")
        ax.text(c, r + 0.32, label, ha="center", va="center", fontsize=8, color="white",
                bbox=dict(boxstyle="round,pad=0.1", fc="black", alpha=0.35, lw=0))
        if policy is not None and kind in ".S":
            dr, dc = ACTIONS[int(policy[s])]
            ax.annotate("", xy=(c + 0.3 * dc, r + 0.3 * dr - 0.1), xytext=(c - 0.3 * dc, r - 0.3 * dr - 0.1),
                        arrowprops=dict(arrowstyle="->", color="white", lw=2))
    ax.set_xticks(range(env.n_cols))
    ax.set_yticks(range(env.n_rows))
    ax.set_title(title)
    return ax


def plot_convergence(deltas: np.ndarray, ax: Any = None, title: str = "Value iteration converges") -> Any:
    """The largest change of V per sweep, on a log scale: a straight line means geometric convergence."""
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 3))
    ax.semilogy(np.arange(1, len(deltas) + 1), deltas, marker=".")
    ax.set_xlabel("sweep")
    ax.set_ylabel(r"$\max_s |V_{k+1}(s) - V_k(s)|$")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    return ax
