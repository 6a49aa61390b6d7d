"""Reward wrappers that any robot can use.

- ``ScaleReward``: every reward multiplied by a constant (training only: a value function of
  returns in the hundreds learns slowly; the evaluation reads the env's own reward).
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
from gymnasium.utils import RecordConstructorArgs


class ScaleReward(gym.RewardWrapper, RecordConstructorArgs):
    """The env with every reward multiplied by ``scale`` (> 0). A named class rather than
    ``TransformReward(env, lambda r: scale * r)``, so that a checkpoint can record it."""

    def __init__(self, env, scale: float):
        if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0):
            raise ValueError(f"reward scale must be a positive number, got {scale!r}")
        RecordConstructorArgs.__init__(self, scale=scale)
        super().__init__(env)
        self.scale = float(scale)

    def reward(self, reward: Any) -> float:
        return self.scale * reward
