"""The one list of the course's algorithms: name -> agent class and config class.

Everything that names an algorithm reads it from here: the experiment rows
(``Experiment.algo``), ``load_policy`` (which agent rebuilds a checkpoint's actor), the
command line's help and ``list``, and the benchmarks. A new algorithm is its own module
under ``course_lib/agents/`` plus one line in :data:`ALGORITHMS`.

Entries are ``"module:Class"`` strings, so reading the registry imports no agent.
"""

from __future__ import annotations

import dataclasses
import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from course_lib.agents.base import Agent


@dataclasses.dataclass(frozen=True)
class Algorithm:
    """An algorithm of the course: its agent class, its config class (both ``"module:Class"``),
    the name tables and plots show, and a one-line description for the command line."""

    agent: str
    config: str
    label: str
    description: str

    @property
    def checkpoint_name(self) -> str:
        """The name a checkpoint stores (the agent class's ``algo``: ``"PPO"``, ``"DQN"``, ...)."""
        return self.agent.partition(":")[2]


ALGORITHMS: dict[str, Algorithm] = {
    "dqn": Algorithm(
        "course_lib.agents.dqn:DQN", "course_lib.agents.dqn:DQNConfig", "DQN", "deep Q-network (discrete actions)"
    ),
    "ppo": Algorithm(
        "course_lib.agents.ppo:PPO", "course_lib.agents.ppo:PPOConfig", "PPO", "proximal policy optimisation"
    ),
    "ppo_sil": Algorithm(
        "course_lib.agents.ppo:PPO",
        "course_lib.agents.ppo:PPOConfig",
        "PPO+SIL",
        "PPO with self-imitation, PPOConfig(sil=SILConfig())",
    ),
    "a2c": Algorithm(
        "course_lib.agents.a2c:A2C", "course_lib.agents.a2c:A2CConfig", "A2C", "advantage actor-critic (synchronous)"
    ),
    "sac": Algorithm("course_lib.agents.sac:SAC", "course_lib.agents.sac:SACConfig", "SAC", "soft actor-critic"),
    "td3": Algorithm("course_lib.agents.td3:TD3", "course_lib.agents.td3:TD3Config", "TD3", "twin delayed DDPG"),
}

# Taught in a chapter but not a row of the robot x algorithm matrix (so not in ALGORITHMS, whose names the
# experiments and the CLI offer); load_policy still rebuilds their checkpoints.
TEACHING_ALGORITHMS: dict[str, Algorithm] = {
    "reinforce": Algorithm(
        "course_lib.agents.reinforce:REINFORCE",
        "course_lib.agents.reinforce:REINFORCEConfig",
        "REINFORCE",
        "REINFORCE with a learned value baseline (chapter 05)",
    ),
}


def names() -> tuple[str, ...]:
    """The registered algorithm names, in the registry's order."""
    return tuple(ALGORITHMS)


def _load(target: str) -> Any:
    module, _, attr = target.partition(":")
    return getattr(importlib.import_module(module), attr)


def get(name: str) -> Algorithm:
    """The entry of ``name``, or a ValueError naming the known algorithms."""
    if name not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {name!r}; known: {', '.join(ALGORITHMS)}")
    return ALGORITHMS[name]


def agent_class(name: str) -> type[Agent]:
    """The agent class of algorithm ``name`` (``"ppo_sil"`` -> ``PPO``)."""
    return _load(get(name).agent)


def config_class(name: str) -> type:
    """The config class of algorithm ``name`` (``"ppo_sil"`` -> ``PPOConfig``)."""
    return _load(get(name).config)


def agent_for_checkpoint(checkpoint_name: str) -> type[Agent]:
    """The agent class that rebuilds a checkpoint whose ``algo`` field is ``checkpoint_name``."""
    entries = [*ALGORITHMS.values(), *TEACHING_ALGORITHMS.values()]
    for entry in entries:
        if entry.checkpoint_name == checkpoint_name:
            return _load(entry.agent)
    known = sorted({e.checkpoint_name for e in entries})
    raise ValueError(f"unknown algorithm {checkpoint_name!r} in checkpoint; known: {known}")
