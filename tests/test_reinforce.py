"""REINFORCE with a value baseline: the reward-to-go, the loss's gradient by hand, and that it learns."""

import math

import numpy as np
import pytest
import torch

from course_lib.agents.reinforce import REINFORCE, REINFORCEConfig, reinforce_loss, reward_to_go


def test_reward_to_go_by_hand():
    # G_2 = 3, G_1 = 2 + 0.5 * 3 = 3.5, G_0 = 1 + 0.5 * 3.5 = 2.75
    assert np.allclose(reward_to_go([1.0, 2.0, 3.0], 0.5), [2.75, 3.5, 3.0])
    # a time-limit cut bootstraps the value after the last step: G_1 = 1 + 0.5 * 4
    assert np.allclose(reward_to_go([0.0, 1.0], 0.5, last_value=4.0), [1.5, 3.0])


def test_loss_gradient_equals_the_hand_computation():
    """Two steps, a softmax policy over 2 actions with logits theta (no state):
    d/dtheta log pi(a) = onehot(a) - pi, so the loss -1/2 sum_t log pi(a_t) (G_t - b_t) has gradient
    -1/2 sum_t (onehot(a_t) - pi) (G_t - b_t)."""
    theta = torch.tensor([0.0, math.log(3.0)], requires_grad=True)  # pi = (1/4, 3/4)
    log_pi = torch.log_softmax(theta, -1)
    actions = torch.tensor([0, 1])
    returns, baselines = torch.tensor([2.0, 1.0]), torch.tensor([1.0, 3.0], requires_grad=True)
    loss = reinforce_loss(log_pi[actions], returns, baselines)
    loss.backward()
    # step 0: a = 0, G - b = 1: (1 - 1/4, 0 - 3/4) * 1; step 1: a = 1, G - b = -2: (0 - 1/4, 1 - 3/4) * -2
    expected = -0.5 * (np.array([0.75, -0.75]) * 1.0 + np.array([-0.25, 0.25]) * -2.0)
    assert np.allclose(theta.grad.numpy(), expected), theta.grad
    assert np.allclose(expected, [-0.625, 0.625])
    assert baselines.grad is None, "the baseline must not be trained through the policy loss"
    # the loss value: -1/2 (log(1/4) * 1 + log(3/4) * -2)
    assert math.isclose(loss.item(), -0.5 * (math.log(0.25) - 2 * math.log(0.75)), rel_tol=1e-6)


def test_without_baseline_the_weights_are_the_returns():
    log_pi = torch.log(torch.tensor([0.5, 0.25]))
    assert math.isclose(
        reinforce_loss(log_pi, torch.tensor([1.0, 2.0])).item(), -(math.log(0.5) + 2 * math.log(0.25)) / 2, rel_tol=1e-6
    )


def test_config_names_the_bad_field():
    with pytest.raises(ValueError, match="num_envs"):
        REINFORCEConfig(num_envs=2)
    with pytest.raises(ValueError, match="episodes_per_update"):
        REINFORCEConfig(episodes_per_update=0)


def test_same_seed_same_log():
    logs = []
    for _ in range(2):
        agent = REINFORCE("CartPole-v1", REINFORCEConfig(seed=3, episodes_per_update=2))
        logs.append(agent.learn(300, progress=False).returns)
    assert len(logs[0]) > 0 and np.array_equal(logs[0], logs[1])


def test_one_update_moves_the_policy_and_fits_the_baseline():
    agent = REINFORCE("CartPole-v1", REINFORCEConfig(seed=0, episodes_per_update=2))
    before = [p.detach().clone() for p in agent.actor.parameters()]
    agent.learn(1, progress=False)  # one iteration: two whole episodes, one step on each network
    assert agent.step == sum(agent.log.episodes["length"]) and len(agent.log) == 2
    assert any(not torch.equal(a, b) for a, b in zip(before, agent.actor.parameters(), strict=True))
    assert set(agent.log.losses) == {"policy_loss", "value_loss"}


@pytest.mark.slow
def test_learns_cartpole():
    """20k steps take ~10-15 s on one core; seeds 0-2 reached a recent return of 145-216 (random play: ~22)."""
    agent = REINFORCE("CartPole-v1", REINFORCEConfig(seed=0))
    log = agent.learn(20_000, progress=False)
    assert log.recent_return(20) > 100, log.recent_return(20)


def test_a_saved_agent_loads_as_a_policy(tmp_path):
    from course_lib.agents import load_policy

    agent = REINFORCE("CartPole-v1", REINFORCEConfig(seed=0, episodes_per_update=1))
    agent.learn(1, progress=False)
    agent.save(tmp_path / "r.pt")
    obs = np.zeros(4, np.float32)
    assert load_policy(tmp_path / "r.pt").act(obs, deterministic=True) == agent.act(obs, deterministic=True)
