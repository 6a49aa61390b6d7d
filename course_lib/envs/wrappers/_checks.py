"""Checks the wrappers share: what kind of env a wrapper needs, said in the wrapper's name."""

from __future__ import annotations

import gymnasium as gym
from gymnasium import spaces


def check_box(env: gym.Env, who: str) -> None:
    """Raise unless ``env`` has a continuous (Box) action space."""
    if not isinstance(env.action_space, spaces.Box):
        raise ValueError(f"{who} needs a continuous (Box) action space, got {env.action_space}")


def mujoco_parts(env: gym.Env, who: str) -> tuple:
    """``(model, data)`` of a MuJoCo robot under any wrappers, or a ValueError naming ``who``."""
    base = env.unwrapped
    model, data = getattr(base, "model", None), getattr(base, "data", None)
    if model is None or data is None or not hasattr(model, "body_mass"):
        raise ValueError(f"{who} needs a MuJoCo environment exposing .model and .data, got {type(base).__name__}")
    return model, data
