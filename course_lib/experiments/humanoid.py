"""The humanoid rows of the experiment matrix: standing under pushes, then walking.

Source: [sources: humanoid] (PPO with an adaptive learning rate from
1e-5, entropy 0.001, gamma 0.994, lambda 0.9, 2 epochs, 4 minibatches, actor
[512, 256, 128], critic [768, 256, 128]: :func:`source_ppo_config`). Chapter 09 and
``benchmarks/humanoid_agents.py`` use these rows.

**Standing** is trained *under pushes* (:data:`TRAIN_PUSHES`): the zero action already
is the PD stand, which stands unperturbed, so an unpushed standing task teaches nothing.
The evaluation pushes (:data:`EVAL_PUSHES`, 100 N for 0.1 s every 2 s) are the smallest
of ``benchmarks/humanoid_baselines.py``'s table that the PD stand fails (it survives 20%
of 10 s episodes); training pushes are 20% harder, so the evaluation is inside the range
the policy saw.

**Walking** (:func:`walk_row`) starts from the source's reward curriculum (standing share 0.8,
lowered to 0.2) and adds what ``benchmarks/humanoid_walk.py`` found it needs: a velocity term
that pays from a standstill (linear kernel) and a helping hand (``AssistForce``) that pushes the
robot forward while it is slower than its command and is gone at half of training. The kept
policy is the run's best on validation seeds, tested on others; SAC and TD3 get the same env.

Two choices beyond the source, both for the shared 2-core machine: ``log_std_init = -1``
(action std 0.37: at std 1 the robot falls within 1.4 s and the first rollouts are all
falls, see ``benchmarks/results/humanoid_stand_ppo_probe.json``) and the rollout size (4 envs x 512
steps; the source gives none).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

from course_lib.agents import PPOConfig, SACConfig, SILConfig, TD3Config
from course_lib.envs.humanoid_gait import AssistForce, GaitClock
from course_lib.envs.humanoid_rewards import RewardConfig
from course_lib.envs.wrappers import (
    ActionRatePenalty,
    DiscretizeAction,
    ProgressCurriculum,
    RandomizationConfig,
    domain_randomized,
)
from course_lib.experiments import Experiment, discretised_dqn_config, register
from course_lib.experiments.protocol import WALK_COMMAND, Protocol

STAND_ID = "course_lib/HumanoidStand-v0"
WALK_ID = "course_lib/HumanoidWalk-v0"

# The sim-to-real variants of the standing row (chapter 10, benchmarks/sim_to_real.py): the
# source's randomisation recipe (001, 7.5; the env's own pushes stay on, so push_force 0 here),
# and an action-rate penalty (001, 7.3). RATE_PENALTY is the course's choice: exploration
# noise alone (std 0.37 on 18 joints) costs about 0.25 per step, a quarter of a standing reward.
RANDOMIZATION = RandomizationConfig(push_force=0.0)
RATE_PENALTY = 0.05

# Walking (benchmarks/humanoid_walk.py measured each choice, one run per variant):
# - the reward: a linear ("tent") velocity kernel of slope 1 per m/s, so that every cm/s from a standstill
#   pays the same (a gaussian of sigma 0.25 gives a robot at rest 2% of the term and almost no slope),
#   the velocity scale 2 (57% of the walking group), and the curriculum from the source's 80% standing
#   share down to 20%;
# - a helping hand (AssistForce): up to 50 N forward on the torso while the robot is slower than its
#   command, withdrawn linearly and gone at half of training. Without it, every run stood still
#   (0.1 m/s or less); the reward alone does not pay the way through the first stumbles.
WALK_REWARD = dict(velocity_kernel="linear", velocity_sigma=1.0, forward_velocity=2.0, stand_weight_end=0.2)
WALK_CLOCK = None  # GaitClock settings of the walking row (None: no clock; the clock probes did not help)
WALK_ASSIST = dict(force=50.0, fade=0.5)  # AssistForce settings of the walking row
WALK_STEPS = 3_000_000
# The walking PPO row's checkpoints, each judged on validation episodes (30 rounds over its 3M steps): its
# policy swings along training (the last policy walked 0.19 m/s, the kept one 0.65, in
# benchmarks/results/humanoid_walk_assist50_fade05_3M.json).
WALK_CHECKPOINT_EVERY = 100_000
# SAC and TD3 walk in their standing rows' shapes (a gradient step every 2 env steps); the budgets are what
# one 2-core session trains, one run per core
SAC_WALK_STEPS = 500_000
TD3_WALK_STEPS = 700_000
NUM_ENVS = 4

# Pushes while training standing and while evaluating it (see the module docstring).
TRAIN_PUSHES = dict(push_interval_s=2.0, push_force=120.0, push_duration_s=0.1)
EVAL_PUSHES = dict(push_interval_s=2.0, push_force=100.0, push_duration_s=0.1)


# The source's PPO settings ([sources: humanoid]): "learning rate 1e-5 (adaptive)", entropy 0.001, gamma
# 0.994, lambda 0.9, 2 epochs, 4 minibatches, actor [512, 256, 128], critic [768, 256, 128]. The source
# gives no activation; ELU is our choice.
SOURCE_PPO: dict[str, Any] = dict(
    learning_rate=1e-5,
    lr_schedule="adaptive",
    entropy_coef=0.001,
    gamma=0.994,
    gae_lambda=0.9,
    num_epochs=2,
    num_minibatches=4,
    actor_hidden=(512, 256, 128),
    critic_hidden=(768, 256, 128),
    activation="elu",
)


def source_ppo_config(**overrides: Any) -> PPOConfig:
    """The source's PPO settings (:data:`SOURCE_PPO`), everything else PPO's defaults."""
    return PPOConfig(**{**SOURCE_PPO, **overrides})


def _ppo(**overrides: Any) -> PPOConfig:
    """The humanoid PPO rows' config: the source's settings, log_std_init -1, 4 envs x 512 steps."""
    base = dict(seed=0, num_envs=NUM_ENVS, n_steps=512, log_std_init=-1.0, normalize_obs=True, torch_threads=1)
    return source_ppo_config(**{**base, **overrides})


def walk_row(
    reward: dict | None = None,
    total_steps: int = WALK_STEPS,
    task: str = "walk",
    notes: str = "",
    assist: dict | None = None,
    clock: dict | None = None,
    algo: str = "ppo",
    config: Any = None,
) -> Experiment:
    """A walking row (by default PPO's; or a variant for ``benchmarks/humanoid_walk.py``): the
    curriculum runs over the whole of ``total_steps``; ``assist``: the ``AssistForce`` settings
    (``{}``: no helping hand); ``clock``: the ``GaitClock`` settings (``{}``: no clock); None takes
    the row's (WALK_ASSIST, WALK_CLOCK)."""
    config = _ppo() if config is None else config
    num_envs = getattr(config, "num_envs", 1)
    assist = WALK_ASSIST if assist is None else assist
    clock = WALK_CLOCK if clock is None else clock
    wrappers: tuple[functools.partial, ...] = (functools.partial(AssistForce, **assist),) if assist else ()
    wrappers += (functools.partial(GaitClock, **clock),) if clock else ()
    return Experiment(
        robot="humanoid",
        algo=algo,
        task=task,
        env_id=WALK_ID,
        config=config,
        total_steps=total_steps,
        env_kwargs=dict(reward=RewardConfig(**(WALK_REWARD if reward is None else reward))),
        wrappers=wrappers + (functools.partial(ProgressCurriculum, steps=max(1, total_steps // num_envs)),),
        notes=notes
        or "The source's PPO settings, the standing share 0.8 -> 0.2, a linear velocity kernel, a 50 N hand gone at "
        "half of the run. Record: benchmarks/results/humanoid_walk_assist50_fade05_3M.json",
    )


def humanoid_rows() -> list[Experiment]:
    off_policy = dict(
        seed=0,
        hidden=(256, 256),
        batch_size=128,
        buffer_size=300_000,
        learning_starts=2000,
        torch_threads=1,
        normalize_obs=True,
    )
    # the standing SAC row's shape, TD3's after it: batch 256, a gradient step every 2 env steps, 5000 random steps
    stand_shape: dict[str, Any] = {
        **off_policy,
        "batch_size": 256,
        "learning_starts": 5000,
        "learning_rate": 3e-4,
        "train_freq": 2,
    }
    return [
        Experiment(
            robot="humanoid",
            algo="ppo",
            task="stand",
            env_id=STAND_ID,
            env_kwargs=dict(TRAIN_PUSHES),
            config=_ppo(),
            total_steps=400_000,
            notes="The source's PPO settings, log_std_init -1, 4 envs x 512 steps, trained under 120 N pushes. "
            "Record: benchmarks/results/matrix_seeds_humanoid_ppo_stand.json",
        ),
        Experiment(
            robot="humanoid",
            algo="ppo",
            task="stand_dr",
            env_id=STAND_ID,
            env_kwargs=dict(TRAIN_PUSHES),
            wrappers=(functools.partial(domain_randomized, config=RANDOMIZATION, push_body="torso"),),
            config=_ppo(),
            total_steps=400_000,
            notes="The standing row under domain randomisation (RANDOMIZATION; [sources: parallel robots], 7.5). "
            "Record: benchmarks/results/sim_to_real.json",
        ),
        Experiment(
            robot="humanoid",
            algo="ppo",
            task="stand_smooth",
            env_id=STAND_ID,
            env_kwargs=dict(TRAIN_PUSHES),
            wrappers=(functools.partial(ActionRatePenalty, weight=RATE_PENALTY),),
            config=_ppo(),
            total_steps=400_000,
            notes="The standing row with an action-rate penalty (RATE_PENALTY; [sources: parallel robots], 7.3). "
            "Record: benchmarks/results/sim_to_real.json",
        ),
        Experiment(
            robot="humanoid",
            algo="ppo_sil",
            task="stand",
            env_id=STAND_ID,
            env_kwargs=dict(TRAIN_PUSHES),
            config=_ppo(sil=SILConfig.start_only(imitate_std=False)),
            total_steps=400_000,
            notes="The standing PPO row plus the source's SIL for the first quarter of training, the mean imitated. "
            "Record: benchmarks/results/matrix_train.json",
        ),
        dataclasses.replace(
            walk_row(),
            checkpoint_every=WALK_CHECKPOINT_EVERY,
            protocol=dataclasses.replace(WALK_PROTOCOL, validations=WALK_STEPS // WALK_CHECKPOINT_EVERY),
        ),
        walk_row(
            algo="ppo_sil",
            config=_ppo(sil=SILConfig.start_only(imitate_std=False)),
            notes="The walking PPO row plus the source's SIL for the first quarter of training, the mean imitated. "
            "Record: benchmarks/results/matrix_train.json",
        ),
        Experiment(
            robot="humanoid",
            algo="sac",
            task="stand",
            env_id=STAND_ID,
            env_kwargs=dict(TRAIN_PUSHES),
            # a gradient step every 2 env steps, at the SAC paper's batch of 256: half the updates per env step,
            # so four times the first row's steps fit the session; the temperature starts at 0.1 (autotuned from
            # there) rather than 1, so that a short run spends less of itself on near-random actions
            config=SACConfig(**stand_shape, gamma=0.99, alpha=0.1),
            total_steps=200_000,
            notes="SAC, [256, 256], batch 256, a gradient step every 2 env steps, the temperature from 0.1. "
            "Record: benchmarks/results/matrix_train_humanoid_sac_stand.json",
        ),
        Experiment(
            robot="humanoid",
            algo="td3",
            task="stand",
            env_id=STAND_ID,
            env_kwargs=dict(TRAIN_PUSHES),
            # the standing SAC row's shape, plus a penalty on the actor's squared action: without it TD3's
            # deterministic actor goes bang-bang on the 18 joints (most components at the bounds) and topples
            config=TD3Config(**stand_shape, exploration_noise=0.1, action_penalty=1.0),
            total_steps=200_000,
            notes="TD3 in the standing SAC row's shape, a penalty on its squared action against bang-bang joints. "
            "Record: benchmarks/results/matrix_train_humanoid_td3_penalty.json",
        ),
        walk_row(
            algo="sac",
            total_steps=SAC_WALK_STEPS,
            config=SACConfig(**stand_shape, gamma=0.99, alpha=0.1),
            notes="The standing SAC row's settings on the walking row's reward, curriculum and hand, in 500k steps. "
            "Record: benchmarks/results/matrix_train_humanoid_sac_walk.json",
        ),
        walk_row(
            algo="td3",
            total_steps=TD3_WALK_STEPS,
            # a penalty on the actor's pre-tanh output (it kept underwater TD3's tanh off its flat ends) rather than
            # the standing row's on its action, which also pulls every joint toward the PD stand's zero action,
            # the action a gait has to leave
            config=TD3Config(**stand_shape, exploration_noise=0.1, preactivation_penalty=1e-3),
            notes="The standing TD3 row's shape, a penalty on its pre-tanh output, on the walking env, in 700k steps. "
            "Record: benchmarks/results/matrix_train_humanoid_td3_walk_preact.json",
        ),
        Experiment(
            robot="humanoid",
            algo="dqn",
            task="stand",
            env_id=STAND_ID,
            env_kwargs=dict(TRAIN_PUSHES),
            wrappers=(functools.partial(DiscretizeAction, bins=3, mode="axes"),),
            config=discretised_dqn_config(),
            total_steps=150_000,
            notes="DQN on 37 actions that move one joint at a time: a poor fit for 18 joints (the allowed miss). "
            "Record: benchmarks/results/matrix_train_humanoid_dqn_stand.json",
        ),
        Experiment(
            robot="humanoid",
            algo="dqn",
            task="stand_branches",
            env_id=STAND_ID,
            env_kwargs=dict(TRAIN_PUSHES),
            wrappers=(functools.partial(DiscretizeAction, bins=3, mode="branches"),),
            config=discretised_dqn_config(),
            total_steps=150_000,
            notes="The standing DQN row with a branching head: each of the 18 joints its own -0.25, 0 or +0.25 rad. "
            "Record: benchmarks/results/matrix_train_humanoid_dqn_branches.json",
        ),
    ]


# Standing is judged under the evaluation pushes (EVAL_PUSHES), walking without the helping hand at a
# 0.5 m/s command: the mean speed over the 10 s, and the share of episodes upright all the way.
STAND_PROTOCOL = Protocol(
    figure="survived",
    aim=0.95,
    seed_aim=0.85,
    eval_env_kwargs=EVAL_PUSHES,
    text="at least 95% survive 10 s with 100 N pushes every 2 s (every seed 85%)",
)
WALK_PROTOCOL = Protocol(
    figure="mean_speed",
    unit=" m/s",
    aim=0.3,
    seed_aim=0.2,
    upright_aim=0.9,
    upright_seed_aim=0.75,
    training_only=(AssistForce,),
    text=f"at least 0.3 m/s at a {WALK_COMMAND} m/s command, upright all 10 s in 90% of episodes "
    "(every seed 0.2 m/s, 75%)",
)


def protocol_of_task(task: str | None) -> Protocol:
    return WALK_PROTOCOL if task is not None and task.startswith("walk") else STAND_PROTOCOL


for _row in humanoid_rows():
    register(dataclasses.replace(_row, protocol=_row.protocol or protocol_of_task(_row.task)))
