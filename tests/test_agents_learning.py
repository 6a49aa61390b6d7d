"""Learning tests: each agent reaches a return on a gymnasium classic task within a budget.

"Reaches" means: a deterministic evaluation of the current policy (10 episodes, env seeds
1000..1009), run every ``every`` steps during training, gets the threshold at least once
before the budget is spent. Training stops as soon as it does, which keeps these tests short.

- PPO, CartPole-v1: 475 within 100k steps (rl-baselines3-zoo's tuned hyper-parameters);
- DQN, CartPole-v1: 400 within 50k steps (DQNConfig's defaults, the zoo's values);
- SAC and TD3, Pendulum-v1: -250 within 20k steps (zoo learning rate 1e-3, and TD3's gamma
  0.98; hidden layers of 64 instead of 256 to keep the test fast on 2 cores).
"""

import gymnasium as gym
import numpy as np
import pytest

from course_lib.agents import DQN, PPO, SAC, TD3, DQNConfig, PPOConfig, SACConfig, TD3Config

pytestmark = pytest.mark.slow


def evaluate(policy, env_id, episodes=10, seed=1000):
    env = gym.make(env_id)
    returns = []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        total, done = 0.0, False
        while not done:
            obs, r, terminated, truncated, _ = env.step(policy.act(obs, deterministic=True))
            total, done = total + r, terminated or truncated
        returns.append(total)
    return float(np.mean(returns))


def reaches(agent, env_id, threshold, budget, every):
    """Train until an evaluation reaches ``threshold`` or ``budget`` steps; return the evaluations."""
    evals, last = [], [0]

    def check(a):
        if a.step - last[0] >= every or a.step >= budget:
            last[0] = a.step
            evals.append((a.step, evaluate(a.policy(), env_id)))
            return evals[-1][1] < threshold  # False stops training

    agent.learn(budget, callback=check, progress=False)
    return evals


def test_ppo_cartpole_475_within_100k():
    agent = PPO(
        "CartPole-v1",
        PPOConfig(
            num_envs=8,
            n_steps=32,
            num_minibatches=1,
            num_epochs=20,
            gamma=0.98,
            gae_lambda=0.8,
            learning_rate=1e-3,
            lr_schedule="linear",
            anneal_clip=True,
        ),
    )
    evals = reaches(agent, "CartPole-v1", 475, 100_000, every=10_000)
    assert max(r for _, r in evals) >= 475, evals


def test_dqn_cartpole_400_within_50k():
    evals = reaches(DQN("CartPole-v1", DQNConfig()), "CartPole-v1", 400, 50_000, every=5_000)
    assert max(r for _, r in evals) >= 400, evals


def test_sac_pendulum_minus_250_within_20k():
    agent = SAC("Pendulum-v1", SACConfig(hidden=(64, 64), learning_rate=1e-3))
    evals = reaches(agent, "Pendulum-v1", -250, 20_000, every=1_000)
    assert max(r for _, r in evals) >= -250, evals


def test_td3_pendulum_minus_250_within_20k():
    agent = TD3("Pendulum-v1", TD3Config(hidden=(64, 64), gamma=0.98, learning_starts=1000))
    evals = reaches(agent, "Pendulum-v1", -250, 20_000, every=1_000)
    assert max(r for _, r in evals) >= -250, evals


def test_dqn_with_3_step_returns_cartpole_400_within_50k():
    evals = reaches(DQN("CartPole-v1", DQNConfig(n_step=3)), "CartPole-v1", 400, 50_000, every=5_000)
    assert max(r for _, r in evals) >= 400, evals
