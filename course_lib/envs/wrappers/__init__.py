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

Robot-only wrappers live beside their robot, in ``course_lib/envs/<robot>_*.py``, and are imported
from there (a checkpoint that names one finds it by that naming rule: :func:`.stack.wrapper_class`):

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

__all__ = [
    "ActionDelay",
    "ActionLowPass",
    "ActionRatePenalty",
    "ActionRecorder",
    "Curriculum",
    "DiscretizeAction",
    "DomainRandomization",
    "FixedPerturbation",
    "IncrementalAction",
    "ObservationNoise",
    "ObservationNormalization",
    "PreviousAction",
    "ProgressCurriculum",
    "ProgressFollower",
    "RandomPushes",
    "RandomizationConfig",
    "RunningMeanStd",
    "SafetyLayer",
    "ScaleReward",
    "domain_randomized",
    "env_chain",
    "find_curricula",
    "find_progress_follower",
]
