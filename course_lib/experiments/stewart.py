"""The Stewart platform rows of the experiment matrix: every algorithm tracking the circle.

Source: [sources: parallel robots], section 5 (the worked example: SAC,
MLP [256, 256], learning rate 3e-4, gamma 0.99, batch 256, 10^6 replay, 5e5 steps) and
section 7.1 (reward engineering). Chapters 07 (SAC) and 08 (TD3) use these rows, and
``benchmarks/stewart_agents.py`` fills the results table from their checkpoints.

One change to the source's MDP, the same for every row: a bounded, positive **tracking term**
added to the source's reward (:class:`~course_lib.envs.stewart_rewards.PrecisionReward`, whose
module says why the source's own dense term is too small to be felt). The tracking error that
the results table reports (RMS position error in mm) does not depend on the reward.

Budgets are sized for the course's shared 2-core machine (the source trains SAC for 5e5
steps): each row's ``notes`` say what its settings are for and name the result file of its record;
``docs/history.md`` tells how they were found.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

from course_lib.agents import PPOConfig, SACConfig, SILConfig, TD3Config
from course_lib.envs.stewart_rewards import PrecisionReward
from course_lib.envs.stewart_training import TrajectoryCurriculum
from course_lib.envs.wrappers import (
    DiscretizeAction,
    IncrementalAction,
    RandomizationConfig,
    domain_randomized,
)
from course_lib.experiments import Experiment, discretised_dqn_config, register
from course_lib.experiments.protocol import Protocol

ENV_ID = "course_lib/Stewart-v0"
# The env settings the checkpoints were trained with, pinned so that a later change of the
# env's defaults cannot silently mismatch them (the policies read the scaled observation).
ENV_KWARGS = {"f_max": 60.0, "leg_damping": 200.0, "obs_vel_scale": 0.1}

# The first DQN row's menu (stewart_dqn_levels): 3 levels per leg, one leg at a time ("axes":
# 1 + 6 * 2 = 13 actions). A full grid would be 3^6 = 729 actions; either way every leg command
# is -1, 0 or +1, and none of them holds the platform up (that takes about 0.2 per leg).
DQN_BINS = 3
DQN_MODE = "axes"
# The DQN row's per-leg increments (IncrementalAction): hold, +-0.1 or +-0.01 for every leg at
# once, the held command starting at 0.2 (about what holds the platform up);
# benchmarks/stewart_dqn_increments.py measured the menus.
DQN_INCREMENTS, DQN_INITIAL = (0.1, 0.01), 0.2

# The sim-to-real variant of the PPO row (chapter 10, benchmarks/sim_to_real.py): the source's
# recipe (7.5) sized for the platform. Masses +-40% so that training covers the evaluation's
# heavier payload (x1.4), sensor noise 0.03 (the observation is scaled to order one), a delay of
# 1-3 steps, and 20 N pushes on the platform about once a second.
STEWART_RANDOMIZATION = RandomizationConfig(
    mass_range=0.4, obs_noise_std=0.03, push_force=20.0, push_interval=100, push_duration=5
)


def ppo_config(**overrides: Any) -> PPOConfig:
    """The Stewart PPO rows' settings: stable-baselines3's defaults with the source's [256, 256]
    network and log_std_init -1 (std 0.37), so that early exploration does not drop the platform."""
    base = dict(
        seed=0,
        n_steps=2048,
        num_minibatches=32,
        num_epochs=10,
        learning_rate=3e-4,
        actor_hidden=(256, 256),
        critic_hidden=(256, 256),
        log_std_init=-1.0,
        torch_threads=1,
    )
    return PPOConfig(**{**base, **overrides})


def stewart_rows() -> list[Experiment]:
    return [
        Experiment(
            robot="stewart",
            algo="sac",
            env_id=ENV_ID,
            env_kwargs=dict(ENV_KWARGS),
            wrappers=(PrecisionReward,),
            total_steps=100_000,
            config=SACConfig(
                seed=0,
                learning_rate=3e-4,
                hidden=(256, 256),  # source, table 5.2
                gamma=0.95,
                alpha=0.1,
                batch_size=128,
                buffer_size=200_000,
                learning_starts=1000,
                torch_threads=1,
            ),
            notes="The source's network and lr; gamma 0.95 and a first temperature of 0.1, found by the probe "
            "benchmarks/results/stewart_sac_probe_gamma095.json. "
            "Record: benchmarks/results/matrix_train_stewart_sac.json",
        ),
        Experiment(
            robot="stewart",
            algo="td3",
            env_id=ENV_ID,
            env_kwargs=dict(ENV_KWARGS),
            wrappers=(PrecisionReward,),
            total_steps=100_000,
            config=TD3Config(
                seed=0,
                learning_rate=1e-3,
                hidden=(256, 256),
                batch_size=128,
                buffer_size=200_000,
                learning_starts=1000,
                exploration_noise=0.1,
                gamma=0.95,
                torch_threads=1,
            ),
            notes="TD3 paper defaults with SAC's network, batch and gamma 0.95. "
            "Record: benchmarks/results/matrix_train_stewart_td3.json",
        ),
        Experiment(
            robot="stewart",
            algo="ppo",
            env_id=ENV_ID,
            env_kwargs=dict(ENV_KWARGS),
            wrappers=(PrecisionReward,),
            total_steps=100_000,
            config=ppo_config(),
            notes="stable-baselines3's PPO defaults, the source's [256, 256] network, log_std_init -1 (std 0.37). "
            "Record: benchmarks/results/matrix_train_stewart_ppo.json",
        ),
        Experiment(
            robot="stewart",
            algo="ppo_sil",
            env_id=ENV_ID,
            env_kwargs=dict(ENV_KWARGS),
            wrappers=(PrecisionReward,),
            total_steps=100_000,
            config=ppo_config(sil=SILConfig()),
            notes="The PPO row plus self-imitation with the mobile-robot source's SIL settings. "
            "Record: benchmarks/results/matrix_train_stewart_ppo_sil.json",
        ),
        Experiment(
            robot="stewart",
            algo="dqn",
            env_id=ENV_ID,
            env_kwargs=dict(ENV_KWARGS),
            total_steps=300_000,
            wrappers=(
                PrecisionReward,
                functools.partial(IncrementalAction, steps=DQN_INCREMENTS, mode="branches", initial=DQN_INITIAL),
            ),
            config=discretised_dqn_config(n_step=3),
            notes="DQN with a branching head on per-leg increments of a held command, 3-step returns. "
            "Record: benchmarks/results/matrix_train_stewart_dqn_300k.json",
        ),
        Experiment(
            robot="stewart",
            algo="dqn",
            task="levels",
            env_id=ENV_ID,
            env_kwargs=dict(ENV_KWARGS),
            total_steps=20_000,
            wrappers=(PrecisionReward, functools.partial(DiscretizeAction, bins=DQN_BINS, mode=DQN_MODE)),
            config=discretised_dqn_config(),
            notes="DQN on 13 bang-bang actions, one leg at a time: a poor fit for force control (the first DQN row). "
            "Record: benchmarks/results/stewart_agents.json",
        ),
        Experiment(
            robot="stewart",
            algo="ppo",
            task="dr",
            env_id=ENV_ID,
            env_kwargs=dict(ENV_KWARGS),
            total_steps=100_000,
            wrappers=(
                PrecisionReward,
                functools.partial(domain_randomized, config=STEWART_RANDOMIZATION, push_body="platform"),
            ),
            config=ppo_config(),
            notes="The PPO row under domain randomisation (STEWART_RANDOMIZATION; [sources: parallel robots], 7.5). "
            "Record: benchmarks/results/sim_to_real.json",
        ),
        Experiment(
            robot="stewart",
            algo="ppo",
            task="curriculum",
            env_id=ENV_ID,
            env_kwargs=dict(ENV_KWARGS),
            total_steps=100_000,
            wrappers=(PrecisionReward, TrajectoryCurriculum),
            config=ppo_config(),
            notes="The PPO row trained through the source's curriculum (TrajectoryCurriculum; 001, 7.4). "
            "Record: benchmarks/results/sim_to_real.json",
        ),
    ]


# Every Stewart cell is judged by its RMS position error on the circle, every episode its full 10 s
# (1000 steps: a policy that drops the platform early must not score a small error over a short episode).
PROTOCOL = Protocol(
    figure="rms_position_mm",
    higher_is_better=False,
    unit=" mm",
    aim=5.0,
    seed_aim=7.5,
    full_length=1000,
    text="at most 5 mm RMS on the circle, every episode full length (every seed 7.5 mm)",
)

for _row in stewart_rows():
    register(dataclasses.replace(_row, protocol=_row.protocol or PROTOCOL))
