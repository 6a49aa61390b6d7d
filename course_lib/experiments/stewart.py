"""The Stewart platform rows of the experiment matrix: every algorithm tracking the circle.

Source: ``shared/seeds/001_b84bf64f9b2f86f0.txt``, section 5 (the worked example: SAC,
MLP [256, 256], learning rate 3e-4, gamma 0.99, batch 256, 10^6 replay, 5e5 steps) and
section 7.1 (reward engineering). Chapters 07 (SAC) and 08 (TD3) use these rows, and
``benchmarks/stewart_agents.py`` fills the results table from their checkpoints.

One change to the source's MDP, the same for every row: a **precision term** added to the
source's reward (:class:`PrecisionReward`). With errors in metres and radians the source's
``alpha = 10`` per m^2 makes a 5 mm error cost ``2.5e-4`` per step, twenty thousand times
less than the ``+5`` bonus inside 1 cm: inside the bonus ball the reward is flat and nothing
pushes the error further down. Raising ``alpha`` instead is a trap that we measured: with
``alpha = 1e4`` a 5 cm error costs 25 per step, so ending the episode at once (the ``-100``
termination) beats tracking badly for 10 s, and SAC learned to drop the platform within 8
steps (the "reward hacking" row of the source's table 7.1; the source's ``alpha = 10`` is
exactly the largest weight for which 1000 steps at the workspace edge, 10 cm, still cost
less than ``-100``). The added term is bounded and positive,
``weight * exp(-(|e_pos| / scale)^2)``, so surviving always pays and the reward keeps a slope
down to a millimetre. The tracking error that the results table reports (RMS position error
in mm) does not depend on the reward.

Budgets are sized for the course's shared 2-core machine (the source trains SAC for 5e5
steps): each row's ``notes`` say what was tuned and why.
"""
from __future__ import annotations

import functools
import math

import gymnasium as gym

from course_lib.agents import DQNConfig, PPOConfig, SACConfig, SILConfig, TD3Config
from course_lib.envs.wrappers import DiscretizeAction
from course_lib.experiments import Experiment, register

ENV_ID = "course_lib/Stewart-v0"
# The env settings the checkpoints were trained with, pinned so that a later change of the
# env's defaults cannot silently mismatch them (the policies read the scaled observation).
ENV_KWARGS = {"f_max": 60.0, "leg_damping": 200.0, "obs_vel_scale": 0.1}
PRECISION_WEIGHT = 5.0  # as large as the source's bonus (Fig. 2: "+5 if ||e|| < 0.01")
PRECISION_SCALE = 0.005  # m: the slope is steepest around 5 mm, the chapter's target

# DQN's menu: 3 levels per leg, one leg at a time ("axes": 1 + 6 * 2 = 13 actions). A full
# grid would be 3^6 = 729 actions; either way every leg command is -1, 0 or +1.
DQN_BINS = 3
DQN_MODE = "axes"


class PrecisionReward(gym.Wrapper):
    """Add ``weight * exp(-(|e_pos| / scale)^2)`` to the reward: ``weight`` on the target,
    ``0.37 * weight`` at ``scale``, almost nothing beyond ``3 * scale``.

    It reads ``info["position_error"]`` (m), which the Stewart env reports at every step.
    """

    def __init__(self, env, weight: float = PRECISION_WEIGHT, scale: float = PRECISION_SCALE):
        if not (math.isfinite(weight) and weight >= 0 and math.isfinite(scale) and scale > 0):
            raise ValueError(f"PrecisionReward needs weight >= 0 and scale > 0, got weight={weight}, scale={scale}")
        super().__init__(env)
        self.weight, self.scale = float(weight), float(scale)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        bonus = self.weight * math.exp(-(info["position_error"] / self.scale) ** 2)
        return obs, reward + bonus, terminated, truncated, info


def stewart_rows() -> list[Experiment]:
    return [
        Experiment(
            robot="stewart", algo="sac", env_id=ENV_ID, env_kwargs=dict(ENV_KWARGS), wrappers=(PrecisionReward,), total_steps=60_000,
            config=SACConfig(seed=0, learning_rate=3e-4, hidden=(256, 256), gamma=0.99,  # source, table 5.2
                             batch_size=128, buffer_size=200_000, learning_starts=1000, torch_threads=1),
            notes="Source table 5.2 network, learning rate and gamma; batch 128 instead of 256 (half the update "
                  "cost on one shared core), buffer 2e5 (holds the whole run), 6e4 steps instead of 5e5 "
                  "(the shared machine ran SAC at about 40 steps/s)."),
        Experiment(
            robot="stewart", algo="td3", env_id=ENV_ID, env_kwargs=dict(ENV_KWARGS), wrappers=(PrecisionReward,), total_steps=40_000,
            config=TD3Config(seed=0, learning_rate=1e-3, hidden=(256, 256), batch_size=128, buffer_size=200_000,
                             learning_starts=1000, exploration_noise=0.1, torch_threads=1),
            notes="TD3 paper defaults (lr 1e-3, noise 0.1 / 0.2 / 0.5, delay 2) with SAC's network and batch; "
                  "4e4 steps, what the shared machine allowed after the SAC run."),
        Experiment(
            robot="stewart", algo="ppo", env_id=ENV_ID, env_kwargs=dict(ENV_KWARGS), wrappers=(PrecisionReward,), total_steps=150_000,
            config=PPOConfig(seed=0, n_steps=2048, num_minibatches=32, num_epochs=10, learning_rate=3e-4,
                             actor_hidden=(256, 256), critic_hidden=(256, 256), log_std_init=-1.0,
                             torch_threads=1),
            notes="stable-baselines3's PPO defaults with the source's [256, 256] network; log_std_init -1 "
                  "(std 0.37) so that early exploration does not drop the platform at once; 1.5e5 steps."),
        Experiment(
            robot="stewart", algo="ppo_sil", env_id=ENV_ID, env_kwargs=dict(ENV_KWARGS), wrappers=(PrecisionReward,), total_steps=150_000,
            config=PPOConfig(seed=0, n_steps=2048, num_minibatches=32, num_epochs=10, learning_rate=3e-4,
                             actor_hidden=(256, 256), critic_hidden=(256, 256), log_std_init=-1.0,
                             sil=SILConfig(), torch_threads=1),
            notes="The PPO row plus self-imitation with the mobile-robot source's SIL settings; 1.5e5 steps."),
        Experiment(
            robot="stewart", algo="dqn", env_id=ENV_ID, env_kwargs=dict(ENV_KWARGS), total_steps=30_000,
            wrappers=(PrecisionReward, functools.partial(DiscretizeAction, bins=DQN_BINS, mode=DQN_MODE)),
            config=DQNConfig(seed=0, learning_rate=1e-3, buffer_size=100_000, batch_size=64, learning_starts=1000,
                             train_freq=4, gradient_steps=1, target_update_interval=1000, double_dqn=True,
                             exploration_fraction=0.3, hidden=(256, 256), torch_threads=1),
            notes=f"DQN through DiscretizeAction(bins={DQN_BINS}, mode={DQN_MODE!r}): 13 bang-bang actions, one leg "
                  "at a time; a poor fit for force control, shown by a measured run of 3e4 steps."),
    ]


for _row in stewart_rows():
    register(_row)
