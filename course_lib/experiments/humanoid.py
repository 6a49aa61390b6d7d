"""The humanoid rows of the experiment matrix: standing under pushes, then walking.

Source: [sources: humanoid] (PPO with an adaptive learning rate from
1e-5, entropy 0.001, gamma 0.994, lambda 0.9, 2 epochs, 4 minibatches, actor
[512, 256, 128], critic [768, 256, 128]: :meth:`PPOConfig.humanoid`). Chapter 09 and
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
falls, see ``benchmarks/humanoid_stand_ppo_probe.py``) and the rollout size (4 envs x 512
steps; the source gives none).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

from course_lib.agents import PPOConfig, SACConfig, SILConfig, TD3Config
from course_lib.envs.humanoid_rewards import RewardConfig
from course_lib.envs.wrappers import (
    ActionRatePenalty,
    AssistForce,
    GaitClock,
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
# SAC and TD3 walk in their standing rows' shapes (a gradient step every 2 env steps); the budgets are what
# one 2-core session trains, one run per core
SAC_WALK_STEPS = 500_000
TD3_WALK_STEPS = 700_000
NUM_ENVS = 4

# Pushes while training standing and while evaluating it (see the module docstring).
TRAIN_PUSHES = dict(push_interval_s=2.0, push_force=120.0, push_duration_s=0.1)
EVAL_PUSHES = dict(push_interval_s=2.0, push_force=100.0, push_duration_s=0.1)


def _ppo(**overrides) -> PPOConfig:
    return PPOConfig.humanoid(
        seed=0, num_envs=NUM_ENVS, n_steps=512, log_std_init=-1.0, normalize_obs=True, torch_threads=1, **overrides
    )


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
    wrappers = (functools.partial(AssistForce, **assist),) if assist else ()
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
        or "Source PPO settings; the standing share falls from 0.8 (source) to 0.2 over the run "
        "(ProgressCurriculum); linear velocity kernel, velocity scale 2 (WALK_REWARD); a helping hand "
        "of up to 50 N, gone at half of the run (WALK_ASSIST). The course's checkpoint is the run's "
        "best policy on validation seeds: train it with `python benchmarks/humanoid_walk.py row`; "
        "`python -m course_lib train` keeps the last policy, which walked less in our run.",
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
    stand_shape = {**off_policy, "batch_size": 256, "learning_starts": 5000, "learning_rate": 3e-4, "train_freq": 2}
    return [
        Experiment(
            robot="humanoid",
            algo="ppo",
            task="stand",
            env_id=STAND_ID,
            env_kwargs=dict(TRAIN_PUSHES),
            config=_ppo(),
            total_steps=400_000,
            notes="Source PPO settings (PPOConfig.humanoid) with log_std_init -1, 4 envs x 512 steps, observation "
            "normalisation; trained under 120 N pushes every 2 s, evaluated under 100 N (EVAL_PUSHES). 3 seeds "
            "(benchmarks/matrix_train.py, matrix_train_humanoid_ppo_stand.json): 1.00 / 1.00 / 0.86 of 100 held-out "
            "episodes survive; the checkpoint is seed 0's, chosen on 100 validation episodes (1.00 / 1.00 / 0.90).",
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
            notes="The standing row trained under domain randomisation ([sources: parallel robots], 7.5): masses and inertias "
            "+-20%, friction x0.7-1.3, sensor noise 0.01, actuator delay 1-3 steps, plus the pushes.",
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
            notes=f"The standing row with an action-rate penalty ([sources: parallel robots], 7.3), weight {RATE_PENALTY}.",
        ),
        Experiment(
            robot="humanoid",
            algo="ppo_sil",
            task="stand",
            env_id=STAND_ID,
            env_kwargs=dict(TRAIN_PUSHES),
            config=_ppo(sil=SILConfig.start_only(imitate_std=False)),
            total_steps=400_000,
            notes="The standing PPO row plus self-imitation with the mobile robot's recipe: the source's SIL "
            "settings ([sources: mobile robot], 3.3) for the first quarter of training, its weight 1 -> 0, the mean "
            "imitated and the std left to PPO (SILConfig.start_only(imitate_std=False); chapter 06, section 8).",
        ),
        walk_row(),
        walk_row(
            algo="ppo_sil",
            config=_ppo(sil=SILConfig.start_only(imitate_std=False)),
            notes="The walking PPO row plus self-imitation with the mobile robot's recipe: the source's SIL settings "
            "([sources: mobile robot], 3.3) for the first quarter of the run, its weight 1 -> 0, the mean imitated "
            "and the std left to PPO (SILConfig.start_only(imitate_std=False); chapter 06, section 8). Its "
            "checkpoint is a training seed's final policy (benchmarks/matrix_train.py), the seed chosen on "
            "validation seeds (benchmarks/promote_on_validation.py).",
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
            notes="SAC, [256, 256], batch 256, a gradient step every 2 env steps, the temperature autotuned from 0.1, "
            "5000 random steps first; 200k steps. 3 seeds (benchmarks/matrix_train.py): final policies 0.99 / 0.81 / "
            "1.00 survive 100 held-out pushed episodes; the checkpoint is seed 0, chosen on 100 validation episodes "
            "(0.99 / 0.74 / 0.97; benchmarks/promote_on_validation.py). The first row (SAC defaults, one step per "
            "step at batch 128, 50k steps) survived 0% of the held-out pushes.",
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
            notes="TD3 in the standing SAC row's shape (batch 256, a gradient step every 2 env steps, 5000 random "
            "steps first, lr 3e-4) with a penalty of weight 1 on the actor's mean squared action "
            "(TD3Config.action_penalty); 200k steps. 3 seeds (benchmarks/matrix_train.py): final policies 0.98 / "
            "0.74 / 1.00 survive 100 held-out pushed episodes; the checkpoint is seed 2, chosen on 100 validation "
            "episodes (0.98 / 0.64 / 1.00; benchmarks/promote_on_validation.py). Why the penalty: without it (the "
            "same shape, 3 seeds, stopped at 120k steps) the training episodes stayed at 43-110 steps per 10k "
            "(humanoid_td3_stand_training.json) and the deterministic actor pushed 88-94% of its action components "
            "to the bounds (SAC's 10-15%, humanoid_td3_saturation.json), a bang-bang policy that topples the "
            "robot; 40k-step probes (seed 0) put the weight at 1: at 0.1 the actor still saturates, at 10 and 100 "
            "it is pressed to the PD stand's own action (humanoid_td3_penalty_small_sweep.json, "
            "humanoid_td3_penalty_sweep.json). With it the final actors put 0-1.4% of their components at the "
            "bounds (humanoid_td3_penalty_saturation.json). The first row (TD3 paper defaults, 5e4 steps) "
            "survived 0% of the held-out pushes.",
        ),
        walk_row(
            algo="sac",
            total_steps=SAC_WALK_STEPS,
            config=SACConfig(**stand_shape, gamma=0.99, alpha=0.1),
            notes="The standing SAC row's settings (batch 256, a gradient step every 2 env steps, the temperature "
            "autotuned from 0.1, 5000 random steps first) on the walking row's reward, curriculum and helping hand, "
            "compressed into 500k steps, then trained on to 700k with the curriculum at its end (no hand, standing "
            "share 0.2; benchmarks/matrix_train.py --steps 700000 resuming the 500k run). One seed, 116 min in all: its "
            "final policies walk 0.072 m/s (500k, matrix_train_humanoid_sac_walk_500k.json) and 0.052 m/s (700k, "
            "matrix_train_humanoid_sac_walk_700k.json) on 100 held-out episodes. Along training the policy swings "
            "(-0.22 to 0.35 m/s on 100 validation episodes, every 50k steps, then every 20k after 500k); the one kept "
            "there, after 580k steps (0.347), walks 0.301 m/s on the held-out episodes (aim 0.3: met, barely). A second "
            "seed (seed 1, trained straight to 700k steps, the same schedule: the curriculum's length is the row's 500k; "
            "matrix_train_humanoid_sac_walk_s1.json, 99 min): its final policy walks 0.330 m/s on 100 held-out "
            "episodes (0.265 on validation), its snapshots swing from -0.16 to 0.30 m/s on validation, and its best "
            "there is after 575k steps (0.301). A third seed (seed 2, 375k steps in one session, resumed from its "
            "checkpoint to 700k in the next; matrix_train_humanoid_sac_walk_s2.json, 44 min for the resumed part) "
            "ends standing still (-0.003 m/s held-out, 0.011 on validation); its snapshots swing from -0.23 to 0.33 m/s "
            "on validation, its best there after 300k steps (0.330). Final policies over the 3 seeds: 0.052 / 0.330 / "
            "-0.003 m/s (mean 0.126, matrix_train_humanoid_sac_walk.json). Over the 3 seeds the policy kept on "
            "validation stays seed 0's after 580k steps (validation_humanoid_sac_walk.json). benchmarks/walking_hand.py "
            "(humanoid_sac_walk_hand.json) shows each policy alone and with the hand. The first walking row (SAC "
            "defaults, one step per step at batch 128, 5e4 steps: the settings that also failed standing) walked "
            "0.025 m/s.",
        ),
        walk_row(
            algo="td3",
            total_steps=TD3_WALK_STEPS,
            # a penalty on the actor's pre-tanh output (it kept underwater TD3's tanh off its flat ends) rather than
            # the standing row's on its action, which also pulls every joint toward the PD stand's zero action,
            # the action a gait has to leave
            config=TD3Config(**stand_shape, exploration_noise=0.1, preactivation_penalty=1e-3),
            notes="The standing TD3 row's shape (batch 256, a gradient step every 2 env steps, 5000 random steps first, lr "
            "3e-4) with a penalty of weight 1e-3 on the actor's squared pre-tanh output "
            "(TD3Config.preactivation_penalty, what kept underwater TD3's tanh on its slope) in place of the standing"
            " row's penalty on the squared action, on the walking row's reward, curriculum and helping hand, "
            "compressed into 700k steps. 3 seeds (benchmarks/matrix_train.py, "
            "matrix_train_humanoid_td3_walk_preact.json; 46 min for seed 0, 64 and 67 min for seeds 1 and 2, two "
            "runs at a time): final policies 0.043 / 0.116 / 0.114 m/s on 100 held-out episodes (mean 0.091). On 100 "
            "validation episodes seed 0's snapshots (every 70k steps) stay between -0.02 and 0.14 m/s up to 560k "
            "steps, reach 0.34 at 630k and are back at 0.05 at the end; seed 1's never pass 0.19 (after 280k), seed "
            "2's 0.15 (its final policy). The one kept over the 3 seeds, seed 0's after 630k steps, moves"
            " 0.307 m/s on the held-out episodes (aim 0.3: met on the figure, distance over 10 s) but stays up only "
            "4.0 s of 10 on average and walks no episode: a fast stride that falls (validation_humanoid_td3_walk.json; "
            "benchmarks/walking_hand.py, humanoid_td3_walk_preact_hand.json). With 3-step returns added (n_step=3, what "
            "made TD3 learn on the mobile robot and underwater; 2 seeds, 7e5 steps, matrix_train_humanoid_td3_walk_nstep_s0"
            ".json and _s1.json) the final policies move 0.083 and 0.124 m/s held-out and no snapshot passes 0.11 m/s on "
            "validation (validation_humanoid_td3_walk_nstep.json): no better, so the row keeps one-step returns. The "
            "row before it, with the standing "
            "row's action penalty (weight 1): final policy 0.053 m/s, every snapshot between -0.05 and 0.06 m/s on "
            "validation (matrix_train_humanoid_td3_walk.json, validation_humanoid_td3_walk_action_penalty.json); with"
            " the hand its policies moved 0.50 m/s, alone they stood (humanoid_td3_walk_hand.json). The first walking"
            " row (TD3 paper defaults, 5e4 steps) moved 0.068 m/s on 100 held-out episodes by falling forward (up 1.1"
            " s of 10).",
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
            notes="DQN through DiscretizeAction(bins=3, mode='axes'): 37 actions that move one joint at a time by "
            "+-0.25 rad; a poor fit for 18 joints that must move together, shown by measured runs: 0% survive the "
            "evaluation pushes after 50k steps, 22% after 150k (matrix_train_humanoid_dqn_menu_150k.json), about "
            "what the PD stand alone does (26% of the same held-out episodes, humanoid_agents.json). 3 seeds "
            "(benchmarks/matrix_train.py, matrix_train_humanoid_dqn_stand.json, 2 min a seed): 22% / 27% / 0% "
            "(seed 0 reproduces the first run); the checkpoint is the seed chosen on 100 validation episodes "
            "(validation_humanoid_dqn_stand.json).",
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
            notes="The standing DQN row with a branching Q-head (BranchingQNetwork) instead of the 37-action menu: "
            "DiscretizeAction(bins=3, mode='branches') gives each of the 18 joints its own choice of -0.25, 0 or "
            "+0.25 rad at every step (3^18, about 3.9 x 10^8, combinations, which no flat Q-head can list), one "
            "dueling head per joint; every other setting is the standing DQN row's. Measured at 150k steps, seed 0 "
            "(matrix_train_humanoid_dqn_branches.json): 0% survive the evaluation pushes, against the menu's 22%; "
            "likely because exploring every joint at once at random topples the robot, where the menu nudges one.",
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
