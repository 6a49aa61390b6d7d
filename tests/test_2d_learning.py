"""The 2-D robots' experiment rows (chapters 04-06): the source presets, the reward scaling,
the manual-control score, and a small learning run that must beat doing nothing."""

import gymnasium as gym
import numpy as np
import pytest

import course_lib
from course_lib import experiments
from course_lib.agents import PPO
from course_lib.experiments import underwater


def test_underwater_rows_are_registered_with_the_source_presets():
    ppo = experiments.get("underwater", "ppo").config
    assert (ppo.learning_rate, ppo.critic_learning_rate, ppo.gamma, ppo.clip_coef) == (3e-4, 1e-3, 0.99, 0.2)
    source = experiments.get("underwater", "dqn", "source").config
    assert (source.learning_rate, source.gamma, source.epsilon_start) == (0.002, 0.9, 0.9)
    tuned = experiments.get("underwater", "dqn").config
    assert tuned.gamma == 0.99 and tuned.double_dqn
    # the "fix" row differs from the source preset in gamma only
    fix = experiments.get("underwater", "dqn", "source_gamma").config
    assert fix.gamma == 0.99 and fix.learning_rate == source.learning_rate and fix.epsilon_start == 0.9
    assert experiments.get("underwater", "ppo_sil").config.sil is not None


def test_scale_reward_multiplies_every_reward_and_rejects_bad_scales():
    from course_lib.envs.wrappers import ScaleReward

    raw, scaled = gym.make(underwater.ENV_ID), ScaleReward(gym.make(underwater.ENV_ID), 0.01)
    raw.reset(seed=3), scaled.reset(seed=3)
    for a in (2, 0, 1, 3, 2):
        r1, r2 = raw.step(a)[1], scaled.step(a)[1]
        assert r2 == pytest.approx(0.01 * r1)
    with pytest.raises(ValueError, match="positive"):
        ScaleReward(gym.make(underwater.ENV_ID), 0.0)


def test_manual_scoreboard_counts_finished_episodes():
    from course_lib.controllers.manual import manual_scoreboard

    env = gym.make(underwater.ENV_ID, render_mode="rgb_array")
    panel = manual_scoreboard(env, seed=0, show=False)
    while not panel.done:  # no keys pressed: free fall, a crash on the seabed
        panel.tick()
    panel.tick()  # ticks after the end count nothing
    assert panel.summary()["episodes"] == 1
    assert panel.scores[0]["crashed"] and panel.summary()["success_rate"] == 0.0
    assert "your score" in panel.status.value


def test_ppo_row_learns_to_beat_free_fall_in_a_small_budget():
    exp = experiments.get("underwater", "ppo")
    agent = PPO(exp.make_env, exp.config)
    agent.learn(40_960, progress=False)
    env = gym.make(underwater.ENV_ID)
    # the sampled policy (PPO acts by sampling; early on its argmax is often just "do nothing")
    trained = course_lib.evaluate(agent.policy(), env, episodes=10, seed=1000, progress=False, deterministic=False)
    fall = course_lib.evaluate(lambda obs: 0, env, episodes=10, seed=1000, progress=False)
    assert trained.mean_return > fall.mean_return + 100, (trained.mean_return, fall.mean_return)
    assert np.isfinite(trained.mean_return)
