"""Wrappers that change how an agent meets a robot, one idea each.

- ``DiscretizeAction``: a continuous robot for a discrete agent (DQN), as a fixed menu of actions.
- ``ActionLowPass``: a first-order low-pass filter on the commands (smooth motors).
- ``ActionRatePenalty``: a reward penalty on the change of action per step.
- ``ActionDelay``: the command reaches the actuators 1..k steps late, as over a real bus.
- ``ObservationNoise``: Gaussian sensor noise.
- ``DomainRandomization``: for MuJoCo robots, masses, inertias and friction drawn per episode.
- ``RandomPushes``: for MuJoCo robots, random external forces on a body.

Each one draws its randomness from the wrapped env's seeded generator, so ``reset(seed=...)``
still makes a run reproducible.
"""
from __future__ import annotations

import itertools
from collections import deque

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import RecordConstructorArgs


def _check_box(env, who):
    if not isinstance(env.action_space, spaces.Box):
        raise ValueError(f"{who} needs a continuous (Box) action space, got {env.action_space}")


class DiscretizeAction(gym.ActionWrapper, RecordConstructorArgs):
    """Turn a Box action space into ``Discrete(n)``: action ``i`` is the i-th vector of a menu.

    - ``mode="grid"``: every combination of ``bins`` evenly spaced values per dimension
      (``bins ** dims`` actions; fine for a few dimensions).
    - ``mode="axes"``: the centre of the box, plus one dimension at a time pushed to each of
      its ``bins - 1`` other levels (``1 + dims * (bins - 1)`` actions; scales to a humanoid,
      but can only move one joint at a time, which is why DQN is a poor fit there).
    """

    def __init__(self, env, bins: int = 3, mode: str = "grid", max_actions: int = 4096):
        RecordConstructorArgs.__init__(self, bins=bins, mode=mode, max_actions=max_actions)
        super().__init__(env)
        _check_box(env, "DiscretizeAction")
        if bins < 2:
            raise ValueError(f"bins must be at least 2, got {bins}")
        low, high = env.action_space.low.astype(np.float64), env.action_space.high.astype(np.float64)
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
            raise ValueError("DiscretizeAction needs a bounded action space")
        levels = np.linspace(low, high, bins)  # (bins, dims)
        dims = low.shape[0]
        if mode == "grid":
            count = bins ** dims
            if count > max_actions:
                raise ValueError(f"a grid of {bins} bins over {dims} dimensions is {count} actions "
                                 f"(more than max_actions={max_actions}); use mode='axes' or fewer bins")
            menu = np.array(list(itertools.product(*[levels[:, d] for d in range(dims)])))
        elif mode == "axes":
            centre = (low + high) / 2
            menu = [centre]
            for d in range(dims):
                for level in levels[:, d]:
                    if not np.isclose(level, centre[d]):
                        a = centre.copy()
                        a[d] = level
                        menu.append(a)
            menu = np.array(menu)
        else:
            raise ValueError(f"mode must be 'grid' or 'axes', got {mode!r}")
        self.menu = menu.astype(env.action_space.dtype)
        self.action_space = spaces.Discrete(len(self.menu))

    def action(self, action):
        try:
            index = int(action)
        except (TypeError, ValueError):
            raise ValueError(f"discretised action must be an integer index, got {action!r}") from None
        if not 0 <= index < len(self.menu) or index != action:
            raise ValueError(f"discretised action must be an integer in 0..{len(self.menu) - 1}, got {action!r}")
        return self.menu[index]


class ActionLowPass(gym.ActionWrapper, RecordConstructorArgs):
    """a_sent = alpha * a_sent_prev + (1 - alpha) * a_policy: alpha 0 is no filter, near 1 is sluggish."""

    def __init__(self, env, alpha: float = 0.5):
        RecordConstructorArgs.__init__(self, alpha=alpha)
        super().__init__(env)
        _check_box(env, "ActionLowPass")
        if not 0.0 <= alpha < 1.0:
            raise ValueError(f"alpha must be in [0, 1), got {alpha}")
        self.alpha = alpha
        self._previous = None

    def reset(self, **kwargs):
        self._previous = None
        return self.env.reset(**kwargs)

    def action(self, action):
        action = np.asarray(action, dtype=np.float64)
        if self._previous is None:
            self._previous = action
        self._previous = self.alpha * self._previous + (1.0 - self.alpha) * action
        return self._previous.astype(self.env.action_space.dtype)


class ActionRatePenalty(gym.Wrapper, RecordConstructorArgs):
    """reward -= weight * |a_t - a_{t-1}|^2, and ``info["action_rate"]`` = |a_t - a_{t-1}|."""

    def __init__(self, env, weight: float = 0.1):
        RecordConstructorArgs.__init__(self, weight=weight)
        super().__init__(env)
        _check_box(env, "ActionRatePenalty")
        if weight < 0:
            raise ValueError(f"weight must be non-negative, got {weight}")
        self.weight = weight
        self._previous = None

    def reset(self, **kwargs):
        self._previous = None
        return self.env.reset(**kwargs)

    def step(self, action):
        action = np.asarray(action, dtype=np.float64)
        change = np.zeros_like(action) if self._previous is None else action - self._previous
        self._previous = action
        obs, reward, terminated, truncated, info = self.env.step(action.astype(self.env.action_space.dtype))
        rate = float(np.linalg.norm(change))
        info = dict(info, action_rate=rate)
        return obs, reward - self.weight * rate ** 2, terminated, truncated, info


class ActionDelay(gym.Wrapper, RecordConstructorArgs):
    """The robot receives each command ``delay`` steps late; with ``delay=(lo, hi)`` the delay
    is drawn per episode. Until the first command arrives, the robot gets ``hold_action``
    (default: the centre of the action space)."""

    def __init__(self, env, delay=1, hold_action=None):
        RecordConstructorArgs.__init__(self, delay=delay, hold_action=hold_action)
        super().__init__(env)
        lo, hi = (delay, delay) if np.isscalar(delay) else delay
        if not 0 <= lo <= hi:
            raise ValueError(f"delay must be a non-negative step count or a (min, max) pair, got {delay}")
        self.delay_range = (int(lo), int(hi))
        space = env.action_space
        if hold_action is None:
            hold_action = (space.low + space.high) / 2 if isinstance(space, spaces.Box) else 0
        self.hold_action = hold_action
        self.delay = int(lo)
        self._queue = deque()

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        lo, hi = self.delay_range
        self.delay = int(self.env.unwrapped.np_random.integers(lo, hi + 1))
        self._queue = deque([self.hold_action] * self.delay)
        return obs, dict(info, action_delay=self.delay)

    def step(self, action):
        self._queue.append(action)
        return self.env.step(self._queue.popleft())


class ObservationNoise(gym.ObservationWrapper, RecordConstructorArgs):
    """obs + N(0, std^2), per dimension (``std`` a number or an array)."""

    def __init__(self, env, std=0.01):
        RecordConstructorArgs.__init__(self, std=std)
        super().__init__(env)
        self.std = np.asarray(std, dtype=np.float64)
        if np.any(self.std < 0):
            raise ValueError(f"noise std must be non-negative, got {std}")

    def observation(self, observation):
        noise = self.env.unwrapped.np_random.normal(size=np.shape(observation)) * self.std
        return (observation + noise).astype(self.observation_space.dtype)


def _mujoco_parts(env, who):
    base = env.unwrapped
    model, data = getattr(base, "model", None), getattr(base, "data", None)
    if model is None or data is None or not hasattr(model, "body_mass"):
        raise ValueError(f"{who} needs a MuJoCo environment exposing .model and .data, got {type(base).__name__}")
    return model, data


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
        model, _ = _mujoco_parts(env, "DomainRandomization")
        self._nominal = (model.body_mass.copy(), model.body_inertia.copy(), model.geom_friction.copy())

    def reset(self, **kwargs):
        # Reset first (which seeds the generator), then draw this episode's physics. The
        # reset pose does not depend on masses or friction; the dynamics from here on do.
        obs, info = self.env.reset(**kwargs)
        model, _ = _mujoco_parts(self.env, "DomainRandomization")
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
        model, _ = _mujoco_parts(env, "RandomPushes")
        if isinstance(body, str):
            import mujoco

            body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
            if body_id < 0:
                raise ValueError(f"RandomPushes: the model has no body named {body!r}")
            body = body_id
        if not 0 < body < model.nbody:
            raise ValueError(f"RandomPushes: body index must be in 1..{model.nbody - 1}, got {body}")
        if interval < 1 or duration < 1 or force < 0:
            raise ValueError("RandomPushes needs interval >= 1, duration >= 1 and force >= 0")
        self.body, self.force, self.interval, self.duration = body, force, interval, duration
        self._left = 0
        self.pushes = 0

    def reset(self, **kwargs):
        _, data = _mujoco_parts(self.env, "RandomPushes")
        data.xfrc_applied[self.body] = 0.0
        self._left, self.pushes = 0, 0
        return self.env.reset(**kwargs)

    def step(self, action):
        _, data = _mujoco_parts(self.env, "RandomPushes")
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
