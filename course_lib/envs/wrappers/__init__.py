"""Wrappers that change how an agent meets a robot, one idea each, one module per theme.

- :mod:`.actions`: ``DiscretizeAction`` (a continuous robot for a discrete agent, absolute levels),
  ``IncrementalAction`` (the same, by per-leg increments of a held command), ``ActionLowPass``
  (smooth motors), ``ActionRatePenalty`` (a penalty on the change of action), ``ActionDelay``
  (the command arrives 1..k steps late).
- :mod:`.observation`: ``ObservationNoise`` (sensor noise), ``PreviousAction`` (a one-step memory),
  ``ObservationNormalization`` (running mean/std, frozen for deployment) and its ``RunningMeanStd``.
- :mod:`.perturbations`: ``DomainRandomization``, ``RandomPushes``, ``FixedPerturbation`` and the
  source's full recipe, ``RandomizationConfig`` / ``domain_randomized`` (7.5).
- :mod:`.recording`: ``ActionRecorder`` (the actions that reach the robot, to measure smoothness).
- :mod:`.curriculum`: ``ProgressCurriculum`` (curriculum progress from the steps played), the
  ``Curriculum`` and ``ProgressFollower`` protocols and ``find_curricula`` (typed, not by attribute name).
- :mod:`.safety`: ``SafetyLayer`` (a force limit and a fallback controller near the limits).
- :mod:`.rewards`: ``ScaleReward`` (every reward times a constant, for training).
- :mod:`.stack`: the wrapper stack of an env as plain data (``wrapper_stack``) and the env built
  again from it (``build_env``): what a checkpoint records so that a policy knows its env.

Robot-only wrappers live beside their robot and are re-exported here, so that
``from course_lib.envs.wrappers import X`` finds every wrapper by its class name (checkpoint
records name their wrappers that way):

- :mod:`course_lib.envs.stewart_training`: ``TrajectoryCurriculum`` (``CurriculumStage``,
  ``STEWART_STAGES``), ``stewart_near_limits``, ``stewart_safety_layer``.
- :mod:`course_lib.envs.humanoid_gait`: ``GaitClock``, ``AssistForce``.
- :mod:`course_lib.envs.stewart_rewards`: ``PrecisionReward`` (the Stewart rows' reward shaping,
  beside the robot's rewards as ``humanoid_rewards`` is beside the humanoid's).

Each wrapper draws its randomness from the wrapped env's seeded generator, so
``reset(seed=...)`` still makes a run reproducible. Nothing here imports the agents, the
controllers or the experiments: the envs are the bottom layer.
"""

from __future__ import annotations

from course_lib.envs.wrappers.actions import (
    ActionDelay,
    ActionLowPass,
    ActionRatePenalty,
    DiscretizeAction,
    IncrementalAction,
)
from course_lib.envs.wrappers.curriculum import (
    Curriculum,
    ProgressCurriculum,
    ProgressFollower,
    env_chain,
    find_curricula,
    find_progress_follower,
)
from course_lib.envs.wrappers.observation import (
    ObservationNoise,
    ObservationNormalization,
    PreviousAction,
    RunningMeanStd,
)
from course_lib.envs.wrappers.perturbations import (
    DomainRandomization,
    FixedPerturbation,
    RandomizationConfig,
    RandomPushes,
    domain_randomized,
)
from course_lib.envs.wrappers.recording import ActionRecorder
from course_lib.envs.wrappers.rewards import ScaleReward
from course_lib.envs.wrappers.safety import SafetyLayer

# The robot-only wrappers, loaded on first use (PEP 562): their modules import this package, so
# importing them here, eagerly, would be circular.
_ROBOT_WRAPPERS = {
    "AssistForce": "course_lib.envs.humanoid_gait",
    "GaitClock": "course_lib.envs.humanoid_gait",
    "CurriculumStage": "course_lib.envs.stewart_training",
    "STEWART_STAGES": "course_lib.envs.stewart_training",
    "TrajectoryCurriculum": "course_lib.envs.stewart_training",
    "PrecisionReward": "course_lib.envs.stewart_rewards",
    "stewart_near_limits": "course_lib.envs.stewart_training",
    "stewart_safety_layer": "course_lib.envs.stewart_training",
}


def __getattr__(name: str):
    if name in _ROBOT_WRAPPERS:
        import importlib

        return getattr(importlib.import_module(_ROBOT_WRAPPERS[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_ROBOT_WRAPPERS))


__all__ = [
    "ActionDelay",
    "ActionLowPass",
    "ActionRatePenalty",
    "ActionRecorder",
    "AssistForce",
    "Curriculum",
    "CurriculumStage",
    "DiscretizeAction",
    "DomainRandomization",
    "FixedPerturbation",
    "GaitClock",
    "IncrementalAction",
    "ObservationNoise",
    "ObservationNormalization",
    "PrecisionReward",
    "PreviousAction",
    "ProgressCurriculum",
    "ProgressFollower",
    "RandomPushes",
    "RandomizationConfig",
    "RunningMeanStd",
    "STEWART_STAGES",
    "SafetyLayer",
    "ScaleReward",
    "TrajectoryCurriculum",
    "domain_randomized",
    "env_chain",
    "find_curricula",
    "find_progress_follower",
    "stewart_near_limits",
    "stewart_safety_layer",
]
