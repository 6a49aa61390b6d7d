"""The floor every controller must beat: uniform random actions, with ``act(obs)`` like the rest."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np


class RandomPolicy:
    """Samples the action space, seeded, ignoring the observation.

    ``RandomPolicy(env, seed)`` or ``RandomPolicy(env.action_space, seed)``; the call shape
    ``factory(env, seed)`` is the one the benchmarks use to build a policy per episode.
    """

    def __init__(self, env_or_space, seed: int | None = None):
        space = env_or_space if isinstance(env_or_space, gym.spaces.Space) else env_or_space.action_space
        self.space = space
        self.space.seed(seed)

    def act(self, obs: np.ndarray, deterministic: bool = False) -> Any:
        return self.space.sample()
