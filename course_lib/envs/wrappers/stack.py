"""The wrapper stack of an env, written down as plain data and built again from it.

A trained policy only works in the env it was trained in: the env id, its settings, and the
wrappers put on top (``PreviousAction`` adds the last action to the observation,
``DiscretizeAction`` turns a continuous robot into a menu, ...). A checkpoint and a run's
record therefore hold the stack as a list, innermost first::

    [{"name": "PreviousAction", "kwargs": {}, "interface": True},
     {"name": "DiscretizeAction", "kwargs": {"bins": 3, "mode": "grid", "max_actions": 4096}, "interface": True}]

``interface`` says whether the wrapper changes the observation or action space, i.e. whether a
policy needs it to act at all; the others (``ScaleReward``, ``PrecisionReward``, curricula,
domain randomisation) are training conditions, which an evaluation may leave out.

A wrapper is recorded by its class name and the constructor arguments it keeps through
gymnasium's ``RecordConstructorArgs``, and built again by looking the name up among the
attributes of :mod:`course_lib.envs.wrappers`, never by module path, so that moving a wrapper
to another module does not break a saved file. A wrapper that is not recordable (a lambda, a
class without ``RecordConstructorArgs``, one not exported there) is still listed, with
``"kwargs": None``, so that :func:`build_env` can say which wrapper it cannot rebuild.

Values in the kwargs are kept as plain data (numbers, strings, lists, dicts): a tuple becomes
``{"__tuple__": [...]}`` and a config dataclass ``{"__dataclass__": "Name", "fields": {...}}``,
so the stack loads with ``torch.load(weights_only=True)`` and is readable JSON in the record.
"""

from __future__ import annotations

import dataclasses
import sys
import types
from typing import Any

import gymnasium as gym
import numpy as np

# What gym.make itself puts around an env: the stack starts above these. The course's envs get
# EpisodeGuard in place of OrderEnforcing (course_lib/envs/__init__.py); it is an OrderEnforcing.
MAKE_WRAPPERS = (
    gym.wrappers.PassiveEnvChecker,
    gym.wrappers.OrderEnforcing,
    gym.wrappers.TimeLimit,
    gym.wrappers.HumanRendering,
    gym.wrappers.RenderCollection,
)


def wrapper_stack(env: gym.Env) -> list[dict]:
    """The wrappers put on ``env`` after ``gym.make``, innermost first, as plain data."""
    stack = []
    while isinstance(env, gym.Wrapper) and not isinstance(env, MAKE_WRAPPERS):
        name = type(env).__name__
        kwargs = getattr(env, "_saved_kwargs", None) if _resolvable(env) else None
        if kwargs is not None:
            try:
                kwargs = {k: encode(v) for k, v in kwargs.items() if k != "env"}
            except TypeError:  # an argument that is not plain data (a function, a controller, ...)
                kwargs = None
        # An "interface" wrapper changes what the policy sees or sends (PreviousAction, DiscretizeAction);
        # the others (reward shaping, curricula, perturbations) only change the training conditions.
        interface = env.observation_space != env.env.observation_space or env.action_space != env.env.action_space
        stack.append({"name": name, "kwargs": kwargs, "interface": bool(interface)})
        env = env.env
    return stack[::-1]


def env_settings(env: gym.Env) -> tuple[str | None, dict | None]:
    """``(env id, the kwargs it was made with)`` of an env made by ``gym.make``; the kwargs are
    None when they are not plain data (then :func:`build_env` cannot be given them)."""
    spec = env.unwrapped.spec
    if spec is None:
        return None, None
    try:
        return spec.id, {k: encode(v) for k, v in (spec.kwargs or {}).items()}
    except TypeError:
        return spec.id, None


def names(stack: list[dict]) -> list[str]:
    return [w["name"] for w in stack]


def build_env(
    env_id: str, env_kwargs: dict | None, stack: list[dict], interface_only: bool = False, **overrides: Any
) -> gym.Env:
    """``gym.make(env_id, **env_kwargs, **overrides)`` wrapped in ``stack``, innermost first; with
    ``interface_only`` only the wrappers that change the observation or action space."""
    from course_lib.envs import wrappers

    if interface_only:
        stack = [w for w in stack if w.get("interface", True)]
    unbuildable = [w["name"] for w in stack if w["kwargs"] is None or not hasattr(wrappers, w["name"])]
    if unbuildable:
        raise ValueError(
            f"cannot rebuild the wrappers {unbuildable} of {env_id!r}: a wrapper is rebuilt from its "
            "class name in course_lib.envs.wrappers and its recorded constructor arguments "
            "(gymnasium.utils.RecordConstructorArgs); build this env by hand"
        )
    env_cls = _entry_class(env_id)
    kwargs = {k: decode(v, env_cls) for k, v in (env_kwargs or {}).items()}
    env = gym.make(env_id, **{**kwargs, **overrides})
    for w in stack:
        env = getattr(wrappers, w["name"])(env, **{k: decode(v) for k, v in w["kwargs"].items()})
    return env


def describe(stack: list[dict]) -> str:
    return " -> ".join(names(stack)) if stack else "no wrappers"


def _with(stack: list[dict]) -> str:
    return f"the wrappers {describe(stack)}" if stack else "no wrappers"


def stack_difference(expected: list[dict], env: gym.Env) -> str:
    """What ``env``'s wrappers lack (and have extra) against ``expected``, in words: first the
    wrappers that change the spaces (the policy cannot act without them), then the others."""
    have_stack = wrapper_stack(env)
    have = names(have_stack)
    missing = [w["name"] for w in expected if w["name"] not in have and w.get("interface", True)]
    training = [w["name"] for w in expected if w["name"] not in have and not w.get("interface", True)]
    extra = [n for n in have if n not in names(expected)]
    parts = [f"it was trained with {_with(expected)}; this env has {describe(have_stack)}"]
    if missing:
        parts.append(f"missing: {', '.join(missing)}")
    if training:
        parts.append(f"also not here, but not needed to act (training only): {', '.join(training)}")
    if extra:
        parts.append(f"not in training: {', '.join(extra)}")
    return "; ".join(parts)


def encode(value: Any) -> Any:
    """``value`` as plain data (see the module's docstring); TypeError for what cannot be."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, tuple):
        return {"__tuple__": [encode(v) for v in value]}
    if isinstance(value, list):
        return [encode(v) for v in value]
    if isinstance(value, dict) and all(isinstance(k, str) for k in value):
        return {k: encode(v) for k, v in value.items()}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {
            "__dataclass__": type(value).__name__,
            "fields": {f.name: encode(getattr(value, f.name)) for f in dataclasses.fields(value)},
        }
    raise TypeError(f"{type(value).__name__} is not plain data")


def decode(value: Any, env_cls: type | None = None) -> Any:
    """The inverse of :func:`encode`. A dataclass is found by name in ``course_lib.envs.wrappers``
    (``CurriculumStage``, ``RandomizationConfig``), else in the env class's module or the course
    modules it imports (``RewardConfig`` of ``course_lib.envs.humanoid_rewards``)."""
    if isinstance(value, list):
        return [decode(v, env_cls) for v in value]
    if not isinstance(value, dict):
        return value
    if set(value) == {"__tuple__"}:
        return tuple(decode(v, env_cls) for v in value["__tuple__"])
    if set(value) == {"__dataclass__", "fields"}:
        cls = _find_dataclass(value["__dataclass__"], env_cls)
        return cls(**{k: decode(v, env_cls) for k, v in value["fields"].items()})
    return {k: decode(v, env_cls) for k, v in value.items()}


def _find_dataclass(name: str, env_cls: type | None):
    from course_lib.envs import wrappers

    places = [wrappers]
    if env_cls is not None:  # the env's module, and the course modules it imports (its reward configs)
        module = sys.modules[env_cls.__module__]
        places += [module] + [
            m for m in vars(module).values() if isinstance(m, types.ModuleType) and m.__name__.startswith("course_lib.")
        ]
    for place in places:
        cls = getattr(place, name, None)
        if dataclasses.is_dataclass(cls):
            return cls
    raise ValueError(
        f"cannot rebuild a {name}: no such config in course_lib.envs.wrappers"
        + (f" or {env_cls.__module__}" if env_cls is not None else "")
    )


def _entry_class(env_id: str) -> type | None:
    entry = gym.spec(env_id).entry_point
    if callable(entry):
        return entry if isinstance(entry, type) else None
    module, _, attr = entry.partition(":")
    return getattr(__import__(module, fromlist=[attr]), attr, None)


def _resolvable(env: gym.Wrapper) -> bool:
    """Is this wrapper's class what ``course_lib.envs.wrappers`` exports under its name?"""
    from course_lib.envs import wrappers

    return getattr(wrappers, type(env).__name__, None) is type(env)
