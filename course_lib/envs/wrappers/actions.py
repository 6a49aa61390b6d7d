"""Wrappers on the commands: a discrete menu for a continuous robot, smoothing, a rate penalty, a delay.

- ``DiscretizeAction``: a continuous robot for a discrete agent (DQN), as a fixed menu of actions
  (or as one choice of level per dimension, for DQN's branching head).
- ``IncrementalAction``: the same by increments of a held command (precision set by the step).
- ``ActionLowPass``: a first-order low-pass filter on the commands (smooth motors).
- ``ActionRatePenalty``: a reward penalty on the change of action per step.
- ``ActionDelay``: the command reaches the actuators 1..k steps late, as over a real bus.
"""

from __future__ import annotations

import itertools
from collections import deque
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import RecordConstructorArgs

from course_lib.envs.wrappers._checks import check_box


def menu_index(action: Any, size: int, what: str) -> int:
    """``action`` as an index into a menu of ``size`` entries, or a ValueError saying what was wrong."""
    try:
        index = int(action)
    except (TypeError, ValueError):
        raise ValueError(f"{what} action must be an integer index, got {action!r}") from None
    if not 0 <= index < size or index != action:
        raise ValueError(f"{what} action must be an integer in 0..{size - 1}, got {action!r}")
    return index


def branch_indices(action: Any, dims: int, choices: int, what: str) -> np.ndarray:
    """``action`` as one index per branch (``dims`` integers in 0..choices-1), or a ValueError."""
    index = np.asarray(action)
    if (
        index.shape != (dims,)
        or not np.issubdtype(index.dtype, np.number)
        or not np.all(np.isfinite(index))
        or not np.array_equal(index, np.round(index))
        or index.min() < 0
        or index.max() >= choices
    ):
        raise ValueError(f"{what} action must be {dims} integers in 0..{choices - 1}, got {action!r}")
    return index.astype(np.int64)


class DiscretizeAction(gym.ActionWrapper, RecordConstructorArgs):
    """Turn a Box action space into ``Discrete(n)``: action ``i`` is the i-th vector of a menu.

    - ``mode="grid"``: every combination of ``bins`` evenly spaced values per dimension
      (``bins ** dims`` actions; fine for a few dimensions).
    - ``mode="axes"``: the centre of the box, plus one dimension at a time pushed to each of
      its ``bins - 1`` other levels (``1 + dims * (bins - 1)`` actions; scales to a humanoid,
      but can only move one joint at a time, which is why DQN is a poor fit there).
    - ``mode="branches"``: ``MultiDiscrete([bins] * dims)``, one level per dimension, all chosen
      at once (``bins ** dims`` combinations without a menu: for DQN's branching Q-head, one head
      per dimension).
    """

    def __init__(self, env, bins: int = 3, mode: str = "grid", max_actions: int = 4096):
        RecordConstructorArgs.__init__(self, bins=bins, mode=mode, max_actions=max_actions)
        super().__init__(env)
        check_box(env, "DiscretizeAction")
        if bins < 2:
            raise ValueError(f"bins must be at least 2, got {bins}")
        low, high = env.action_space.low.astype(np.float64), env.action_space.high.astype(np.float64)
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
            raise ValueError("DiscretizeAction needs a bounded action space")
        levels = np.linspace(low, high, bins)  # (bins, dims)
        dims = low.shape[0]
        if mode == "grid":
            count = bins**dims
            if count > max_actions:
                raise ValueError(
                    f"a grid of {bins} bins over {dims} dimensions is {count} actions "
                    f"(more than max_actions={max_actions}); use mode='axes' or fewer bins"
                )
            menu = np.array(list(itertools.product(*[levels[:, d] for d in range(dims)])))
        elif mode == "branches":
            self.levels = levels.astype(env.action_space.dtype)  # (bins, dims)
            self.action_space = spaces.MultiDiscrete([bins] * dims)
            self.menu = None
            return
        elif mode == "axes":
            centre = (low + high) / 2
            rows = [centre]
            for d in range(dims):
                for level in levels[:, d]:
                    if not np.isclose(level, centre[d]):
                        a = centre.copy()
                        a[d] = level
                        rows.append(a)
            menu = np.array(rows)
        else:
            raise ValueError(f"mode must be 'grid', 'axes' or 'branches', got {mode!r}")
        self.menu = menu.astype(env.action_space.dtype)
        self.action_space = spaces.Discrete(len(self.menu))

    def action(self, action: Any) -> Any:
        if self.menu is not None:
            return self.menu[menu_index(action, len(self.menu), "discretised")]
        bins, dims = self.levels.shape
        return self.levels[branch_indices(action, dims, bins, "branched"), np.arange(dims)]


class ActionLowPass(gym.ActionWrapper, RecordConstructorArgs):
    """a_sent = alpha * a_sent_prev + (1 - alpha) * a_policy: alpha 0 is no filter, near 1 is sluggish.

    The source (001, 7.3) writes the same filter with its alpha on the *new* action,
    ``a_applied = alpha_src * a_policy + (1 - alpha_src) * a_prev``: ``alpha = 1 - alpha_src``.
    """

    def __init__(self, env, alpha: float = 0.5):
        RecordConstructorArgs.__init__(self, alpha=alpha)
        super().__init__(env)
        check_box(env, "ActionLowPass")
        if not 0.0 <= alpha < 1.0:
            raise ValueError(f"alpha must be in [0, 1), got {alpha}")
        self.alpha = alpha
        self._previous: np.ndarray | None = None

    def reset(self, **kwargs: Any) -> tuple:
        self._previous = None
        return self.env.reset(**kwargs)

    def action(self, action: Any) -> Any:
        action = np.asarray(action, dtype=np.float64)
        previous = action if self._previous is None else self._previous
        self._previous = self.alpha * previous + (1.0 - self.alpha) * action
        return self._previous.astype(self.env.action_space.dtype)


class ActionRatePenalty(gym.Wrapper, RecordConstructorArgs):
    """reward -= weight * |a_t - a_{t-1}|^2, and ``info["action_rate"]`` = |a_t - a_{t-1}|."""

    def __init__(self, env, weight: float = 0.1):
        RecordConstructorArgs.__init__(self, weight=weight)
        super().__init__(env)
        check_box(env, "ActionRatePenalty")
        if weight < 0:
            raise ValueError(f"weight must be non-negative, got {weight}")
        self.weight = weight
        self._previous = None

    def reset(self, **kwargs: Any) -> tuple:
        self._previous = None
        return self.env.reset(**kwargs)

    def step(self, action: Any) -> tuple:
        action = np.asarray(action, dtype=np.float64)
        change = np.zeros_like(action) if self._previous is None else action - self._previous
        self._previous = action
        obs, reward, terminated, truncated, info = self.env.step(action.astype(self.env.action_space.dtype))
        rate = float(np.linalg.norm(change))
        info = dict(info, action_rate=rate)
        return obs, reward - self.weight * rate**2, terminated, truncated, info


class ActionDelay(gym.Wrapper, RecordConstructorArgs):
    """The robot receives each command ``delay`` steps late; with ``delay=(lo, hi)`` the delay
    is drawn per episode. Until the first command arrives, the robot gets ``hold_action``
    (default: the centre of the action space)."""

    def __init__(self, env, delay=1, hold_action=None):
        RecordConstructorArgs.__init__(self, delay=delay, hold_action=hold_action)
        super().__init__(env)
        scalar = np.isscalar(delay)  # a plain bool: np.isscalar as the test would narrow delay to numpy's scalars
        lo, hi = (delay, delay) if scalar else delay
        if not 0 <= lo <= hi:
            raise ValueError(f"delay must be a non-negative step count or a (min, max) pair, got {delay}")
        self.delay_range = (int(lo), int(hi))
        space = env.action_space
        if hold_action is None:
            hold_action = (space.low + space.high) / 2 if isinstance(space, spaces.Box) else 0
        self.hold_action = hold_action
        self.delay = int(lo)
        self._queue: deque[Any] = deque()

    def reset(self, **kwargs: Any) -> tuple:
        obs, info = self.env.reset(**kwargs)
        lo, hi = self.delay_range
        self.delay = int(self.env.unwrapped.np_random.integers(lo, hi + 1))
        self._queue = deque([self.hold_action] * self.delay)
        return obs, dict(info, action_delay=self.delay)

    def step(self, action: Any) -> tuple:
        self._queue.append(action)
        return self.env.step(self._queue.popleft())


class IncrementalAction(gym.Wrapper, RecordConstructorArgs):
    """A discrete agent that nudges a held command: action ``i`` *adds* ``menu[i]`` to the command
    the robot keeps receiving, and the observation gets that command appended.

    ``DiscretizeAction`` offers a few absolute levels (-1, 0, +1 per leg on the Stewart platform:
    bang-bang force control, which cannot hold the platform still between the levels). Here
    the levels are per-leg *increments*: with a step of 0.02 every command of the box is
    reachable to within 0.01, so the precision is set by the step, not by the size of the menu.
    The price is time: a command moves at most ``max(steps)`` per step, so the step sizes
    trade precision against how fast the command can follow.

    - ``mode="grid"``: every leg moves at once, each by ``-s``, 0 or ``+s`` for each ``s`` in
      ``steps`` (``(1 + 2 len(steps)) ** dims`` actions; 729 for 6 legs and one step size).
    - ``mode="axes"``: hold (action 0), or one leg at a time by ``-s`` or ``+s``, in the order
      leg 0 ``-s``, leg 0 ``+s``, leg 1 ``-s``, ... for each ``s`` in ``steps``
      (``1 + 2 dims len(steps)`` actions).
    - ``mode="branches"``: ``MultiDiscrete([1 + 2 len(steps)] * dims)``: every leg at once, each
      choosing its own increment among hold, ``-s`` and ``+s`` for each ``s`` (choice 0 holds, then
      ``-s``, ``+s`` in the order of ``steps``): the grid's reach without its menu, for DQN's
      branching Q-head.

    The command starts each episode at ``initial`` (default: the centre of the box) and is
    clipped to the action bounds. The observation is ``[obs, command]``: the held command is
    part of the state, so the agent needs to see it.
    """

    def __init__(self, env, steps=(0.02,), mode: str = "grid", initial=None, max_actions: int = 4096):
        steps = tuple(float(s) for s in np.atleast_1d(steps))
        RecordConstructorArgs.__init__(self, steps=steps, mode=mode, initial=initial, max_actions=max_actions)
        super().__init__(env)
        check_box(env, "IncrementalAction")
        obs_space, act_space = env.observation_space, env.action_space
        if not isinstance(obs_space, spaces.Box) or len(obs_space.shape) != 1:
            raise ValueError(f"IncrementalAction needs a flat Box observation, got {obs_space}")
        if not steps or min(steps) <= 0:
            raise ValueError(f"steps must be positive increments, got {steps}")
        self.low, self.high = act_space.low.astype(np.float64), act_space.high.astype(np.float64)
        if not (np.all(np.isfinite(self.low)) and np.all(np.isfinite(self.high))):
            raise ValueError("IncrementalAction needs a bounded action space")
        dims = self.low.shape[0]
        nonzero = [sign * s for s in steps for sign in (-1.0, 1.0)]
        if mode == "grid":
            count = (1 + len(nonzero)) ** dims
            if count > max_actions:
                raise ValueError(
                    f"a grid of {1 + len(nonzero)} increments over {dims} dimensions is {count} actions "
                    f"(more than max_actions={max_actions}); use mode='axes' or fewer step sizes"
                )
            menu = np.array(list(itertools.product([0.0, *nonzero], repeat=dims)))
        elif mode == "axes":
            rows = [np.zeros(dims)]
            for s in steps:
                for d in range(dims):
                    for sign in (-1.0, 1.0):
                        row = np.zeros(dims)
                        row[d] = sign * s
                        rows.append(row)
            menu = np.array(rows)
        elif mode == "branches":
            menu = None
            self.increments = np.array([0.0, *nonzero])  # each leg's choices
        else:
            raise ValueError(f"mode must be 'grid', 'axes' or 'branches', got {mode!r}")
        start = (self.low + self.high) / 2 if initial is None else np.broadcast_to(np.asarray(initial, float), (dims,))
        self.initial = np.clip(start, self.low, self.high)
        self.menu = menu
        self.command = self.initial.copy()
        if menu is None:
            self.action_space = spaces.MultiDiscrete([len(self.increments)] * dims)
        else:
            self.action_space = spaces.Discrete(len(menu))
        self.observation_space = spaces.Box(
            np.concatenate([obs_space.low, act_space.low]).astype(np.float32),
            np.concatenate([obs_space.high, act_space.high]).astype(np.float32),
            dtype=np.float32,
        )

    def reset(self, **kwargs: Any) -> tuple:
        obs, info = self.env.reset(**kwargs)
        self.command = self.initial.copy()
        return self._join(obs), info

    def step(self, action: Any) -> tuple:
        if self.menu is None:
            delta = self.increments[branch_indices(action, len(self.command), len(self.increments), "incremental")]
        else:
            delta = self.menu[menu_index(action, len(self.menu), "incremental")]
        self.command = np.clip(self.command + delta, self.low, self.high)
        obs, reward, terminated, truncated, info = self.env.step(self.command.astype(self.env.action_space.dtype))
        return self._join(obs), reward, terminated, truncated, info

    def _join(self, obs):
        return np.concatenate([np.asarray(obs, np.float32), self.command.astype(np.float32)])
