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
gymnasium's ``RecordConstructorArgs``, and built again from the classes :func:`wrapper_class`
knows, never from a module path written in the file: the wrappers for any robot
(:mod:`course_lib.envs.wrappers`) and the robot's own, found by the naming rule of
docs/architecture.md in the modules beside its env module, ``course_lib/envs/<robot>_*.py``
(``stewart_training``, ``stewart_rewards``, ``humanoid_gait``; a new robot's ``<robot>_rewards``),
so that a new robot's wrappers need no table. A wrapper that is not recordable (a lambda, a
class without ``RecordConstructorArgs``, one found in neither place) is still listed, with
``"kwargs": None``, so that :func:`build_env` can say which wrapper it cannot rebuild.

Values in the kwargs are kept as plain data (numbers, strings, lists, dicts): a tuple becomes
``{"__tuple__": [...]}`` and a config dataclass ``{"__dataclass__": "Name", "fields": {...}}``,
so the stack loads with ``torch.load(weights_only=True)`` and is readable JSON in the record.
"""

from __future__ import annotations

import dataclasses
import importlib
import sys
import types
from pathlib import Path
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
    spec = env.unwrapped.spec
    env_id = spec.id if spec is not None else None
    stack = []
    while isinstance(env, gym.Wrapper) and not isinstance(env, MAKE_WRAPPERS):
        name = type(env).__name__
        kwargs = getattr(env, "_saved_kwargs", None) if _resolvable(env, env_id) else None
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
    if interface_only:
        stack = [w for w in stack if w.get("interface", True)]
    unbuildable = [w["name"] for w in stack if w["kwargs"] is None or wrapper_class(w["name"], env_id) is None]
    if unbuildable:
        raise ValueError(
            f"cannot rebuild the wrappers {unbuildable} of {env_id!r}: a wrapper is rebuilt from its "
            "class name (a class of course_lib.envs.wrappers or of the robot's course_lib/envs/<robot>_*.py "
            "modules) and its recorded constructor arguments (gymnasium.utils.RecordConstructorArgs); "
            "build this env by hand"
        )
    env_cls = _entry_class(env_id)
    kwargs = {k: decode(v, env_cls) for k, v in (env_kwargs or {}).items()}
    env = gym.make(env_id, **{**kwargs, **overrides})
    for w in stack:
        cls = wrapper_class(w["name"], env_id)
        assert cls is not None  # else its name is among the unbuildable ones refused above
        env = cls(env, **{k: decode(v, env_cls) for k, v in w["kwargs"].items()})
    return env


def robot_modules(env_id: str | None) -> list[types.ModuleType]:
    """The modules beside a course env's module that hold its robot's own wrappers and reward shaping:
    ``course_lib/envs/<env module>_*.py`` (``stewart_training`` and ``stewart_rewards`` for
    ``stewart``), the naming rule of docs/architecture.md. Imported here, on first use, because they
    import the wrappers package themselves."""
    if env_id is None or env_id not in gym.registry:
        return []
    entry = gym.spec(env_id).entry_point
    return _modules_beside(entry.partition(":")[0]) if isinstance(entry, str) else []


def wrapper_class(name: str, env_id: str | None = None) -> type | None:
    """The wrapper class recorded as ``name``: one of :mod:`course_lib.envs.wrappers`, else one of the
    robot's own modules (:func:`robot_modules`); None if neither defines a wrapper of that name."""
    from course_lib.envs import wrappers

    for place in (wrappers, *robot_modules(env_id)):
        cls = vars(place).get(name)
        if isinstance(cls, type) and issubclass(cls, gym.Wrapper):
            return cls
    return None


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

    places: list[Any] = [wrappers]
    if env_cls is not None:  # the env's module, the course modules it imports (its reward configs), its robot's modules
        module = sys.modules[env_cls.__module__]
        places += [module] + [
            m for m in vars(module).values() if isinstance(m, types.ModuleType) and m.__name__.startswith("course_lib.")
        ]
        places += _modules_beside(env_cls.__module__)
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
    if entry is None:
        return None
    module, _, attr = entry.partition(":")
    return getattr(__import__(module, fromlist=[attr]), attr, None)


def _modules_beside(name: str) -> list[types.ModuleType]:
    """The modules ``course_lib/envs/<stem>_*.py`` beside the env module ``course_lib.envs.<stem>``."""
    if not name.startswith("course_lib.envs.") or name.count(".") != 2:
        return []
    stem = name.rpartition(".")[2]
    folder = Path(__file__).resolve().parents[1]
    return [importlib.import_module(f"course_lib.envs.{p.stem}") for p in sorted(folder.glob(f"{stem}_*.py"))]


def _resolvable(env: gym.Wrapper, env_id: str | None) -> bool:
    """Is this wrapper's class the one that its name rebuilds (:func:`wrapper_class`)?"""
    return wrapper_class(type(env).__name__, env_id) is type(env)
