"""A wrapper that watches: the actions that reach the robot, to measure smoothness."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np


class ActionRecorder(gym.Wrapper):
    """Records the actions of the current episode as they reach the wrapped env; wrap it
    *inside* a filter or delay to see what the robot receives."""

    def __init__(self, env):
        super().__init__(env)
        self.actions = []

    def reset(self, **kwargs: Any) -> tuple:
        self.actions = []
        return self.env.reset(**kwargs)

    def step(self, action: Any) -> tuple:
        self.actions.append(np.array(action, dtype=np.float64))
        return self.env.step(action)

    def mean_action_change(self) -> float:
        """Mean |a_t - a_{t-1}| per action dimension and step (0 for fewer than two steps)."""
        if len(self.actions) < 2:
            return 0.0
        return float(np.abs(np.diff(np.array(self.actions), axis=0)).mean())
