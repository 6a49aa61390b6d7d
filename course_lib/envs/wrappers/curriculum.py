"""Curricula driven by the number of steps played, and the two roles a curriculum piece can play.

- ``ProgressFollower``: anything whose difficulty follows a training progress in [0, 1] through
  ``set_curriculum_progress`` (the humanoid's walking reward, the Stewart platform's
  ``TrajectoryCurriculum``, the humanoid's ``AssistForce``).
- ``Curriculum``: a wrapper that counts the steps itself and sets that progress; it has a
  ``progress`` and ``resume_at(played)``, so a resumed training run can put it back where it was.
- ``ProgressCurriculum``: the course's ``Curriculum``, ``min(1, steps played / steps)``.
- ``find_curricula(env)`` and ``find_progress_follower(env)``: walk the wrapper chain and pick
  the pieces by these types, instead of asking for attributes by name.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
from gymnasium.utils import RecordConstructorArgs


@runtime_checkable
class ProgressFollower(Protocol):
    """An env or wrapper whose difficulty follows the training progress, a number in [0, 1]."""

    def set_curriculum_progress(self, progress: float) -> None: ...


@runtime_checkable
class Curriculum(Protocol):
    """A curriculum that counts training steps itself (one env copy's steps)."""

    @property
    def progress(self) -> float: ...

    def resume_at(self, played: int) -> None:
        """Continue from ``played`` steps of this env copy, as a resumed training run must."""


def env_chain(env: gym.Env) -> list:
    """``env``, the env it wraps, and so on down to the base env (outermost first)."""
    chain = [env]
    while isinstance(chain[-1], gym.Wrapper):
        chain.append(chain[-1].env)
    return chain


def find_curricula(env: gym.Env) -> list[Curriculum]:
    """Every step-counted ``Curriculum`` in ``env``'s wrapper chain, outermost first."""
    return [layer for layer in env_chain(env) if isinstance(layer, Curriculum)]


def find_progress_follower(env: gym.Env) -> ProgressFollower | None:
    """The outermost ``ProgressFollower`` in ``env``'s chain (it passes the progress on inward
    if it wants to, as ``AssistForce`` does), or None."""
    return next((layer for layer in env_chain(env) if isinstance(layer, ProgressFollower)), None)


class ProgressCurriculum(gym.Wrapper, RecordConstructorArgs):
    """At every reset, set the curriculum to ``min(1, steps played / steps)`` through the
    ``set_curriculum_progress`` of the outermost ``ProgressFollower`` inside it. A ``Curriculum``.

    Each env copy counts its own steps: with ``num_envs`` copies, pass ``steps = total / num_envs``.
    A resumed training run sets the count back with :meth:`resume_at` (``experiments.train`` does).
    """

    def __init__(self, env, steps: int):
        RecordConstructorArgs.__init__(self, steps=steps)
        super().__init__(env)
        if not steps >= 1:
            raise ValueError(f"steps must be at least 1, got {steps}")
        follower = find_progress_follower(env)
        if follower is None:
            raise ValueError(
                "ProgressCurriculum needs a ProgressFollower inside it (an env or wrapper with "
                f"set_curriculum_progress), got {env}"
            )
        self._follower = follower
        self.steps, self.played = int(steps), 0

    @property
    def progress(self) -> float:
        return min(1.0, self.played / self.steps)

    def resume_at(self, played: int) -> None:
        """Continue the curriculum from ``played`` steps of this env copy (a resumed run)."""
        if played < 0:
            raise ValueError(f"played must be >= 0, got {played}")
        self.played = int(played)

    def reset(self, **kwargs: Any) -> tuple:
        self._follower.set_curriculum_progress(self.progress)
        obs, info = self.env.reset(**kwargs)
        return obs, dict(info, curriculum_progress=self.progress)

    def step(self, action: Any) -> tuple:
        self.played += 1
        return self.env.step(action)
