"""Curricula driven by the number of steps played.

- ``ProgressCurriculum``: drives any ``set_curriculum_progress`` (the humanoid's walking
  reward, the Stewart platform's ``TrajectoryCurriculum``, the humanoid's ``AssistForce``)
  from the number of steps played.
"""
from __future__ import annotations

import gymnasium as gym
from gymnasium.utils import RecordConstructorArgs


class ProgressCurriculum(gym.Wrapper, RecordConstructorArgs):
    """At every reset, set the curriculum to ``min(1, steps played / steps)`` through the
    ``set_curriculum_progress`` of the wrapped env (or of a curriculum wrapper inside it).

    Each env copy counts its own steps: with ``num_envs`` copies, pass ``steps = total / num_envs``.
    A resumed training run sets the count back with :meth:`resume_at` (``experiments.train`` does).
    """

    def __init__(self, env, steps: int):
        RecordConstructorArgs.__init__(self, steps=steps)
        super().__init__(env)
        if not steps >= 1:
            raise ValueError(f"steps must be at least 1, got {steps}")
        try:
            self._setter = env.get_wrapper_attr("set_curriculum_progress")
        except AttributeError:
            raise ValueError(f"ProgressCurriculum needs an env with set_curriculum_progress, got {env}") from None
        self.steps, self.played = int(steps), 0

    @property
    def progress(self) -> float:
        return min(1.0, self.played / self.steps)

    def resume_at(self, played: int) -> None:
        """Continue the curriculum from ``played`` steps of this env copy (a resumed run)."""
        if played < 0:
            raise ValueError(f"played must be >= 0, got {played}")
        self.played = int(played)

    def reset(self, **kwargs):
        self._setter(self.progress)
        obs, info = self.env.reset(**kwargs)
        return obs, dict(info, curriculum_progress=self.progress)

    def step(self, action):
        self.played += 1
        return self.env.step(action)
