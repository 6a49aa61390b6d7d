"""What every course env shares: one contract for ``reset`` and ``step``, its config, ``wrap_angle``.

The contract (``CourseEnv``, the base class of GridWorld, Underwater, MobileNav, Stewart and the
humanoids):

- **Episodes.** ``step()`` before the first ``reset()``, or after the episode ended
  (terminated or truncated), raises a ``RuntimeError`` that names the env, before anything moves:
  an extra step would otherwise run physics past the end (the Stewart platform's trajectory
  runs out, the underwater robot's crash penalty is paid again). A truncation can also come from
  gymnasium's ``TimeLimit`` outside the env (``gym.make(id, max_episode_steps=...)``), which the
  env cannot see; ``EpisodeGuard``, put outside it at registration (in place of gymnasium's
  ``OrderEnforcing``, so a made env has no extra layer), keeps the same contract there.
  Gymnasium's vector envs reset a finished copy instead of stepping it, so they never trip it.
- **Reset options.** An option the env does not know is refused with its name and the accepted
  ones (``reset_options`` lists them), so a typo cannot silently change nothing. A refused reset
  (or one that fails half-way) leaves no episode running: ``step()`` asks for a reset.
- **Actions.** Checked the same way everywhere (``check_action``), with an error that names the
  env, the action space and what was received:

  - a ``Discrete`` action must be an integer in range: a Python or numpy integer, a
    one-element integer array, or a float with an integer value (``2.0``); a string (``'1'``),
    a boolean, NaN or ``1.5`` is refused;
  - a ``Box`` action must be numbers (not strings or booleans) of the space's shape, finite, and
    inside the bounds. Out-of-range values are refused, not clipped: the course's agents clip
    their Gaussian samples to the box themselves (``course_lib.agents.policy``), so an action
    outside it is a bug upstream. Only float32 round-off (1e-6) past a bound is clipped back.

Subclasses write ``_reset(options)`` (after the seeding) and ``_step(action)`` (with the checked
action) instead of ``reset`` and ``step``. The checks cost about a microsecond a step or less, no more than
the checks each env had before (measured on the five robots).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import RecordConstructorArgs

_TWO_PI = 2.0 * math.pi
BOUND_TOLERANCE = 1e-6  # float32 round-off allowed past a Box bound (clipped back)


def wrap_angle(angle: float) -> Any:
    """Angle(s) in radians wrapped into [-pi, pi): a float for a number, an array for an array."""
    if isinstance(angle, (int, float)):  # the envs call it every step: plain floats are fastest
        return (angle + math.pi) % _TWO_PI - math.pi
    return (np.asarray(angle, dtype=np.float64) + math.pi) % _TWO_PI - math.pi


def make_config(config_class: type, config: Any = None, overrides: dict | None = None) -> Any:
    """The config an env constructor was given: ``config`` itself, or ``config_class(**overrides)``.

    Every env takes ``Env(config)`` or ``Env(field=value, ...)``; this is that rule, written once.
    Both at once, a config of another class, or an unknown field is an error that names the
    problem (an unknown field also gets the closest field names). The config is validated.
    """
    overrides = overrides or {}
    name = config_class.__name__
    if config is not None:
        if overrides:
            raise ValueError(f"pass either a {name} or keyword overrides, not both (got overrides {sorted(overrides)})")
        if not isinstance(config, config_class):
            raise TypeError(f"config must be a {name}, got {type(config).__name__}")
    else:
        known = [f.name for f in dataclasses.fields(config_class)]
        unknown = sorted(set(overrides) - set(known))
        if unknown:
            hints = [
                f"{key!r} (did you mean {', '.join(map(repr, close))}?)" if close else repr(key)
                for key in unknown
                for close in [difflib.get_close_matches(key, known, n=2)]
            ]
            raise ValueError(f"unknown {name} field(s) {', '.join(hints)}; the fields are {', '.join(known)}")
        config = config_class(**overrides)
    config.validate()
    return config


def _number(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else f"{x:g}"


def _received(action) -> str:
    text = repr(action)
    if len(text) > 80:
        text = text[:77] + "..."
    return f"{text} ({type(action).__name__})"


def action_check(env_name: str, space: gym.Space, meaning: str = "") -> Any:
    """A function that checks one action against ``space`` and returns it as the env uses it:
    an ``int`` for a Discrete space, a float64 array for a Box.

    Built once per action space, because the step loop calls it: the common case costs a few
    comparisons, and the messages are only written for a bad action. They name the env, what the
    space expects (``meaning``, e.g. ``"one force command per leg"``, says what an action is) and
    what was received.
    """
    about = f" ({meaning})" if meaning else ""
    if isinstance(space, spaces.Discrete):
        lo, hi = int(space.start), int(space.start) + int(space.n)
        expected = f"an integer in {lo}..{hi - 1}{about}"

        def check_discrete(action):
            if isinstance(action, (int, np.integer)) and not isinstance(action, (bool, np.bool_)) and lo <= action < hi:
                return int(action)
            return _discrete_index(env_name, expected, lo, hi, action)

        return check_discrete
    if isinstance(space, spaces.Box):
        shape, flat = space.shape, len(space.shape) == 1
        low, high = uniform_bounds(space)

        def check_box(action):
            a = np.asarray(action)
            if a.dtype.kind in "iuf" and a.shape == shape:
                if a.dtype is not _FLOAT64:
                    a = a.astype(np.float64)
                values = a.tolist() if flat else a.ravel().tolist()
                total = sum(values)  # NaN if any value is NaN (min and max would not say)
                if low is not None and total == total and min(values) >= low and max(values) <= high:
                    return a
            return _box_action(env_name, space, about, action)

        return check_box
    raise TypeError(f"{env_name}: actions are checked for Discrete and Box spaces, not {space}")


def check_action(env_name: str, space: gym.Space, action: Any, meaning: str = "") -> Any:
    """One action checked against ``space`` (see ``action_check``, which a step loop should keep)."""
    return action_check(env_name, space, meaning)(action)


_FLOAT64 = np.dtype(np.float64)


def _discrete_index(env_name: str, expected: str, lo: int, hi: int, action) -> int:
    """The slow path of a Discrete check: a one-element array, an integer-valued float, or an error."""
    value = action
    if isinstance(value, np.ndarray):
        if value.size != 1:
            raise ValueError(
                f"{env_name} action must be a single integer, {expected}; got an array of shape {value.shape}"
            )
        value = value.reshape(()).item()
    if isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_)):
        index = int(value)
    elif isinstance(value, (float, np.floating)):
        if math.isnan(value):
            raise ValueError(f"{env_name} action is NaN; expected {expected}")
        if not float(value).is_integer():
            raise ValueError(f"{env_name} action must be {expected}, got {_received(action)}")
        index = int(value)
    else:
        raise ValueError(f"{env_name} action must be {expected}, got {_received(action)}")
    if not lo <= index < hi:
        raise ValueError(f"{env_name} action must be {expected}, got {index} (out of range)")
    return index


def _box_action(env_name: str, space: spaces.Box, about: str, action) -> np.ndarray:
    """The slow path of a Box check: round-off past a bound is clipped back, anything else is an error."""
    a = None if isinstance(action, (str, bytes)) else np.asarray(action)
    if a is None or a.dtype.kind not in "iuf":
        raise ValueError(f"{env_name} action must be numbers of shape {space.shape}{about}, got {_received(action)}")
    if a.shape != space.shape:
        raise ValueError(f"{env_name} action must have shape {space.shape}{about}, got shape {a.shape}")
    a = a.astype(np.float64)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{env_name} action contains NaN or inf (it must be finite): {a}")
    low, high = space.low.astype(np.float64), space.high.astype(np.float64)
    if np.all(a >= low - BOUND_TOLERANCE) and np.all(a <= high + BOUND_TOLERANCE):
        return np.clip(a, low, high)  # float32 round-off at a bound
    lo, hi = uniform_bounds(space)
    where = f"[{_number(lo)}, {_number(hi)}]" if lo is not None else f"[{space.low}, {space.high}]"
    raise ValueError(f"{env_name} action must lie in {where}{about}, got {a}")


def uniform_bounds(space: spaces.Box) -> tuple:
    """(low, high) as floats when every dimension of the Box has the same bounds, else (None, None)."""
    low, high = space.low, space.high
    if low.size and np.all(low == low.flat[0]) and np.all(high == high.flat[0]):
        return float(low.flat[0]), float(high.flat[0])
    return None, None


_BEFORE_RESET = "before reset"


def _ended_error(env_name: str, how: str) -> RuntimeError:
    if how == _BEFORE_RESET:
        return RuntimeError(f"{env_name}: step() called before reset(); call reset() first")
    return RuntimeError(f"{env_name}: step() called after the episode ended ({how}); call reset() first")


class CourseEnv(gym.Env):
    """Base class of the course's envs: the contract of the module docstring, in one place.

    A subclass sets ``env_name`` (its registered id without the namespace, for messages),
    ``reset_options`` (the option names its ``_reset`` understands) and, optionally,
    ``action_meaning`` (what an action is, for messages), and writes ``_reset`` and ``_step``.
    """

    env_name: str = "CourseEnv"
    reset_options: tuple[str, ...] = ()
    action_meaning: str = ""
    _episode_end: str | None = _BEFORE_RESET  # None while an episode runs, else how it ended
    _checked_space = None  # the action space that _action_check was built for

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple:
        self._episode_end = _BEFORE_RESET  # until the reset has finished: a refused reset needs another
        super().reset(seed=seed)
        obs, info = self._reset(self.check_reset_options(options))
        if self.action_space is not self._checked_space:
            self._checked_space = self.action_space
            self._action_check = action_check(self.env_name, self.action_space, self.action_meaning)
        self._episode_end = None
        return obs, info

    def step(self, action: Any) -> tuple:
        if self._episode_end is not None:
            raise _ended_error(self.env_name, self._episode_end)
        result = self._step(self._action_check(action))
        if result[2] or result[3]:
            self._episode_end = "terminated" if result[2] else "truncated"
        return result

    def check_reset_options(self, options: dict | None) -> dict:
        """``options`` as a dict, refused if it holds a name this env does not accept."""
        if options is None:
            return {}
        if not isinstance(options, dict):
            raise TypeError(f"{self.env_name}: reset options must be a dict, got {type(options).__name__}")
        unknown = sorted(set(options) - set(self.reset_options))
        if unknown:
            accepted = ", ".join(map(repr, self.reset_options)) or "none"
            raise ValueError(
                f"{self.env_name}: unknown reset options {unknown}; the reset options it accepts: {accepted}"
            )
        return options

    def _reset(self, options: dict):
        raise NotImplementedError

    def _step(self, action):
        raise NotImplementedError


class EpisodeGuard(gym.wrappers.OrderEnforcing):
    """The episode contract outside everything gymnasium puts around a made env (its ``TimeLimit``):
    ``step()`` before ``reset()`` or after the episode ended raises, naming the env.

    gymnasium's ``OrderEnforcing`` (step or render before reset) with the end of the episode added,
    registered for every course env in its place, so ``gym.make`` adds no layer and code that
    looks for an ``OrderEnforcing`` (e.g. to tell gym.make's own wrappers from a training stack)
    still finds one.
    """

    def __init__(self, env: gym.Env):
        RecordConstructorArgs.__init__(self)  # no arguments to record (the registration passes none)
        super().__init__(env)
        spec = env.spec
        self._name = spec.id.split("/")[-1] if spec is not None else type(env.unwrapped).__name__
        self._end: str | None = _BEFORE_RESET

    # The spec lists this wrapper (as the registration does), not OrderEnforcing's order_enforce=True,
    # so that gym.make(env.spec) builds an EpisodeGuard again.
    spec = gym.Wrapper.spec

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple:
        self._end = _BEFORE_RESET
        try:
            result = self.env.reset(seed=seed, options=options)
        except Exception:
            _rearm_passive_checker(self.env)
            raise
        self._end, self._has_reset = None, True
        return result

    def step(self, action: Any) -> tuple:
        if self._end is not None:
            raise _ended_error(self._name, self._end)
        result = self.env.step(action)
        if result[2] or result[3]:
            self._end = "terminated" if result[2] else "truncated"
        return result


def _rearm_passive_checker(env: gym.Env) -> None:
    """After a refused first reset (a bad option, say), let gymnasium's ``PassiveEnvChecker`` check
    the next one: it marks its first reset as checked even when that reset raised, and its first
    step then fails with a ``TypeError`` from inside gymnasium instead of stepping."""
    while isinstance(env, gym.Wrapper):
        if isinstance(env, gym.wrappers.PassiveEnvChecker) and not env.checked_step and env._previous_data is None:
            env.checked_reset = False
        env = env.env
