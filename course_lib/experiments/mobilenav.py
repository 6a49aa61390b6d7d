"""The mobile-robot rows of the experiment matrix: PPO, PPO+SIL and the rest on MobileNav.

Source: [sources: mobile robot] (section 3: PPO with lr 3e-4, gamma 0.99,
lambda 0.95, clip 0.2, 10 epochs; SIL as in :class:`SILConfig`; trained on 5 maps, tested on
100 held-out maps). Chapters 05 and 06 and the mobile benchmarks use these rows.

Choices beyond the source (``TRAIN_ENV``, ``WRAPPERS``), each measured
by a tuning script since retired (``benchmarks/results/mobile_tuning.json``):

- a fresh random map every training episode (``map_set="random"``) instead of the source's 5
  training maps: with 5 maps our first PPO row learned them (0.60 success) and not the task
  (0.15 on the held-out maps);
- a training reward reshaped three ways: progress x10 (with weight 1, full speed closes 8.2 mm per
  step, less than the 0.01 step cost, and PPO learns to stand still), the proximity penalty cut
  from 10 to 1 per step and a -10 penalty on contact instead (with -10 per step near an obstacle,
  the robot learns to keep away from everything it can see, so it stops in front of obstacles);
- the previous action appended to the observation (:class:`~course_lib.envs.wrappers.PreviousAction`):
  a one-step memory that lets a deterministic policy keep turning the way it was turning,
  instead of stopping where "away from the obstacle" and "toward the goal" balance;
- observation normalisation (the IR values are tiny: 0.016 at 7 cm);
- a cost for driving backwards
  (``reverse_penalty=1``: a step in reverse at full speed costs as much as a step near an
  obstacle). The IR sensors look ahead and to the sides, only the +-150 degree pair looks back,
  so a robot that reverses seldom sees an obstacle and seldom pays the proximity term: without
  the cost, the PPO policies learned to drive backwards (the first PPO checkpoint on 80% of its
  held-out steps, the first PPO+SIL one on all of them, ``benchmarks/results/mobile_driving_direction.json``),
  and PPO+SIL, which copies the returns that paid best, lost its deterministic policy to it. With
  the cost both drive forwards and both rows learn faster (``benchmarks/mobile_bounded.py``,
  variants ``*_norev``, 5 seeds).

Evaluation (``benchmarks/mobile_agents.py``) uses the source's reward (``SOURCE_REWARD``), so
returns are in the source's units, and the held-out maps (``eval_options=test_map_options``).
Success, the figure that counts, does not depend on the reward.

The PPO rows are measured over seeds by ``benchmarks/mobile_seeds.py``; every row's checkpoint
is evaluated by ``benchmarks/mobile_agents.py``.
"""

from __future__ import annotations

import functools
from typing import Any

from course_lib.agents import DQNConfig, PPOConfig, SILConfig, TD3Config
from course_lib.envs.wrappers import DiscretizeAction, PreviousAction
from course_lib.experiments import Experiment, register
from course_lib.experiments.protocol import Protocol
from course_lib.experiments.underwater import LUNAR_SHAPE, lunar_sac_config

ENV_ID = "course_lib/MobileNav-v0"
# The first training env (see the module docstring): random maps, progress x10, proximity penalty 1, contact -10.
FIRST_TRAIN_ENV = dict(map_set="random", progress_weight=10.0, proximity_penalty=1.0, collision_penalty=10.0)
# The course's training env: the first one, and a cost for reversing (see the module docstring).
TRAIN_ENV = dict(FIRST_TRAIN_ENV, reverse_penalty=1.0)
SOURCE_REWARD = dict(progress_weight=1.0, proximity_penalty=10.0, collision_penalty=0.0)  # for evaluation
WRAPPERS = (PreviousAction,)


def test_map_options(i: int) -> dict:
    """Episode ``i`` of an evaluation runs on held-out test map ``i % 100`` (source Table 2)."""
    return {"map_set": "test", "map_index": i % 100}


VALIDATION_MAPS = 1_000_000  # validation map i is random-set map VALIDATION_MAPS + i


def validation_map_options(i: int) -> dict:
    """Episode ``i`` of a validation run (choosing a kept policy) runs on random-set map ``VALIDATION_MAPS + i``:
    not a test map and, but for a negligible chance, no map a training episode drew."""
    return {"map_set": "random", "map_index": VALIDATION_MAPS + i}


# The mobile robot's cells are judged on the 100 held-out test maps, kept policies chosen on validation maps.
PROTOCOL = Protocol(
    figure="success_rate",
    aim=0.80,
    seed_aim=0.70,
    test_options=test_map_options,
    validation_options=validation_map_options,
    text="at least 0.80 success on held-out maps (every seed 0.70)",
)


def ppo_config(**overrides: Any) -> PPOConfig:
    """The source's PPO settings (002, section 3.2) on 8 envs x 256 steps."""
    base = dict(
        seed=0,
        num_envs=8,
        n_steps=256,
        num_epochs=10,
        num_minibatches=8,
        learning_rate=3e-4,
        gamma=0.99,
        gae_lambda=0.95,
        clip_coef=0.2,
        entropy_coef=0.0,
        normalize_obs=True,
        torch_threads=1,
    )
    return PPOConfig(**{**base, **overrides})


def mobile_rows() -> list[Experiment]:
    common: dict[str, Any] = dict(
        robot="mobilenav", env_id=ENV_ID, env_kwargs=dict(TRAIN_ENV), protocol=PROTOCOL, wrappers=WRAPPERS
    )
    return [
        Experiment(
            algo="ppo",
            config=ppo_config(),
            total_steps=800_000,
            notes="The source's PPO settings on 8 envs x 256 steps, on the course's training env (module docstring). "
            "Record: benchmarks/results/mobile_sil_variants.json",
            **common,
        ),
        Experiment(
            algo="ppo_sil",
            config=ppo_config(sil=SILConfig.start_only(imitate_std=False)),
            total_steps=800_000,
            notes="The PPO row plus the source's SIL for the start only, the mean imitated, the std left to PPO. "
            "Record: benchmarks/results/mobile_sil_variants.json",
            **common,
        ),
        Experiment(
            algo="sac",
            config=lunar_sac_config(normalize_obs=True, buffer_size=300_000, n_step=3),
            total_steps=100_000,
            notes="SAC in the underwater SAC row's shape, with observation normalisation and 3-step returns. "
            "Record: benchmarks/results/matrix_train_mobile_sac_3step.json",
            **common,
        ),
        Experiment(
            algo="td3",
            # the SAC row's shape and env, the actor deterministic (TD3's exploration noise 0.1 in SAC's place)
            config=TD3Config(**{**LUNAR_SHAPE, "normalize_obs": True, "buffer_size": 300_000, "n_step": 3}),
            total_steps=100_000,
            notes="TD3 in the SAC row's shape and env, its exploration noise in SAC's entropy's place. "
            "Record: benchmarks/results/matrix_train_mobile_td3.json",
            **common,
        ),
        Experiment(
            algo="dqn",
            **{**common, "wrappers": WRAPPERS + (functools.partial(DiscretizeAction, bins=3, mode="grid"),)},
            config=DQNConfig(
                seed=0,
                normalize_obs=True,
                torch_threads=1,
                learning_rate=5e-4,
                buffer_size=200_000,
                learning_starts=5000,
                train_freq=4,
                gradient_steps=1,
                target_update_interval=1000,
                double_dqn=True,
                exploration_fraction=0.2,
                hidden=(128, 128),
                n_step=3,
            ),
            total_steps=500_000,
            notes="DQN on 9 wheel-speed pairs in {-1, 0, 1}^2, with 3-step returns. "
            "Record: benchmarks/results/matrix_train_mobile_dqn_3step.json",
        ),
    ]


for _row in mobile_rows():
    register(_row)
