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
steps): each row's ``notes`` say what was tuned and why.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

from course_lib.agents import PPOConfig, SACConfig, SILConfig, TD3Config
from course_lib.envs.stewart_rewards import PrecisionReward
from course_lib.envs.wrappers import (
    DiscretizeAction,
    IncrementalAction,
    RandomizationConfig,
    TrajectoryCurriculum,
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
            notes="Source table 5.2 network and learning rate; gamma 0.95 instead of the source's 0.99 and an initial "
            "temperature of 0.1 instead of 1 (with 0.99 and 1, our SAC stayed at 40-60 mm for 6e4 steps and "
            "stable-baselines3's at 45 mm after 3e4; benchmarks/results/stewart_sac_probe_gamma095.json is the probe that "
            "found 13 mm by 3.5e4 steps with these two changes); batch 128 (half the update cost on one core), "
            "buffer 2e5 (holds the whole run), 1e5 steps instead of 5e5. 3 seeds (benchmarks/matrix_train.py, "
            "matrix_train_stewart_sac.json, 8 min a seed, two at a time): 1.02 / 1.09 / 0.84 mm RMS on the circle, "
            "every one of 100 held-out episodes full length (seed 0 reproduces the first checkpoint, made by "
            "benchmarks/stewart_train.py, to 1e-6 mm); the checkpoint is the seed chosen on 100 validation "
            "episodes (validation_stewart_sac.json).",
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
            notes="TD3 paper defaults (lr 1e-3, noise 0.1 / 0.2 / 0.5, delay 2) with SAC's network and batch, and "
            "SAC's discount of 0.95 (with 0.99 and 2e4 steps it dropped the platform in every episode); 1e5 steps. "
            "3 seeds (benchmarks/matrix_train.py, matrix_train_stewart_td3.json): 1.05 / 1.43 / 1.19 mm RMS on the "
            "circle, every one of 100 held-out episodes full length (seed 0 reproduces the first checkpoint); the "
            "checkpoint is the seed chosen on 100 validation episodes (validation_stewart_td3.json).",
        ),
        Experiment(
            robot="stewart",
            algo="ppo",
            env_id=ENV_ID,
            env_kwargs=dict(ENV_KWARGS),
            wrappers=(PrecisionReward,),
            total_steps=100_000,
            config=ppo_config(),
            notes="stable-baselines3's PPO defaults with the source's [256, 256] network; log_std_init -1 "
            "(std 0.37) so that early exploration does not drop the platform at once; 1e5 steps.",
        ),
        Experiment(
            robot="stewart",
            algo="ppo_sil",
            env_id=ENV_ID,
            env_kwargs=dict(ENV_KWARGS),
            wrappers=(PrecisionReward,),
            total_steps=100_000,
            config=ppo_config(sil=SILConfig()),
            notes="The PPO row plus self-imitation with the mobile-robot source's SIL settings; 1e5 steps. 3 seeds "
            "(benchmarks/matrix_train.py, matrix_train_stewart_ppo_sil.json): 0.97 / 1.39 / 0.92 mm RMS on the circle, "
            "every one of 100 held-out episodes full length; the checkpoint is seed 2's, chosen on 100 validation "
            "episodes (0.96 / 1.38 / 0.92 mm). The first checkpoint (seed 0, trained 2026-12-13, 1.20 mm) is not "
            "reproduced by retraining seed 0 now (0.97 mm).",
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
            notes="DQN with a branching Q-head (one per leg) on per-leg increments of a held command "
            f"(IncrementalAction(steps={DQN_INCREMENTS}, mode='branches', initial={DQN_INITIAL}): every leg holds or "
            "moves by +-0.1 or +-0.01 at each step) and 3-step returns; the levels row's other DQN settings. "
            "Measured one change at a time at 150k steps, seed 0 (benchmarks/results/stewart_dqn_increments_*): "
            "increments one leg at a time 4.6 mm, 0/20 episodes full length; every leg at once (branching head) "
            "3.1 mm, 0/20; with 3-step returns too, 15/20 full length (8.1 mm, 4.6 mm on validation at 135k). 3 seeds "
            "(benchmarks/matrix_train.py): at 200k steps the final policies 2.8-3.7 mm with 65-100% of 20 held-out "
            "episodes full length (matrix_train_stewart_dqn_200k.json); at 300k, 2.8-5.7 mm with only 17-49% of 100 "
            "full (matrix_train_stewart_dqn_300k.json): the final policies drop the platform. The checkpoint is "
            "kept along training on 100 validation episodes (full length first, then the error): seed 1 at 270k, "
            "1.95 mm, every episode full length.",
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
            notes=f"DQN through DiscretizeAction(bins={DQN_BINS}, mode={DQN_MODE!r}): 13 bang-bang actions, one leg "
            "at a time; a poor fit for force control, shown by a measured run of 2e4 steps (the first DQN row).",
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
            notes="The PPO row trained under domain randomisation ([sources: parallel robots], 7.5; STEWART_RANDOMIZATION): masses "
            "and inertias +-40%, friction x0.7-1.3, sensor noise 0.03, delay 1-3 steps, 20 N pushes; 1e5 steps.",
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
            notes="The PPO row trained through the source's curriculum (001, 7.4; TrajectoryCurriculum): hold the "
            "start point, then the trajectory at 0.01 m/s, then full speed with sensor noise 0.05, each "
            "stage promoted once 10 episodes average under 5 mm RMS; 1e5 steps.",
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
