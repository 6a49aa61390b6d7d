"""The underwater robot rows of the experiment matrix: DQN and PPO landing softly on the flag.

Source: [sources: underwater robot] (table 3: PPO actor lr 3e-4, critic lr
1e-3, gamma 0.99, clip 0.2; DQN lr 0.002, gamma 0.9, epsilon 0.9). Chapters 04 (DQN) and
05 (PPO) and ``benchmarks/underwater_agents.py`` use these rows.

One change shared by every tuned row: the reward is **scaled by** ``REWARD_SCALE`` (0.01,
:class:`~course_lib.envs.underwater_rewards.ScaleReward`, which says why) while training.
Evaluation (``evaluate_checkpoint`` and the benchmark) uses the raw env, so the returns it
reports are in the source's units.

Rows:

- ``underwater_ppo``: the source's PPO settings (:data:`SOURCE_PPO`) with the
  rollout shape and entropy bonus of the stable-baselines3 check that learned the task
  (``benchmarks/results/underwater_ppo_check.json``: 8 envs x 512 steps, minibatch 256, entropy 0.01).
- ``underwater_dqn``: DQN tuned for this robot: gamma 0.99, Double DQN, a slower step size.
- ``underwater_dqn_source``: the source's DQN settings (:data:`SOURCE_DQN`, lr 0.002,
  gamma 0.9, epsilon 0.9) with everything else as in the tuned row, the measured run of
  chapter 04 that shows why the source's robot "keeps parking at the starting point".
- ``underwater_dqn_source_gamma``: the source preset with only gamma raised to 0.99, to show
  which change is the fix.
- ``underwater_sac``, ``underwater_td3``: the continuous-thrust robot
  (``UnderwaterContinuous-v0``: three thrusters, each in [0, 1]) and the same reward scale: SAC
  tuned as rl-baselines3-zoo tunes it for LunarLanderContinuous, in a shape that fits the CPU
  (smaller networks, half the gradient steps); TD3 in the same shape with 3-step returns and a
  penalty that keeps its actor's output inside the tanh's slope. Not in the source: the rest of
  the course's robot x algorithm matrix.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

from course_lib.agents import DQNConfig, PPOConfig, SACConfig, SILConfig, TD3Config
from course_lib.envs.underwater_rewards import REWARD_SCALE
from course_lib.envs.wrappers import ScaleReward
from course_lib.experiments import Experiment, register
from course_lib.experiments.protocol import Protocol

ENV_ID = "course_lib/Underwater-v0"
CONTINUOUS_ID = "course_lib/UnderwaterContinuous-v0"
# A named, recordable wrapper (not a lambda), so that the checkpoints record it.
SCALED = (functools.partial(ScaleReward, scale=REWARD_SCALE),)

# The source's PPO settings ([sources: underwater robot], table 3): actor learning rate 3e-4, critic
# learning rate 1e-3, gamma 0.99, clipping factor 0.2.
SOURCE_PPO: dict[str, Any] = dict(learning_rate=3e-4, critic_learning_rate=1e-3, gamma=0.99, clip_coef=0.2)
# The source's DQN settings (table 3): learning rate 0.002, discount factor 0.9, epsilon 0.9. The source
# does not say how epsilon is used; we read it as the starting exploration rate (as in PyTorch's DQN
# tutorial, EPS_START = 0.9), decaying to epsilon_end.
SOURCE_DQN: dict[str, Any] = dict(learning_rate=0.002, gamma=0.9, epsilon_start=0.9)


def ppo_config(**overrides: Any) -> PPOConfig:
    """The tuned PPO config of the underwater robot (also the SIL row's base)."""
    base = dict(
        seed=0,
        num_envs=8,
        n_steps=512,
        num_epochs=10,
        num_minibatches=16,
        gae_lambda=0.95,
        entropy_coef=0.01,
        lr_schedule="linear",
        torch_threads=1,
    )
    return PPOConfig(**{**SOURCE_PPO, **base, **overrides})


def dqn_config(**overrides: Any) -> DQNConfig:
    """The tuned DQN config of the underwater robot."""
    base = dict(
        seed=0,
        learning_rate=5e-4,
        gamma=0.99,
        buffer_size=200_000,
        batch_size=128,
        learning_starts=5000,
        train_freq=4,
        gradient_steps=1,
        target_update_interval=1000,
        double_dqn=True,
        epsilon_start=1.0,
        epsilon_end=0.02,
        exploration_fraction=0.2,
        hidden=(128, 128),
        torch_threads=1,
    )
    return DQNConfig(**{**base, **overrides})


def source_dqn_config(**overrides: Any) -> DQNConfig:
    """The source's DQN preset (lr 0.002, gamma 0.9, epsilon 0.9) on the tuned row's other settings."""
    tuned = dqn_config()
    keep = {
        k: getattr(tuned, k)
        for k in (
            "seed",
            "buffer_size",
            "batch_size",
            "learning_starts",
            "train_freq",
            "gradient_steps",
            "target_update_interval",
            "double_dqn",
            "epsilon_end",
            "exploration_fraction",
            "hidden",
            "torch_threads",
        )
    }
    return DQNConfig(**{**SOURCE_DQN, **keep, **overrides})


# rl-baselines3-zoo's LunarLanderContinuous settings in the CPU's shape (see lunar_sac_config); the mobile TD3 row too
LUNAR_SHAPE: dict[str, Any] = dict(
    seed=0,
    learning_rate=7.3e-4,
    tau=0.01,
    hidden=(128, 128),
    learning_starts=10_000,
    train_freq=2,
    gradient_steps=1,
    torch_threads=1,
)


def lunar_sac_config(**overrides: Any) -> SACConfig:
    """SAC as rl-baselines3-zoo tunes it for LunarLanderContinuous (lr 7.3e-4, tau 0.01, 10k random steps
    first), in a shape that fits the CPU: [128, 128] and a gradient step every 2 env steps, about 4.5 ms a
    step on one core here against 15 ms for [256, 256] at one step per step, so three times the steps fit
    the same time. The underwater SAC row, and the mobile robot's after it."""
    return SACConfig(**{**LUNAR_SHAPE, **overrides})


def underwater_rows() -> list[Experiment]:
    return [
        Experiment(
            robot="underwater",
            algo="ppo",
            env_id=ENV_ID,
            wrappers=SCALED,
            config=ppo_config(),
            total_steps=1_500_000,
            notes="The source's PPO settings, the rollout of the SB3 check, entropy 0.01, a linear step-size decay. "
            "Record: benchmarks/results/matrix_train.json",
        ),
        Experiment(
            robot="underwater",
            algo="dqn",
            env_id=ENV_ID,
            wrappers=SCALED,
            config=dqn_config(),
            total_steps=700_000,
            notes="DQN tuned for a landing 200-300 steps away: gamma 0.99, Double DQN, lr 5e-4. "
            "Record: benchmarks/results/matrix_train_underwater_dqn.json",
        ),
        Experiment(
            robot="underwater",
            algo="dqn",
            task="source",
            env_id=ENV_ID,
            wrappers=SCALED,
            config=source_dqn_config(),
            total_steps=150_000,
            notes="The source's DQN settings (lr 0.002, gamma 0.9, epsilon 0.9), all else as underwater_dqn. "
            "Record: benchmarks/results/underwater_agents.json",
        ),
        Experiment(
            robot="underwater",
            algo="dqn",
            task="source_gamma",
            env_id=ENV_ID,
            wrappers=SCALED,
            config=source_dqn_config(gamma=0.99),
            total_steps=150_000,
            notes="The source's DQN settings with only gamma raised to 0.99: which change is the fix. "
            "Record: benchmarks/results/underwater_agents.json",
        ),
        Experiment(
            robot="underwater",
            algo="ppo_sil",
            env_id=ENV_ID,
            wrappers=SCALED,
            config=ppo_config(sil=SILConfig.start_only()),
            total_steps=600_000,
            notes="The tuned PPO row plus the source's SIL for the first quarter of training (SILConfig.start_only()). "
            "Record: benchmarks/results/matrix_train.json",
        ),
        Experiment(
            robot="underwater",
            algo="sac",
            env_id=CONTINUOUS_ID,
            wrappers=SCALED,
            total_steps=300_000,
            config=lunar_sac_config(buffer_size=600_000),
            notes="SAC as rl-baselines3-zoo tunes it for LunarLanderContinuous, in a shape that fits the CPU. "
            "Record: benchmarks/results/matrix_train.json",
        ),
        Experiment(
            robot="underwater",
            algo="td3",
            env_id=CONTINUOUS_ID,
            wrappers=SCALED,
            total_steps=300_000,
            # the SAC row's shape, with 3-step returns (what made TD3 learn on the mobile robot), and a penalty on the
            # actor's output before its tanh, which had run to -39 (a side thruster's to -89), switching the bottom thruster off
            config=TD3Config(**{**LUNAR_SHAPE, "buffer_size": 300_000, "n_step": 3, "preactivation_penalty": 1e-3}),
            notes="TD3 in the SAC row's shape, with 3-step returns and a penalty that keeps its tanh on its slope. "
            "Record: benchmarks/results/matrix_train_underwater_td3_300k.json",
        ),
    ]


# Every underwater cell is judged by its soft landings on held-out episodes.
PROTOCOL = Protocol(figure="success_rate", aim=0.95, seed_aim=0.85, text="at least 95% soft landings (every seed 85%)")

for _row in underwater_rows():
    register(dataclasses.replace(_row, protocol=_row.protocol or PROTOCOL))
