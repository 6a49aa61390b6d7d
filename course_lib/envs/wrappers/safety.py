"""A safety layer between a policy and a robot ([sources: parallel robots], section 8: "safety layers ...
override the RL policy"): clips the command and hands control to a safe fallback near the
workspace limits. The Stewart platform's monitor and fallback are in :mod:`course_lib.envs.stewart_training`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import RecordConstructorArgs

from course_lib.envs.wrappers._checks import check_box


class SafetyLayer(gym.Wrapper, RecordConstructorArgs):
    """Guards between the policy and the robot ([sources: parallel robots], section 8: "workspace limits and
    force constraints that override the RL policy when necessary").

    1. **Force limit**: each command is clipped to ``[-max_action, max_action]``.
    2. **Workspace guard**: when ``monitor(env.unwrapped)`` says the robot is near a limit,
       the ``fallback`` controller (anything with ``act(obs)``) drives instead of the
       policy, until the monitor says it is clear again.

    ``info["safety_override"]`` says whether the fallback drove this step and
    ``info["safety_clipped"]`` whether the force limit cut the command; ``overrides`` and
    ``clips`` count them over the episode.
    """

    def __init__(self, env, max_action: float = 1.0, monitor=None, fallback=None):
        RecordConstructorArgs.__init__(self, max_action=max_action)
        super().__init__(env)
        check_box(env, "SafetyLayer")
        if not max_action > 0:
            raise ValueError(f"max_action must be positive, got {max_action}")
        if (monitor is None) != (fallback is None):
            raise ValueError("SafetyLayer needs both a monitor and a fallback controller, or neither")
        self.max_action, self.monitor, self.fallback = float(max_action), monitor, fallback
        self._obs = None
        self.overrides = self.clips = 0

    def reset(self, **kwargs: Any) -> tuple:
        obs, info = self.env.reset(**kwargs)
        self._obs, self.overrides, self.clips = obs, 0, 0
        if hasattr(self.fallback, "reset"):
            self.fallback.reset()
        return obs, info

    def step(self, action: Any) -> tuple:
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self.action_space.shape or not np.all(np.isfinite(action)):
            raise ValueError(f"SafetyLayer: action must be finite with shape {self.action_space.shape}, got {action}")
        override = self.monitor is not None and bool(self.monitor(self.env.unwrapped))
        if override:
            action = np.asarray(self.fallback.act(self._obs), dtype=np.float64)
            self.overrides += 1
        elif hasattr(self.fallback, "act"):
            self.fallback.act(self._obs)  # keep a stateful fallback (e.g. a D term) up to date
        limited = np.clip(action, -self.max_action, self.max_action)
        clipped = bool(np.any(limited != action))
        self.clips += clipped
        obs, reward, terminated, truncated, info = self.env.step(limited.astype(self.env.action_space.dtype))
        self._obs = obs
        return obs, reward, terminated, truncated, dict(info, safety_override=override, safety_clipped=clipped)
