"""Reward shaping for the underwater robot's training: the reward scaled to a few units.

The env's returns are hundreds (+100 per waypoint, -200 for a crash). PPO clips the *global*
gradient norm of actor and critic together, so a value loss of order 10^4 would swallow the
policy's share of every step, and DQN's Huber loss turns into a plain L1 loss for errors that
large. Every tuned underwater row therefore trains on the reward times :data:`REWARD_SCALE`
(:class:`ScaleReward`). Scaling does not change which policy is best, and evaluation uses the
raw env, so the returns the chapters report are in the source's units.
"""
from __future__ import annotations

import gymnasium as gym
from gymnasium.utils import RecordConstructorArgs

REWARD_SCALE = 0.01  # course choice: returns of hundreds -> a few units


class ScaleReward(gym.RewardWrapper, RecordConstructorArgs):
    """The env with every reward multiplied by ``scale`` (> 0; training only)."""

    def __init__(self, env: gym.Env, scale: float = REWARD_SCALE):
        if not scale > 0:
            raise ValueError(f"reward scale must be positive, got {scale!r}")
        RecordConstructorArgs.__init__(self, scale=scale)
        super().__init__(env)
        self.scale = float(scale)

    def reward(self, reward):
        return self.scale * reward
