"""The mobile-robot rows of the experiment matrix: PPO, PPO+SIL and the rest on MobileNav.

Source: ``shared/seeds/002_384f3e69d036e1ed.txt`` (section 3: PPO with lr 3e-4, gamma 0.99,
lambda 0.95, clip 0.2, 10 epochs; SIL as in :class:`SILConfig`; trained on 5 maps, tested on
100 held-out maps). Chapter 06 and ``benchmarks/mobile_agents.py`` are to use these rows.

Choices beyond the source, the same for every row: observation normalisation (the IR
readings are tiny, see ``course_lib/envs/mobile_nav.py``), the env's training maps
(``map_set="train"``) and a progress weight of 10 while training (see ``TRAIN_ENV``);
evaluation on the held-out maps is ``eval_options=test_map_options``.

Status: ``mobilenav_ppo`` and ``mobilenav_ppo_sil`` have been trained once each (seed 0, 800k
steps; ``benchmarks/results/mobile_agents.json``), both well below APF on the held-out maps: these
configs are not tuned yet. The other rows are registered starting points, not measured.
"""
from __future__ import annotations

import functools

from course_lib.agents import DQNConfig, PPOConfig, SACConfig, SILConfig, TD3Config
from course_lib.envs.wrappers import DiscretizeAction
from course_lib.experiments import Experiment, register

ENV_ID = "course_lib/MobileNav-v0"
# Training env: the 5 training maps, and the progress term of the reward x10 (the env's
# progress_weight knob). With the source's weight 1, full speed closes 8.2 mm per step, less than
# the 0.01 step cost, and our first PPO+SIL run sat still for 330k steps (return -5.2 = 500 x -0.01,
# no success); benchmarks/mobile_learnability_probe.py found weight 10 learns sooner. Evaluation
# (benchmarks/mobile_agents.py) uses the source's reward, so returns are in the source's units.
TRAIN_ENV = dict(map_set="train", progress_weight=10.0)


def test_map_options(i: int) -> dict:
    """Episode ``i`` of an evaluation runs on held-out test map ``i % 100`` (source Table 2)."""
    return {"map_set": "test", "map_index": i % 100}


def ppo_config(**overrides) -> PPOConfig:
    """The source's PPO settings (002, section 3.2) on 8 envs x 256 steps."""
    base = dict(seed=0, num_envs=8, n_steps=256, num_epochs=10, num_minibatches=8, learning_rate=3e-4, gamma=0.99,
                gae_lambda=0.95, clip_coef=0.2, entropy_coef=0.0, normalize_obs=True, torch_threads=1)
    return PPOConfig(**{**base, **overrides})


def mobile_rows() -> list[Experiment]:
    off_policy = dict(seed=0, normalize_obs=True, torch_threads=1, buffer_size=300_000, learning_starts=5000)
    common = dict(robot="mobilenav", env_id=ENV_ID, env_kwargs=dict(TRAIN_ENV), eval_options=test_map_options)
    return [
        Experiment(algo="ppo", config=ppo_config(), total_steps=1_000_000,
                   notes="Source PPO settings, 8 envs x 256 steps, observation normalisation; 5 training maps.",
                   **common),
        Experiment(algo="ppo_sil", config=ppo_config(sil=SILConfig()), total_steps=1_000_000,
                   notes="The PPO row plus the source's SIL (10 updates per rollout, batch 128, buffer 1e5).",
                   **common),
        Experiment(algo="sac", config=SACConfig(hidden=(256, 256), **off_policy), total_steps=300_000,
                   notes="SAC defaults with observation normalisation.", **common),
        Experiment(algo="td3", config=TD3Config(hidden=(256, 256), **off_policy), total_steps=300_000,
                   notes="TD3 defaults with observation normalisation.", **common),
        Experiment(algo="dqn", wrappers=(functools.partial(DiscretizeAction, bins=3, mode="grid"),),
                   config=DQNConfig(seed=0, normalize_obs=True, torch_threads=1, learning_rate=5e-4,
                                    buffer_size=200_000, learning_starts=5000, train_freq=4, gradient_steps=1,
                                    target_update_interval=1000, double_dqn=True, exploration_fraction=0.2,
                                    hidden=(128, 128)),
                   total_steps=500_000,
                   notes="DQN through DiscretizeAction(bins=3, mode='grid'): 9 wheel-speed pairs in {-1, 0, 1}^2.",
                   **common),
    ]


for _row in mobile_rows():
    register(_row)
