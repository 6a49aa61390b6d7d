"""PD stand: the classical baseline for the humanoid's standing task.

It holds the standing pose (the keyframe ``stand``, the source's "URDF default") by
commanding it as the joint targets at every step. The PD loops that pull each joint
toward its target run inside the robot's actuators at the physics rate (200 Hz), just
as a real robot's servo drives do, so the controller itself has nothing to compute:
its action is the constant that maps to the standing pose, all zeros in this action
mapping.

What it cannot do is *balance*: it has no feedback from the torso's orientation, so it
stands only as long as the stiff joints keep the centre of mass over the feet. A push
that moves the centre of mass past the edge of the feet topples it; a learned policy
can step or lean to recover. ``benchmarks/humanoid_baselines.py`` measures how long it
lasts with and without pushes.

Usage::

    env = gym.make("course_lib/HumanoidStand-v0")
    controller = PDStandController(env)
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(controller.act(obs))
"""

from __future__ import annotations

import numpy as np


class PDStandController:
    """Command the standing pose at every step; ``act(obs)`` like a learned policy."""

    def __init__(self, env, pose=None):
        """``env``: a humanoid env (wrapped or not). ``pose``: joint targets in rad
        (default: the env's standing pose)."""
        base = env.unwrapped
        if not hasattr(base, "targets_to_action"):
            raise ValueError(f"PDStandController needs a course_lib humanoid env, got {type(base).__name__}")
        targets = base.standing_pose if pose is None else pose
        self.action = base.targets_to_action(targets)  # validates the shape
        self.obs_dim = base.observation_space.shape[0]

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        """The action for observation ``obs`` (the same at every step)."""
        obs = np.asarray(obs)
        if obs.shape[-1:] != (self.obs_dim,):
            raise ValueError(f"observation must end in dimension {self.obs_dim}, got shape {obs.shape}")
        if obs.ndim == 2:  # a batch of observations, as from a vector env
            return np.tile(self.action, (obs.shape[0], 1))
        return self.action.copy()

    __call__ = act
