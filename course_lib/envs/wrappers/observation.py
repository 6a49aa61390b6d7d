"""Wrappers on what the agent sees: sensor noise, the previous action, a running normalisation.

- ``ObservationNoise``: Gaussian sensor noise.
- ``PreviousAction``: the last action appended to the observation, a one-step memory.
- ``ObservationNormalization``: running mean/std of the observation, frozen for deployment.
- ``RunningMeanStd``: the running statistics themselves, which the agents also use to normalise
  inside themselves (``course_lib.agents.normalizers``); they live here, at the bottom of the
  package, so that the envs never import the agents.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import RecordConstructorArgs

from course_lib.envs.wrappers._checks import check_box


class ObservationNoise(gym.ObservationWrapper, RecordConstructorArgs):
    """obs + N(0, std^2), per dimension (``std`` a number or an array)."""

    def __init__(self, env, std=0.01):
        RecordConstructorArgs.__init__(self, std=std)
        super().__init__(env)
        self.std = np.asarray(std, dtype=np.float64)
        if np.any(self.std < 0):
            raise ValueError(f"noise std must be non-negative, got {std}")

    def observation(self, observation: np.ndarray) -> np.ndarray:
        noise = self.env.unwrapped.np_random.normal(size=np.shape(observation)) * self.std
        return (observation + noise).astype(self.observation_space.dtype)


class PreviousAction(gym.Wrapper, RecordConstructorArgs):
    """The observation with the previous action (clipped to the action bounds) appended; zeros
    after a reset.

    A one-step memory for a reactive policy. Why it helps on the mobile robot: facing an
    obstacle with the goal behind it, "turn away" and "turn back to the goal" balance, and a
    deterministic policy that sees only the present stops there. Knowing which way it was
    turning lets it keep going, like the hysteresis of a wall-following rule.
    """

    def __init__(self, env):
        RecordConstructorArgs.__init__(self)
        super().__init__(env)
        check_box(env, "PreviousAction")
        obs_space, act_space = env.observation_space, env.action_space
        if not isinstance(obs_space, spaces.Box) or len(obs_space.shape) != 1:
            raise ValueError(f"PreviousAction needs a flat Box observation, got {obs_space}")
        self.observation_space = spaces.Box(
            np.concatenate([obs_space.low, act_space.low]).astype(np.float32),
            np.concatenate([obs_space.high, act_space.high]).astype(np.float32),
            dtype=np.float32,
        )
        self._last = np.zeros(act_space.shape, np.float32)

    def reset(self, **kwargs: Any) -> tuple:
        obs, info = self.env.reset(**kwargs)
        self._last = np.zeros_like(self._last)
        return self._join(obs), info

    def step(self, action: Any) -> tuple:
        obs, reward, terminated, truncated, info = self.env.step(action)
        space = self.env.action_space
        self._last = np.clip(np.asarray(action, np.float32).reshape(space.shape), space.low, space.high)
        return self._join(obs), reward, terminated, truncated, info

    def _join(self, obs):
        return np.concatenate([np.asarray(obs, np.float32), self._last])


class RunningMeanStd:
    def __init__(self, shape: tuple[int, ...], clip: float = 10.0, eps: float = 1e-8):
        self.mean = np.zeros(shape, np.float64)
        self.var = np.ones(shape, np.float64)
        self.count = 1e-4  # a tiny prior count, so the first update is not a division by zero
        self.clip, self.eps = clip, eps

    def update(self, batch: np.ndarray) -> None:
        """Fold a batch of observations, shape (n, *shape), into the statistics."""
        b_mean, b_var, b_count = batch.mean(0), batch.var(0), batch.shape[0]
        delta, total = b_mean - self.mean, self.count + b_count
        self.mean = self.mean + delta * b_count / total
        m2 = self.var * self.count + b_var * b_count + delta**2 * self.count * b_count / total
        self.var, self.count = m2 / total, total

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        z = (obs - self.mean) / np.sqrt(self.var + self.eps)
        return np.clip(z, -self.clip, self.clip).astype(np.float32)

    def state_dict(self) -> dict:
        return {
            "mean": self.mean.tolist(),
            "var": self.var.tolist(),
            "count": float(self.count),
            "clip": self.clip,
            "eps": self.eps,
        }

    def load_state_dict(self, state: dict) -> None:
        self.mean = np.asarray(state["mean"], np.float64).reshape(self.mean.shape)
        self.var = np.asarray(state["var"], np.float64).reshape(self.var.shape)
        self.count, self.clip, self.eps = state["count"], state["clip"], state["eps"]


class ObservationNormalization(gym.ObservationWrapper, RecordConstructorArgs):
    """(obs - mean) / std, clipped, with a running mean and variance ([sources: parallel robots], 7.2).

    While ``update`` is true every observation refines the statistics; ``freeze()`` stops
    that, which is what a deployed policy needs: a real robot's controller must not drift
    with what it happens to see. (The course's agents normalise inside themselves, see
    ``course_lib.agents.normalizers``; this wrapper is for any other learner or a controller.)
    """

    def __init__(self, env, clip: float = 10.0, update: bool = True):
        RecordConstructorArgs.__init__(self, clip=clip, update=update)
        super().__init__(env)
        if not isinstance(env.observation_space, spaces.Box):
            raise ValueError(f"ObservationNormalization needs a Box observation space, got {env.observation_space}")
        if not clip > 0:
            raise ValueError(f"clip must be positive, got {clip}")
        self.rms = RunningMeanStd(env.observation_space.shape, clip=clip)
        self.update = update
        self.observation_space = spaces.Box(-clip, clip, env.observation_space.shape, np.float32)

    def freeze(self) -> None:
        self.update = False

    def observation(self, observation: np.ndarray) -> np.ndarray:
        obs = np.asarray(observation, dtype=np.float64)
        if self.update:
            self.rms.update(obs[None])
        return self.rms.normalize(obs)
