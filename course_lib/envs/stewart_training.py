"""The Stewart platform's training and deployment wrappers.

- ``TrajectoryCurriculum``: the platform's three phases ([sources: parallel robots], 7.4): hold a point, a slow
  trajectory, full speed with noise (``CurriculumStage``, ``STEWART_STAGES``).
- ``stewart_near_limits``: a monitor that says when the platform is close to its workspace limits.
- ``stewart_safety_layer``: the platform behind a :class:`~course_lib.envs.wrappers.SafetyLayer`
  with that monitor and a classical fallback controller.

They only read the env through ``env.unwrapped`` (targets, config, pose, leg lengths), so this
module does not import MuJoCo: importing the wrappers stays light.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import RecordConstructorArgs

from course_lib.envs.wrappers.safety import SafetyLayer


@dataclass(frozen=True)
class CurriculumStage:
    """One phase of a trajectory curriculum.

    ``speed``: the target's mean speed in m/s; 0 holds the start point, ``None`` plays the
    trajectory at its own speed. ``obs_noise_std``: sensor noise in observation units.
    """

    name: str
    speed: float | None
    obs_noise_std: float = 0.0


# The source's three phases (001, section 7.4): "Point stabilization", "Slow trajectory ...
# at low speed (0.01 m/s)", "Full speed + noise ... disturbances and observation noise".
STEWART_STAGES = (
    CurriculumStage("hold", 0.0),
    CurriculumStage("slow", 0.01),  # source 7.4: 0.01 m/s
    CurriculumStage("full", None, obs_noise_std=0.05),
)  # noise: course's choice (0.5 mm of error)


class TrajectoryCurriculum(gym.Wrapper, RecordConstructorArgs):
    """Stage the Stewart platform's target trajectory from easy to hard.

    After the env draws an episode's trajectory, this wrapper re-times it: stage "hold"
    freezes the target at its start, "slow" stretches time so that the target moves at
    ``speed`` m/s on average (never faster than the original), "full" keeps it and adds
    sensor noise. With ``promote_below`` (m), the stage advances by itself once the RMS
    position error of the last ``window`` episodes averages below it; ``set_stage`` and
    ``set_curriculum_progress`` set it by hand. ``info["curriculum_stage"]`` names the stage.
    """

    def __init__(
        self, env, stages=STEWART_STAGES, stage: int = 0, promote_below: float | None = 0.005, window: int = 10
    ):
        RecordConstructorArgs.__init__(self, stages=stages, stage=stage, promote_below=promote_below, window=window)
        super().__init__(env)
        base = env.unwrapped
        if not hasattr(base, "targets") or not hasattr(base, "config") or not hasattr(base.config, "dt"):
            raise ValueError(
                f"TrajectoryCurriculum needs a target-tracking env like Stewart-v0, got {type(base).__name__}"
            )
        if len(stages) == 0:
            raise ValueError("TrajectoryCurriculum needs at least one stage")
        if window < 1:
            raise ValueError(f"window must be at least 1, got {window}")
        self.stages = tuple(stages)
        self.promote_below, self.window = promote_below, window
        self.set_stage(stage)

    def set_stage(self, stage: int) -> None:
        if not 0 <= stage < len(self.stages):
            raise ValueError(f"stage must be in 0..{len(self.stages) - 1}, got {stage}")
        self.stage = int(stage)
        self._errors: deque[float] = deque(maxlen=self.window)

    def set_curriculum_progress(self, progress: float) -> None:
        """Progress in [0, 1] -> stage: the stages share the range equally."""
        if not 0.0 <= progress <= 1.0:
            raise ValueError(f"curriculum progress must be in [0, 1], got {progress}")
        self.set_stage(min(int(progress * len(self.stages)), len(self.stages) - 1))

    def _retime(self) -> None:
        base, stage = self.env.unwrapped, self.stages[self.stage]
        targets = base.targets
        if stage.speed is None:
            return
        if stage.speed == 0.0:
            targets[:] = targets[0]
            return
        steps = np.linalg.norm(np.diff(targets[:, :3], axis=0), axis=1)
        own_speed = steps.mean() / base.config.dt
        if own_speed <= stage.speed:
            return
        # Sample the same path at a slower clock: step t of the episode shows time t * factor.
        t = np.arange(len(targets)) * (stage.speed / own_speed)
        index = np.arange(len(targets))
        targets[:] = np.stack([np.interp(t, index, targets[:, k]) for k in range(targets.shape[1])], axis=1)

    def _noisy(self, obs):
        std = self.stages[self.stage].obs_noise_std
        if std == 0.0:
            return obs
        noise = self.env.unwrapped.np_random.normal(size=np.shape(obs)) * std
        return (obs + noise).astype(self.observation_space.dtype)

    def reset(self, **kwargs: Any) -> tuple:
        obs, info = self.env.reset(**kwargs)
        self._sq_error, self._steps = 0.0, 0
        self._retime()  # step 0's target is unchanged, so the first observation stays valid
        return self._noisy(obs), dict(info, curriculum_stage=self.stages[self.stage].name)

    def step(self, action: Any) -> tuple:
        obs, reward, terminated, truncated, info = self.env.step(action)
        info = dict(info, curriculum_stage=self.stages[self.stage].name)
        self._sq_error += info["position_error"] ** 2
        self._steps += 1
        if terminated or truncated:
            # A fall counts as a failure whatever its error so far.
            self._errors.append(np.inf if terminated else float(np.sqrt(self._sq_error / self._steps)))
            if (
                self.promote_below is not None
                and len(self._errors) == self.window
                and np.mean(self._errors) < self.promote_below
                and self.stage < len(self.stages) - 1
            ):
                self.set_stage(self.stage + 1)
        return self._noisy(obs), reward, terminated, truncated, info


def stewart_near_limits(margin: float = 0.8, lookahead_s: float = 0.05) -> Any:
    """A monitor for the Stewart platform: true when the platform, extrapolated
    ``lookahead_s`` ahead at its current velocity, is beyond ``margin`` of the workspace
    radius or the tilt limit, or a leg is beyond ``margin`` of its stroke. (Tilting is
    fast: without the look-ahead the guard wakes too late to catch a tipping platform.)"""
    if not 0 < margin <= 1:
        raise ValueError(f"margin must be in (0, 1], got {margin}")
    if not lookahead_s >= 0:
        raise ValueError(f"lookahead_s must be >= 0, got {lookahead_s}")

    def near(base) -> bool:
        cfg = base.config
        position, rpy = base.platform_pose()
        # Body-frame angular velocity ~ rpy rates for the small angles the workspace allows.
        position = position + lookahead_s * base.data.qvel[0:3]
        rpy = rpy + lookahead_s * base.data.qvel[3:6]
        stroke = base.leg_lengths() - base.home_lengths  # each leg's travel from home
        stroke_limit = cfg.leg_stroke / 2 - cfg.stroke_margin  # where the env ends the episode
        return bool(
            np.linalg.norm(position) > margin * cfg.workspace_radius
            or np.abs(rpy).max() > margin * cfg.max_angle
            or np.abs(stroke).max() > margin * stroke_limit
        )

    return near


def stewart_safety_layer(
    env: gym.Env, fallback: Any, max_force: float = 0.8, margin: float = 0.8, lookahead_s: float = 0.05
) -> SafetyLayer:
    """The Stewart platform behind a safety layer: leg forces capped at ``max_force * F_max``;
    near the workspace limits the ``fallback`` controller takes over and tracks the same target
    until the platform is clear.

    ``fallback`` builds that controller from the env: the course uses the IK+PD loop (a
    well-understood classical controller), ``stewart_safety_layer(env, IKPDController)`` with
    ``from course_lib.controllers.ik_pd import IKPDController``. It is passed in, not imported
    here, because the envs sit below the controllers and never import them.
    """
    if not callable(fallback):
        raise TypeError(
            "stewart_safety_layer(env, fallback): fallback must build a controller from the env, "
            f"e.g. course_lib.controllers.ik_pd.IKPDController; got {fallback!r}"
        )
    return SafetyLayer(
        env, max_action=max_force, monitor=stewart_near_limits(margin, lookahead_s), fallback=fallback(env)
    )
