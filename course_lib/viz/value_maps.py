"""Plots for tabular MDPs: a value map with the greedy policy's arrows, paths on the grid, and convergence."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np

from course_lib.envs.gridworld import ACTIONS


def plot_value_map(
    env: gym.Env,
    V: np.ndarray,
    policy: Any = None,
    ax: Any = None,
    title: str = "State values V(s)",
    cmap: str = "viridis",
) -> Any:
    """Colour each cell by V(s), write the value in it, and draw the policy as arrows.

    ``env`` is a ``GridWorldEnv`` (or ``gym.make(...)`` of one); walls are grey, goal
    and trap cells are labelled.
    """
    world: Any = getattr(env, "unwrapped", env)  # Any: the GridWorld's cells and grid are not part of gymnasium's Env
    grid = world.to_grid(V)
    if ax is None:
        _, ax = plt.subplots(figsize=(1.1 * world.n_cols + 1.5, 1.1 * world.n_rows))
    masked = np.ma.masked_invalid(grid)
    image = ax.imshow(masked, cmap=cmap)
    image.cmap.set_bad("0.35")
    plt.colorbar(image, ax=ax, fraction=0.046, pad=0.04)
    for s, (r, c) in enumerate(world.cells):
        kind = world.grid[r, c]
        label = {"G": "GOAL", "T": "TRAP"}.get(kind, f"{V[s]:.2f}")
        ax.text(
            c,
            r + 0.32,
            label,
            ha="center",
            va="center",
            fontsize=8,
            color="white",
            bbox=dict(boxstyle="round,pad=0.1", fc="black", alpha=0.35, lw=0),
        )
        if policy is not None and kind in ".S":
            dr, dc = ACTIONS[int(policy[s])]
            ax.annotate(
                "",
                xy=(c + 0.3 * dc, r + 0.3 * dr - 0.1),
                xytext=(c - 0.3 * dc, r - 0.3 * dr - 0.1),
                arrowprops=dict(arrowstyle="->", color="white", lw=2),
            )
    ax.set_xticks(range(world.n_cols))
    ax.set_yticks(range(world.n_rows))
    ax.set_title(title)
    return ax


def plot_paths(env: Any, paths: dict, ax: Any = None, title: str = "Paths on the grid") -> Any:
    """Draw the grid (free cells light, traps red, goal green, walls dark) and one line per path.

    ``paths`` maps a label to a list of states, e.g. ``{"SARSA": model_free.greedy_path(env, policy)}``.
    """
    env = getattr(env, "unwrapped", env)
    colours = {
        ".": (0.92, 0.92, 0.92),
        "S": (0.78, 0.86, 1.0),
        "G": (0.35, 0.78, 0.35),
        "T": (0.86, 0.31, 0.31),
        "#": (0.24, 0.24, 0.24),
    }
    image = np.array([[colours[ch] for ch in row] for row in env.grid])
    if ax is None:
        _, ax = plt.subplots(figsize=(0.6 * env.n_cols + 1, 0.6 * env.n_rows + 0.6))
    ax.imshow(image)
    for k, (label, states) in enumerate(paths.items()):
        rows, cols = np.array([env.cells[s] for s in states]).T
        offset = 0.12 * (k - (len(paths) - 1) / 2)  # side by side where two paths share cells
        ax.plot(cols + offset, rows + offset, marker="o", lw=2.5, ms=4, label=f"{label} ({len(states) - 1} steps)")
    ax.set_xticks(np.arange(-0.5, env.n_cols), minor=True)
    ax.set_yticks(np.arange(-0.5, env.n_rows), minor=True)
    ax.grid(which="minor", color="white", lw=1)
    ax.tick_params(which="both", length=0, labelbottom=False, labelleft=False)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.02), ncol=len(paths), frameon=False)
    ax.set_title(title)
    return ax


def plot_convergence(
    deltas: Sequence[float] | np.ndarray, ax: Any = None, title: str = "Value iteration converges"
) -> Any:
    """The largest change of V per sweep, on a log scale: a straight line means geometric convergence."""
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 3))
    ax.semilogy(np.arange(1, len(deltas) + 1), deltas, marker=".")
    ax.set_xlabel("sweep")
    ax.set_ylabel(r"$\max_s |V_{k+1}(s) - V_k(s)|$")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    return ax
