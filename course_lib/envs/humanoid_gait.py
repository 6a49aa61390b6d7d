"""Wrappers that help the humanoid learn to walk (chapter 09).

- ``GaitClock``: a walking rhythm for a legged robot: the phase of a clock in the observation,
  and a reward for lifting each foot in its half of the cycle.
- ``AssistForce``: a helping hand that pushes a MuJoCo robot forward while it is slower than
  its command, withdrawn as training goes on (a curriculum on the dynamics, not the reward).

MuJoCo is imported only when an ``AssistForce`` is built, so importing the wrappers stays light.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import RecordConstructorArgs

from course_lib.envs.wrappers._checks import mujoco_parts
from course_lib.envs.wrappers.curriculum import find_progress_follower


class GaitClock(gym.Wrapper, RecordConstructorArgs):
    """A clock that tells a biped when to step (periodic reward composition, Siekmann et al., 2021).

    The phase runs ``phi = (t / period_s) mod 1`` from 0 at reset; ``(sin 2 pi phi, cos 2 pi phi)``
    is appended to the observation. In the first half of the cycle the left foot should swing
    and the right foot stand, in the second half the other way round. The gait reward scores
    each foot: a swinging foot should carry no weight, ``exp(-F / (W force_sigma))`` (W the
    robot's weight), and a standing foot should not slide, ``exp(-|v_xy| / speed_sigma)``; their
    mean, times ``weight``, is added to the env's reward (``info["gait_reward"]``).

    Why: a robot that stands still keeps both feet loaded, so the swinging foot's term stays low;
    shifting the weight onto the standing foot is already rewarded, then lifting the other,
    then stepping. The path from standing to stepping is paid all along, which a forward
    velocity term alone does not do (chapter 09). Needs an env whose ``info`` has
    ``foot_forces`` (N) and ``foot_speeds`` (m/s), left first, and a ``weight`` (N) and ``dt``.

    ``reference`` (e.g. ``dict(lift=0.3, sweep=0.15)``): also play a stepping gait under the
    policy (the humanoid's ``stepping_offsets`` at the clock's phase, set as its
    ``reference_offset``), so the policy's action is a correction on top of a gait, not the
    whole gait (a "trajectory generator" as in Iscen et al., 2018). The humanoid's pose term
    then rewards staying near the gait's pose instead of the standing pose.
    """

    def __init__(
        self,
        env,
        period_s: float = 0.8,
        weight: float = 0.5,
        force_sigma: float = 0.2,
        speed_sigma: float = 0.3,
        reference: dict | None = None,
    ):
        RecordConstructorArgs.__init__(
            self,
            period_s=period_s,
            weight=weight,
            force_sigma=force_sigma,
            speed_sigma=speed_sigma,
            reference=reference,
        )
        super().__init__(env)
        base = env.unwrapped
        if reference is not None and not hasattr(base, "stepping_offsets"):
            raise ValueError(f"GaitClock(reference=...) needs an env with stepping_offsets, got {type(base).__name__}")
        self.reference = None if reference is None else dict(reference)
        if not (hasattr(base, "weight") and hasattr(base, "dt")):
            raise ValueError(f"GaitClock needs a legged env with .weight (N) and .dt (s), got {type(base).__name__}")
        if not (period_s > 0 and weight >= 0 and force_sigma > 0 and speed_sigma > 0):
            raise ValueError("GaitClock needs period_s > 0, weight >= 0, force_sigma > 0 and speed_sigma > 0")
        self.period_s, self.weight = float(period_s), float(weight)
        self.force_sigma, self.speed_sigma = float(force_sigma), float(speed_sigma)
        box = env.observation_space
        self.observation_space = spaces.Box(
            np.append(box.low, [-1.0, -1.0]).astype(box.dtype),
            np.append(box.high, [1.0, 1.0]).astype(box.dtype),
            dtype=box.dtype,
        )
        self.steps = 0

    @property
    def phase(self) -> float:
        return (self.steps * self.env.unwrapped.dt / self.period_s) % 1.0

    def _clock(self, obs):
        angle = 2.0 * np.pi * self.phase
        return np.append(obs, [np.sin(angle), np.cos(angle)]).astype(self.observation_space.dtype)

    def gait_reward(self, foot_forces: np.ndarray, foot_speeds: np.ndarray, phase: float) -> float:
        """Mean over the feet of the swing or stance score (left swings in the first half)."""
        swinging = (phase < 0.5, phase >= 0.5)
        weight = self.env.unwrapped.weight
        scores = [
            np.exp(-force / (weight * self.force_sigma)) if swing else np.exp(-speed / self.speed_sigma)
            for force, speed, swing in zip(foot_forces, foot_speeds, swinging, strict=True)
        ]
        return float(np.mean(scores))

    def _set_reference(self) -> None:
        if self.reference is not None:
            base = self.env.unwrapped
            base.reference_offset = base.stepping_offsets(self.phase, **self.reference)

    def reset(self, **kwargs: Any) -> tuple:
        self.steps = 0
        obs, info = self.env.reset(**kwargs)
        self._set_reference()
        return self._clock(obs), info

    def step(self, action: Any) -> tuple:
        phase = self.phase  # the half of the cycle this action is meant for
        self._set_reference()
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.steps += 1
        gait = 0.0 if terminated else self.gait_reward(info["foot_forces"], info["foot_speeds"], phase)
        return self._clock(obs), reward + self.weight * gait, terminated, truncated, dict(info, gait_reward=gait)


class AssistForce(gym.Wrapper, RecordConstructorArgs):
    """A "virtual assistant" (Yu, Turk and Liu, 2018): while the robot moves forward slower
    than ``env.unwrapped.command``, push ``body`` forward with ``gain * (command - v)``
    newtons, at most ``force``; the push is scaled by ``1 - progress / fade`` and gone once the
    curriculum progress reaches ``fade``.

    Why: a standing robot that must learn to walk from its own exploration noise rarely finds
    a step forward that does not end in a fall, so standing still wins (chapter 09). Pushed,
    it must step to stay up, and the velocity reward pays from the first episode; as the hand
    withdraws, the policy takes over the propulsion. Progress comes from
    ``set_curriculum_progress`` (``ProgressCurriculum``), which is passed on to the wrapped env.
    It owns the forward component of ``body``'s applied force: do not combine it with other
    pushes on the same body (the humanoid's own ``push_*`` settings or ``RandomPushes``).
    """

    def __init__(self, env, body: str = "torso", force: float = 50.0, gain: float = 200.0, fade: float = 0.7):
        RecordConstructorArgs.__init__(self, body=body, force=force, gain=gain, fade=fade)
        super().__init__(env)
        model, _ = mujoco_parts(env, "AssistForce")
        import mujoco

        self.body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
        if self.body < 0:
            raise ValueError(f"AssistForce: the model has no body named {body!r}")
        if not (force >= 0 and gain >= 0 and 0 < fade <= 1):
            raise ValueError(f"AssistForce needs force >= 0, gain >= 0 and 0 < fade <= 1, got {force}, {gain}, {fade}")
        if not hasattr(env.unwrapped, "command"):
            raise ValueError("AssistForce needs an env with a forward-velocity command (env.unwrapped.command)")
        self.force, self.gain, self.fade = float(force), float(gain), float(fade)
        self.scale = 1.0
        self._inner = find_progress_follower(env)  # e.g. the humanoid's walking reward: it follows too

    def set_curriculum_progress(self, progress: float) -> None:
        self.scale = max(0.0, 1.0 - progress / self.fade)
        if self._inner is not None:
            self._inner.set_curriculum_progress(progress)

    def step(self, action: Any) -> tuple:
        base = self.env.unwrapped
        _, data = mujoco_parts(self.env, "AssistForce")
        shortfall = max(0.0, base.command - float(data.qvel[0]))
        push = self.scale * min(self.force, self.gain * shortfall)
        data.xfrc_applied[self.body, 0] = push  # forward (world x); set again before every step
        obs, reward, terminated, truncated, info = self.env.step(action)
        data.xfrc_applied[self.body, 0] = 0.0
        return obs, reward, terminated, truncated, dict(info, assist_force=push)
