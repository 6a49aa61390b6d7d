"""The evaluation protocol: run a policy for many seeded episodes and report the metrics.

This is the protocol of the mobile-robot source ([sources: mobile robot], section
3.5), used by every chapter: success rate, mean episode length, collisions and total
reward, plus the mean of any other numeric ``info`` metric an environment reports at
the end of an episode (``distance``, ``landing_speed``, ...).

Anything with an ``act(obs)`` method is a policy here, so a hand-written controller and
a trained network meet on equal terms::

    import course_lib
    from course_lib.controllers.apf import APFController

    result = course_lib.evaluate(APFController(), "course_lib/MobileNav-v0", episodes=100)
    print(result)                       # a small table
    result.success_rate, result.mean_steps, result.collisions

How the policy is called, from most to least specific:

- ``act(obs, deterministic=..., info=...)`` if ``act`` accepts those keywords: ``info``
  is the latest ``info`` dict (from ``reset`` first, then from each ``step``), a channel
  for readings that are not part of the observation (wheel encoders, for instance);
- ``predict(obs, deterministic=...)[0]`` for an object without ``act`` but with
  ``predict`` (a stable-baselines3 model);
- ``policy(obs)`` for a plain function.

``policy.reset()`` is called before every episode when the policy has one (controllers
with internal state, such as odometry, need it).

Episode ``i`` is reset with ``seed + i``, so the same call gives the same result.

Metric definitions:

- ``success_rate``: fraction of episodes whose final ``info["success"]`` is true (NaN,
  printed ``-``, when the env never reports ``success``, as GridWorld does not);
- ``mean_steps``: mean episode length over all episodes (``mean_steps_success``: over
  the successful ones only, the source's "time steps to reach the goal");
- ``collisions``: mean number of collision *events* per episode, an event being a step
  at which ``info["collision"]`` (or ``info["crashed"]``) turns true. For an env that
  ends the episode on collision this equals ``collision_rate``, the fraction of episodes
  with at least one collision;
- ``mean_return`` / ``std_return``: mean and standard deviation of the undiscounted
  episode return;
- ``extra``: for every other numeric (or boolean) key of the final ``info``, its mean
  over the episodes that report it.
"""

from __future__ import annotations

import html
import inspect
import sys
import types
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from course_lib.seeds import check_seed

# info keys with a fixed meaning in the protocol; every other numeric key is an "extra".
SUCCESS_KEY = "success"
COLLISION_KEYS = ("collision", "crashed")


@dataclass
class EvalResult:
    """The metrics of one evaluation, with the per-episode numbers behind them."""

    name: str
    env_id: str
    episodes: int
    seed: int
    success_rate: float  # NaN when the env does not report info["success"]
    mean_steps: float
    mean_steps_success: float  # NaN when no episode succeeded
    collisions: float  # mean collision events per episode (see the module docstring)
    collision_rate: float  # fraction of episodes with at least one collision
    mean_return: float
    std_return: float
    returns: list[float] = field(repr=False)
    lengths: list[int] = field(repr=False)
    successes: list[bool] = field(repr=False)
    collision_counts: list[int] = field(repr=False)
    extra: dict[str, float] = field(default_factory=dict)

    # -- tables -----------------------------------------------------------------------
    def metrics(self) -> dict[str, float]:
        """The headline numbers as one flat dict (extra metrics prefixed ``info/``)."""
        row = {
            "episodes": self.episodes,
            "success_rate": self.success_rate,
            "mean_steps": self.mean_steps,
            "mean_steps_success": self.mean_steps_success,
            "collisions": self.collisions,
            "collision_rate": self.collision_rate,
            "mean_return": self.mean_return,
            "std_return": self.std_return,
        }
        row.update({f"info/{k}": v for k, v in self.extra.items()})
        return row

    def to_dict(self) -> dict:
        """Everything, JSON-ready (for benchmark result files)."""
        return {
            "name": self.name,
            "env_id": self.env_id,
            "seed": self.seed,
            **self.metrics(),
            "returns": self.returns,
            "lengths": self.lengths,
            "successes": self.successes,
            "collision_counts": self.collision_counts,
        }

    def __str__(self) -> str:
        return _text_table([self.name], [self.metrics()], title=f"{self.name} on {self.env_id}")

    def _repr_html_(self) -> str:
        return _html_table([self.name], [self.metrics()], title=f"{self.name} on {self.env_id}")


class Comparison:
    """Several results side by side: one column per result, one row per metric."""

    def __init__(self, results: Mapping[str, EvalResult] | Sequence[EvalResult]):
        if isinstance(results, Mapping):
            self.names, self.results = list(results), list(results.values())
        else:
            self.results = list(results)
            self.names = [r.name for r in self.results]
        if not self.results:
            raise ValueError("compare() needs at least one EvalResult")

    def rows(self) -> list[dict[str, float]]:
        return [r.metrics() for r in self.results]

    def __str__(self) -> str:
        return _text_table(self.names, self.rows())

    def _repr_html_(self) -> str:
        return _html_table(self.names, self.rows())


def compare(results: Mapping[str, EvalResult] | Sequence[EvalResult]) -> Comparison:
    """Put results side by side, e.g. ``compare({"APF": r1, "PPO": r2})``; prints as a table."""
    return Comparison(results)


# -- running episodes -----------------------------------------------------------------
def _accepts(fn, name: str) -> bool:
    try:
        params = inspect.signature(fn).parameters.values()
    except (TypeError, ValueError):
        return False
    return any(p.name == name or p.kind is p.VAR_KEYWORD for p in params)


def make_actor(policy: Any, deterministic: bool = True) -> Callable[[np.ndarray, dict], np.ndarray]:
    """Wrap any supported policy as ``actor(obs, info) -> action`` (see the module docstring)."""
    if hasattr(policy, "act"):
        kwargs = {}
        if _accepts(policy.act, "deterministic"):
            kwargs["deterministic"] = deterministic
        if _accepts(policy.act, "info"):
            return lambda obs, info: policy.act(obs, info=info, **kwargs)
        return lambda obs, info: policy.act(obs, **kwargs)
    if hasattr(policy, "predict"):  # a stable-baselines3 model: predict -> (action, state)
        return lambda obs, info: policy.predict(obs, deterministic=deterministic)[0]
    if callable(policy):
        return lambda obs, info: policy(obs)
    raise ValueError(f"policy must have an act(obs) method (or be callable), got {type(policy).__name__}")


def _options_for(reset_options, i: int, episodes: int):
    """reset_options may be one dict, one dict per episode, or a function of the episode index."""
    if reset_options is None or isinstance(reset_options, Mapping):
        return reset_options
    if callable(reset_options):
        return reset_options(i)
    if isinstance(reset_options, Sequence):
        if len(reset_options) != episodes:
            raise ValueError(f"reset_options has {len(reset_options)} entries but episodes={episodes}")
        return reset_options[i]
    raise ValueError(f"reset_options must be a dict, a list of dicts or a function, got {type(reset_options).__name__}")


def _numeric(value) -> float | None:
    if isinstance(value, (bool, int, float, np.bool_, np.integer, np.floating)):
        return float(value)
    if isinstance(value, np.ndarray) and value.size == 1 and np.issubdtype(value.dtype, np.number):
        return float(value.reshape(()))
    return None


def _collided(info: Mapping) -> bool:
    return any(bool(info.get(k, False)) for k in COLLISION_KEYS)


def _knows_env(policy, env_id: str) -> bool:
    """Can ``policy`` build ``env_id`` with its own wrappers (a loaded or live trained policy)?"""
    meta = getattr(policy, "metadata", None)
    return (
        callable(getattr(policy, "make_env", None))
        and isinstance(meta, dict)
        and meta.get("env_id") == env_id
        and meta.get("wrappers") is not None
        and meta.get("env_kwargs") is not None
    )


def evaluate(
    policy: Any,
    env: str | gym.Env,
    episodes: int = 100,
    seed: int = 0,
    env_kwargs: dict | None = None,
    reset_options: Any = None,
    deterministic: bool = True,
    progress: bool = True,
    name: str | None = None,
    max_steps: int | None = None,
) -> EvalResult:
    """Run ``episodes`` seeded episodes of ``policy`` on ``env`` and return an :class:`EvalResult`.

    ``env`` is an env id (made with ``gym.make(env, **env_kwargs)`` and closed at the end)
    or an env instance (used as it is and left open). A trained policy given its own env id
    gets the env with the wrappers it needs to act (``policy.make_env(interface_only=True)``:
    e.g. ``PreviousAction``, ``DiscretizeAction``; not the training-only reward shaping, so the
    returns are the env's own); given an env whose spaces are not its own, it says which of
    its training wrappers the env lacks. ``reset_options`` is passed to
    ``reset``: one dict for all episodes, a list with one dict per episode, or a function
    ``i -> dict`` (e.g. ``lambda i: {"map_set": "test", "map_index": i}``). ``max_steps``
    is a safety cap for envs without a time limit (``None``: no cap).
    """
    if not isinstance(episodes, (int, np.integer)) or episodes < 1:
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    if max_steps is not None and max_steps < 1:
        raise ValueError(f"max_steps must be positive or None, got {max_steps!r}")
    seed = check_seed(seed)
    check_seed(seed + episodes - 1, name=f"the last episode's seed (seed + episodes - 1 = {seed} + {episodes} - 1)")
    owns_env = isinstance(env, str)
    live: gym.Env  # the env the episodes run in
    if isinstance(env, str):
        env_id = env
        if _knows_env(policy, env_id):  # its own env id: with the wrappers it needs to act
            live = policy.make_env(interface_only=True, **(env_kwargs or {}))
        else:
            live = gym.make(env, **(env_kwargs or {}))
    else:
        if env_kwargs:
            raise ValueError("env_kwargs only applies when env is an id string; configure the instance instead")
        live = env
        spec = getattr(env, "spec", None)
        env_id = spec.id if spec is not None else type(env.unwrapped).__name__
    if callable(getattr(policy, "check_env", None)):
        try:
            policy.check_env(live)  # a trained policy: the env must have its spaces (it says which wrappers lack)
        except ValueError:
            if owns_env:
                live.close()
            raise
    actor = make_actor(policy, deterministic)
    name = name or type(policy).__name__

    from tqdm.auto import tqdm  # imported here so that `import course_lib` stays light

    returns, lengths, successes, counts, reported = [], [], [], [], False
    extras: dict[str, list] = {}
    bar = tqdm(range(episodes), desc=f"evaluate {name}", disable=not progress, leave=False)
    try:
        for i in bar:
            if callable(getattr(policy, "reset", None)):
                policy.reset()
            obs, info = live.reset(seed=int(seed) + i, options=_options_for(reset_options, i, episodes))
            total, steps, n_coll, was_colliding = 0.0, 0, 0, _collided(info)
            done = False
            while not done:
                obs, reward, terminated, truncated, info = live.step(actor(obs, info))
                total += float(reward)
                steps += 1
                colliding = _collided(info)
                n_coll += int(colliding and not was_colliding)
                was_colliding = colliding
                done = terminated or truncated or (max_steps is not None and steps >= max_steps)
            returns.append(total)
            lengths.append(steps)
            successes.append(bool(info.get(SUCCESS_KEY, False)))
            reported = reported or SUCCESS_KEY in info
            counts.append(n_coll)
            for key, value in info.items():
                v = _numeric(value)
                if v is not None and key != SUCCESS_KEY and key not in COLLISION_KEYS and not key.startswith("_"):
                    extras.setdefault(key, []).append(v)
            bar.set_postfix(success=f"{np.mean(successes):.2f}", ret=f"{np.mean(returns):.1f}")
    finally:
        bar.close()
        if owns_env:
            live.close()

    ok_lengths = [n for n, s in zip(lengths, successes, strict=True) if s]
    return EvalResult(
        name=name,
        env_id=env_id,
        episodes=episodes,
        seed=int(seed),
        success_rate=float(np.mean(successes)) if reported else float("nan"),
        mean_steps=float(np.mean(lengths)),
        mean_steps_success=float(np.mean(ok_lengths)) if ok_lengths else float("nan"),
        collisions=float(np.mean(counts)),
        collision_rate=float(np.mean([c > 0 for c in counts])),
        mean_return=float(np.mean(returns)),
        std_return=float(np.std(returns)),
        returns=returns,
        lengths=lengths,
        successes=successes,
        collision_counts=counts,
        extra={k: float(np.mean(v)) for k, v in extras.items()},
    )


# `course_lib.evaluate` is this module or the function depending on import order (a
# submodule import binds the package attribute to the module), so the module itself is
# made callable: `course_lib.evaluate(policy, env_id)` works either way.
class _CallableModule(types.ModuleType):
    def __call__(self, *args, **kwargs) -> EvalResult:
        return evaluate(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule


# -- formatting -----------------------------------------------------------------------
def _fmt(value) -> str:
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    value = float(value)
    if np.isnan(value):
        return "-"
    return f"{value:.3g}" if abs(value) < 1000 else f"{value:.0f}"


def _all_keys(rows: list[dict]) -> list[str]:
    keys: list[str] = []
    for row in rows:
        keys += [k for k in row if k not in keys]
    return keys


def _text_table(names: list[str], rows: list[dict], title: str | None = None) -> str:
    keys = _all_keys(rows)
    cells = [["metric", *names]] + [[k, *(_fmt(r[k]) if k in r else "" for r in rows)] for k in keys]
    widths = [max(len(row[c]) for row in cells) for c in range(len(cells[0]))]
    lines = [
        "  ".join(
            cell.ljust(w) if c == 0 else cell.rjust(w) for c, (cell, w) in enumerate(zip(row, widths, strict=True))
        )
        for row in cells
    ]
    lines.insert(1, "-" * len(lines[0]))
    return "\n".join(([title] if title else []) + lines)


def _html_table(names: list[str], rows: list[dict], title: str | None = None) -> str:
    keys = _all_keys(rows)
    head = "".join(f"<th>{html.escape(n)}</th>" for n in names)
    body = "".join(
        f"<tr><td>{html.escape(k)}</td>" + "".join(f"<td>{_fmt(r[k]) if k in r else ''}</td>" for r in rows) + "</tr>"
        for k in keys
    )
    caption = f"<caption>{html.escape(title)}</caption>" if title else ""
    return f"<table>{caption}<thead><tr><th>metric</th>{head}</tr></thead><tbody>{body}</tbody></table>"
