"""Wrappers that make the simulated robot less like its model, for training and for testing robustness.

- ``DomainRandomization``: for MuJoCo robots, masses, inertias and friction drawn per episode.
- ``RandomPushes``: for MuJoCo robots, random external forces on a body.
- ``FixedPerturbation``: for MuJoCo robots, one fixed change of the physics (a heavier body,
  less friction or damping): the "real robot" that a simulated policy meets.
- ``RandomizationConfig`` and ``domain_randomized``: the source's full randomisation recipe (7.5)
  as one stack of these, the action delay and the sensor noise.

Each one draws its randomness from the wrapped env's seeded generator, so ``reset(seed=...)``
still makes a run reproducible.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import RecordConstructorArgs

from course_lib.envs.wrappers._checks import mujoco_parts
from course_lib.envs.wrappers.actions import ActionDelay
from course_lib.envs.wrappers.observation import ObservationNoise


class DomainRandomization(gym.Wrapper, RecordConstructorArgs):
    """On every reset, scale each body's mass and inertia by U(1 - mass_range, 1 + mass_range)
    and each geom's sliding friction by U(friction_low, friction_high), around the nominal model.

    The drawn scales are in ``info["randomization"]`` at reset, so an evaluation can report them.
    """

    def __init__(self, env, mass_range: float = 0.2, friction_range=(0.7, 1.3)):
        RecordConstructorArgs.__init__(self, mass_range=mass_range, friction_range=friction_range)
        super().__init__(env)
        if not 0 <= mass_range < 1:
            raise ValueError(f"mass_range must be in [0, 1), got {mass_range}")
        if not 0 < friction_range[0] <= friction_range[1]:
            raise ValueError(f"friction_range must be 0 < low <= high, got {friction_range}")
        self.mass_range, self.friction_range = mass_range, tuple(friction_range)
        model, _ = mujoco_parts(env, "DomainRandomization")
        self._nominal = (model.body_mass.copy(), model.body_inertia.copy(), model.geom_friction.copy())

    def reset(self, **kwargs: Any) -> tuple:
        # Reset first (which seeds the generator), then draw this episode's physics. The
        # reset pose does not depend on masses or friction; the dynamics from here on do.
        obs, info = self.env.reset(**kwargs)
        model, _ = mujoco_parts(self.env, "DomainRandomization")
        rng = self.env.unwrapped.np_random
        mass, inertia, friction = self._nominal
        scale = rng.uniform(1 - self.mass_range, 1 + self.mass_range, size=mass.shape)
        f_scale = rng.uniform(*self.friction_range)
        model.body_mass[:] = mass * scale
        model.body_inertia[:] = inertia * scale[:, None]
        model.geom_friction[:, 0] = friction[:, 0] * f_scale
        return obs, dict(info, randomization={"mass_scale": scale, "friction_scale": f_scale})


class RandomPushes(gym.Wrapper, RecordConstructorArgs):
    """Every ``interval`` steps (on average), push ``body`` with a horizontal force of
    ``force`` newtons in a random direction for ``duration`` steps."""

    def __init__(self, env, body: str | int = 1, force: float = 50.0, interval: int = 100, duration: int = 5):
        RecordConstructorArgs.__init__(self, body=body, force=force, interval=interval, duration=duration)
        super().__init__(env)
        model, _ = mujoco_parts(env, "RandomPushes")
        if isinstance(body, str):
            import mujoco

            body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
            if body_id < 0:
                raise ValueError(f"RandomPushes: the model has no body named {body!r}")
        else:
            body_id = body
        if not 0 < body_id < model.nbody:
            raise ValueError(f"RandomPushes: body index must be in 1..{model.nbody - 1}, got {body_id}")
        if interval < 1 or duration < 1 or force < 0:
            raise ValueError("RandomPushes needs interval >= 1, duration >= 1 and force >= 0")
        self.body, self.force, self.interval, self.duration = body_id, force, interval, duration
        self._left = 0
        self.pushes = 0

    def reset(self, **kwargs: Any) -> tuple:
        _, data = mujoco_parts(self.env, "RandomPushes")
        data.xfrc_applied[self.body] = 0.0
        self._left, self.pushes = 0, 0
        return self.env.reset(**kwargs)

    def step(self, action: Any) -> tuple:
        _, data = mujoco_parts(self.env, "RandomPushes")
        rng = self.env.unwrapped.np_random
        if self._left == 0 and rng.random() < 1.0 / self.interval:
            angle = rng.uniform(0, 2 * np.pi)
            data.xfrc_applied[self.body, :3] = self.force * np.array([np.cos(angle), np.sin(angle), 0.0])
            self._left, self.pushes = self.duration, self.pushes + 1
        result = self.env.step(action)
        if self._left > 0:
            self._left -= 1
            if self._left == 0:
                data.xfrc_applied[self.body] = 0.0
        obs, reward, terminated, truncated, info = result
        return obs, reward, terminated, truncated, dict(info, pushing=self._left > 0, pushes=self.pushes)


class FixedPerturbation(gym.Wrapper, RecordConstructorArgs):
    """A fixed change of a MuJoCo robot's physics, for evaluating a policy off its training
    model: ``mass_scale`` maps body names to factors on mass and inertia (a heavier torso or
    payload), ``friction_scale`` multiplies every geom's sliding friction and
    ``damping_scale`` every joint's damping (the Stewart platform's leg friction)."""

    def __init__(self, env, mass_scale: dict | None = None, friction_scale: float = 1.0, damping_scale: float = 1.0):
        RecordConstructorArgs.__init__(
            self, mass_scale=mass_scale, friction_scale=friction_scale, damping_scale=damping_scale
        )
        super().__init__(env)
        model, _ = mujoco_parts(env, "FixedPerturbation")
        if not (friction_scale > 0 and damping_scale >= 0):
            raise ValueError(
                f"friction_scale must be > 0 and damping_scale >= 0, got {friction_scale}, {damping_scale}"
            )
        for name, factor in (mass_scale or {}).items():
            body = model.body(name).id if name in [model.body(i).name for i in range(model.nbody)] else -1
            if body < 0:
                raise ValueError(f"FixedPerturbation: the model has no body named {name!r}")
            if not factor > 0:
                raise ValueError(f"mass scale of {name!r} must be positive, got {factor}")
            model.body_mass[body] *= factor
            model.body_inertia[body] *= factor
        model.geom_friction[:, 0] *= friction_scale
        model.dof_damping[:] *= damping_scale
        self.perturbation = {
            "mass_scale": dict(mass_scale or {}),
            "friction_scale": friction_scale,
            "damping_scale": damping_scale,
        }


# ----------------------------------------------------------------------------- the source's recipe
@dataclass
class RandomizationConfig:
    """Domain randomisation as the Stewart source lists it (001, section 7.5).

    The source names the quantities and gives two numbers (mass and inertia +-20%, delay
    1-3 steps); the rest are the course's choices, in the units of the robot's observation
    and in newtons.
    """

    mass_range: float = 0.2  # source 7.5: "Mass & inertia: +-20% variation"
    friction_range: tuple[float, float] = (0.7, 1.3)  # source: "random friction coefficients" (no values given)
    obs_noise_std: float = 0.01  # source: "Gaussian noise on position/velocity readings" (no value given)
    delay_steps: tuple[int, int] = (1, 3)  # source 7.5: "Random 1-3 step delay in action execution"
    push_force: float = 0.0  # N; source: "Random perturbations during trajectory" (0: no pushes)
    push_interval: int = 100  # mean steps between pushes
    push_duration: int = 5  # steps each push lasts

    def validate(self) -> None:
        if not 0 <= self.mass_range < 1:
            raise ValueError(f"mass_range must be in [0, 1), got {self.mass_range}")
        lo, hi = self.delay_steps
        if not 0 <= lo <= hi:
            raise ValueError(f"delay_steps must be (min, max) with 0 <= min <= max, got {self.delay_steps}")
        if self.obs_noise_std < 0 or self.push_force < 0:
            raise ValueError("obs_noise_std and push_force must be non-negative")


def domain_randomized(env: gym.Env, config: RandomizationConfig | None = None, push_body: str | int = 1) -> gym.Env:
    """``env`` wrapped in the full recipe: physics drawn per episode, pushes on ``push_body``,
    a random 1-3 step delay, then sensor noise (outermost: the agent sees noisy readings)."""
    c = config or RandomizationConfig()
    c.validate()
    env = DomainRandomization(env, mass_range=c.mass_range, friction_range=c.friction_range)
    if c.push_force > 0:
        env = RandomPushes(env, body=push_body, force=c.push_force, interval=c.push_interval, duration=c.push_duration)
    if c.delay_steps[1] > 0:
        env = ActionDelay(env, delay=tuple(c.delay_steps))
    if c.obs_noise_std > 0:
        env = ObservationNoise(env, std=c.obs_noise_std)
    return env
