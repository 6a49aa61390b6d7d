"""GridWorld: the course's first MDP, small enough to solve exactly.

The agent walks on a grid of cells. ``S`` is the start, ``G`` the goal, ``T`` a trap,
``#`` a wall and ``.`` a free cell. Each step costs ``step_reward``; entering the goal
pays ``goal_reward`` and entering a trap ``trap_reward``, and both end the episode.
With probability ``slip`` the move goes sideways instead (half to each side), like a
wheel slipping on a wet floor. Bumping into a wall or the edge leaves the agent where
it is.

Unlike the robots, this environment exposes its model, so exact methods
(``course_lib.tabular``) can use it:

- ``env.P[s, a, s2]``: probability of landing in ``s2`` after action ``a`` in ``s``;
- ``env.R[s, a]``: expected immediate reward of action ``a`` in ``s``;
- goal and trap cells are absorbing with zero reward, so their value is 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from gymnasium import spaces

from course_lib.envs.base import CourseEnv, make_config

# Action index -> (row change, column change), and the arrow used in printouts.
ACTIONS = {0: (-1, 0), 1: (0, 1), 2: (1, 0), 3: (0, -1)}
ACTION_NAMES = ("up", "right", "down", "left")
ARROWS = ("↑", "→", "↓", "←")

DEFAULT_LAYOUT = (
    "S...#",
    ".#...",
    "...T.",
    ".T.#.",
    "....G",
)


@dataclass
class GridWorldConfig:
    """Everything that defines the GridWorld MDP."""

    layout: tuple[str, ...] = field(default_factory=lambda: DEFAULT_LAYOUT)
    slip: float = 0.1  # probability that a move goes sideways instead
    step_reward: float = -0.04  # cost of every step (a "hurry up" signal)
    goal_reward: float = 1.0  # reward for entering G
    trap_reward: float = -1.0  # reward for entering T

    def validate(self) -> None:
        rows = [len(r) for r in self.layout]
        if not rows or min(rows) != max(rows):
            raise ValueError(f"GridWorld layout rows must all have the same length, got lengths {rows}")
        cells = "".join(self.layout)
        bad = set(cells) - set("SGT#.")
        if bad:
            raise ValueError(f"GridWorld layout has unknown cell characters {sorted(bad)}; use S G T # .")
        if cells.count("S") != 1:
            raise ValueError(f"GridWorld layout needs exactly one start 'S', found {cells.count('S')}")
        if "G" not in cells:
            raise ValueError("GridWorld layout needs at least one goal 'G'")
        if not 0.0 <= self.slip <= 1.0:
            raise ValueError(f"slip must be a probability in [0, 1], got {self.slip}")


class GridWorldEnv(CourseEnv):
    """A slippery grid with a goal, traps and a step cost; observation is the cell index.

    It takes no reset options. Registered with a 100-step ``TimeLimit`` (``course_lib.envs``).
    """

    metadata = {"render_modes": ["ansi", "rgb_array"], "render_fps": 4}
    env_name = "GridWorld-v0"
    action_meaning = ", ".join(f"{i} {name}" for i, name in enumerate(ACTION_NAMES))

    def __init__(self, config: GridWorldConfig | None = None, render_mode: str | None = None, **overrides):
        self.config = make_config(GridWorldConfig, config, overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        self.grid = np.array([list(row) for row in self.config.layout])
        self.n_rows, self.n_cols = self.grid.shape
        # States are the non-wall cells, numbered row by row.
        self.cells = [(r, c) for r in range(self.n_rows) for c in range(self.n_cols) if self.grid[r, c] != "#"]
        self.index = {cell: i for i, cell in enumerate(self.cells)}
        self.n_states, self.n_actions = len(self.cells), len(ACTIONS)
        self.observation_space = spaces.Discrete(self.n_states)
        self.action_space = spaces.Discrete(self.n_actions)
        self.start_state = self.index[tuple(np.argwhere(self.grid == "S")[0])]
        self.terminal = np.array([self.grid[cell] in "GT" for cell in self.cells])
        self.P, self.R = self._build_model()
        self.state = self.start_state

    # -- the model -------------------------------------------------------------------
    def _move(self, cell, action):
        dr, dc = ACTIONS[action]
        r, c = cell[0] + dr, cell[1] + dc
        if 0 <= r < self.n_rows and 0 <= c < self.n_cols and self.grid[r, c] != "#":
            return (r, c)
        return cell  # bumped into a wall or the edge

    def _entry_reward(self, cell):
        kind = self.grid[cell]
        if kind == "G":
            return self.config.goal_reward
        if kind == "T":
            return self.config.trap_reward
        return self.config.step_reward

    def outcomes(self, state: int, action: int) -> Any:
        """List of (probability, next_state, reward) for taking ``action`` in ``state``."""
        if self.terminal[state]:
            return [(1.0, state, 0.0)]
        cell = self.cells[state]
        slip = self.config.slip
        sideways = ((action + 1) % 4, (action + 3) % 4)
        result = [(1.0 - slip, action)] + [(slip / 2, a) for a in sideways]
        out = []
        for prob, actual in result:
            if prob > 0:
                nxt = self._move(cell, actual)
                out.append((prob, self.index[nxt], self._entry_reward(nxt)))
        return out

    def _build_model(self):
        P = np.zeros((self.n_states, self.n_actions, self.n_states))
        R = np.zeros((self.n_states, self.n_actions))
        for s in range(self.n_states):
            for a in range(self.n_actions):
                for prob, s2, r in self.outcomes(s, a):
                    P[s, a, s2] += prob
                    R[s, a] += prob * r
        return P, R

    # -- the gymnasium interface ------------------------------------------------------
    # reset() and step() (course_lib.envs.base.CourseEnv) check the options and the action, then call these.
    def _reset(self, options: dict):
        self.state = self.start_state
        return self.state, {"cell": self.cells[self.state]}

    def _step(self, action: int):
        outcomes = self.outcomes(self.state, action)
        probs = np.array([o[0] for o in outcomes])
        prob, s2, reward = outcomes[self.np_random.choice(len(outcomes), p=probs / probs.sum())]
        self.state = s2
        terminated = bool(self.terminal[s2])
        return s2, float(reward), terminated, False, {"cell": self.cells[s2]}

    # -- pictures ---------------------------------------------------------------------
    def to_grid(self, values: np.ndarray) -> np.ndarray:
        """Lay a per-state array out on the grid (walls become NaN), for plots."""
        out = np.full((self.n_rows, self.n_cols), np.nan)
        for s, cell in enumerate(self.cells):
            out[cell] = values[s]
        return out

    def render(self) -> Any:
        if self.render_mode == "ansi":
            return self.render_text()
        if self.render_mode == "rgb_array":
            return self._render_rgb()
        return None

    def render_text(self, policy: Any = None) -> str:
        """The grid as text; with a policy (one action per state), arrows on free cells."""
        lines = []
        for r in range(self.n_rows):
            row = []
            for c in range(self.n_cols):
                ch = self.grid[r, c]
                s = self.index.get((r, c))
                if s is not None and s == self.state and policy is None:
                    ch = "A"
                elif policy is not None and ch in ".S":
                    ch = ARROWS[int(policy[s])]
                row.append(ch)
            lines.append(" ".join(row))
        return "\n".join(lines)

    def _render_rgb(self, cell_px: int = 32) -> np.ndarray:
        colours = {
            ".": (235, 235, 235),
            "S": (200, 220, 255),
            "G": (90, 200, 90),
            "T": (220, 80, 80),
            "#": (60, 60, 60),
        }
        img = np.zeros((self.n_rows * cell_px, self.n_cols * cell_px, 3), dtype=np.uint8)
        for r in range(self.n_rows):
            for c in range(self.n_cols):
                img[r * cell_px : (r + 1) * cell_px, c * cell_px : (c + 1) * cell_px] = colours[self.grid[r, c]]
        r, c = self.cells[self.state]
        q = cell_px // 4
        img[r * cell_px + q : (r + 1) * cell_px - q, c * cell_px + q : (c + 1) * cell_px - q] = (30, 60, 200)
        img[:, ::cell_px] = 120
        img[::cell_px, :] = 120
        return img
