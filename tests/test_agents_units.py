"""Unit tests of the agents' pieces against hand-computed cases (fast, no training)."""

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest
import torch

from course_lib.agents.buffers import NStepReturns, ReplayBuffer, RolloutBuffer, SILBuffer, compute_gae
from course_lib.agents.networks import (
    CategoricalPolicy,
    GaussianPolicy,
    SquashedGaussianPolicy,
    TanhGaussianPolicy,
    adam,
    mlp,
    polyak_update,
    squashed_log_prob,
)
from course_lib.agents.normalizers import RunningMeanStd
from course_lib.agents.policy import ActionMap
from course_lib.agents.ppo import clipped_surrogate_loss
from course_lib.agents.sil import sil_losses
from course_lib.agents.td3 import smoothed_target_action


def col(x):
    return np.asarray(x, np.float32)[:, None]  # (T,) -> (T, 1 env)


# ----------------------------------------------------------------------------- GAE
def test_gae_hand_computed_with_termination():
    # gamma = lam = 0.5; the episode terminates at t=1 and a new one starts at t=2.
    # delta = [1 + .5*1 - .5, 2 + 0 - 1, 3 + .5*4 - 2] = [1, 1, 3]
    # A2 = 3; A1 = 1 (chain cut); A0 = 1 + .25 * 1 = 1.25
    adv, ret = compute_gae(
        col([1, 2, 3]), col([0.5, 1.0, 2.0]), col([1.0, 9.0, 4.0]), col([0, 1, 0]), col([0, 1, 0]), gamma=0.5, lam=0.5
    )
    np.testing.assert_allclose(adv[:, 0], [1.25, 1.0, 3.0])
    np.testing.assert_allclose(ret[:, 0], [1.75, 2.0, 5.0])


def test_gae_truncation_bootstraps_but_cuts_the_chain():
    # Same rollout, but t=1 is a time-limit cut whose final state is worth 6:
    # delta1 = 2 + .5*6 - 1 = 4; A1 = 4; A0 = 1 + .25*4 = 2.
    adv, _ = compute_gae(
        col([1, 2, 3]), col([0.5, 1.0, 2.0]), col([1.0, 6.0, 4.0]), col([0, 0, 0]), col([0, 1, 0]), gamma=0.5, lam=0.5
    )
    np.testing.assert_allclose(adv[:, 0], [2.0, 4.0, 3.0])


def test_gae_lambda_one_is_discounted_return_minus_value():
    r = np.array([1.0, 1.0, 1.0], np.float32)
    adv, ret = compute_gae(col(r), col([0, 0, 0]), col([0, 0, 0]), col([0, 0, 1]), col([0, 0, 1]), 0.9, 1.0)
    np.testing.assert_allclose(ret[:, 0], [1 + 0.9 + 0.81, 1 + 0.9, 1], rtol=1e-6)


def test_rollout_buffer_bootstraps_truncated_final_obs():
    buf = RolloutBuffer(3, 1, (2,), (), np.int64)
    for t in range(3):
        truncated = np.array([t == 1])
        buf.add(t, np.zeros((1, 2)), np.zeros(1), np.ones(1), np.array([False]), truncated, np.full((1, 2), 7.0))
    nxt = buf.next_values(col([1, 2, 3]), np.array([4.0], np.float32), lambda o: o.sum(-1))
    np.testing.assert_allclose(nxt[:, 0], [2, 14, 4])  # V(final obs) = 7 + 7 from the value function


# ----------------------------------------------------------------------------- PPO loss
def test_clipped_surrogate_hand_computed():
    ratio = torch.tensor([0.5, 1.5, 1.0, 0.5])
    adv = torch.tensor([1.0, 1.0, -1.0, -1.0])
    # min(.5, .8) = .5; min(1.5, 1.2) = 1.2; -1; min(-.5, -.8) = -.8  -> mean = -0.1/4
    loss = clipped_surrogate_loss(ratio, adv, 0.2)
    assert loss.item() == pytest.approx(-(0.5 + 1.2 - 1.0 - 0.8) / 4)


def test_clipped_surrogate_has_no_gradient_beyond_the_clip():
    ratio = torch.tensor([1.5, 0.5, 1.1], requires_grad=True)
    adv = torch.tensor([1.0, -1.0, 1.0])
    clipped_surrogate_loss(ratio, adv, 0.2).backward()
    # Moving further in the favoured direction earns nothing; inside the range the gradient is -A/n.
    np.testing.assert_allclose(ratio.grad.numpy(), [0.0, 0.0, -1 / 3], atol=1e-7)


# ----------------------------------------------------------------------------- SIL loss
def test_sil_keeps_only_positive_advantages():
    log_prob = torch.tensor([-1.0, -2.0, -0.5], requires_grad=True)
    values = torch.tensor([2.0, 3.0, 0.0], requires_grad=True)
    returns = torch.tensor([5.0, 1.0, 100.0])
    policy_loss, value_loss = sil_losses(log_prob, values, returns, advantage_clip=10.0, return_clip=50.0)
    # advantages: max(0, 5-2) = 3; max(0, 1-3) = 0; clip(100, 0, 10) = 10
    assert policy_loss.item() == pytest.approx(-(3 * -1.0 + 0 + 10 * -0.5) / 3)
    policy_loss.backward(retain_graph=True)
    np.testing.assert_allclose(log_prob.grad.numpy(), [-1.0, 0.0, -10 / 3], rtol=1e-6)
    assert values.grad is None  # the advantage weight is a constant for the policy loss
    # value targets clipped to +-50: 0.5 * mean((2-5)^2, (3-1)^2, (0-50)^2)
    assert value_loss.item() == pytest.approx(0.5 * (9 + 4 + 2500) / 3)
    # Oh et al.'s variant: the step with R < V (3 > 1) no longer pulls V down
    _, positive = sil_losses(log_prob, values, returns, advantage_clip=10.0, return_clip=50.0, positive_value_only=True)
    assert positive.item() == pytest.approx(0.5 * (9 + 0 + 2500) / 3)


def test_sil_losses_weigh_each_sample():
    log_prob, values = torch.tensor([-1.0, -2.0]), torch.tensor([0.0, 0.0])
    returns, weights = torch.tensor([2.0, 4.0]), torch.tensor([0.5, 1.0])
    policy_loss, value_loss = sil_losses(log_prob, values, returns, 10.0, 50.0, weights=weights)
    assert policy_loss.item() == pytest.approx(-(0.5 * 2 * -1.0 + 1.0 * 4 * -2.0) / 2)
    assert value_loss.item() == pytest.approx(0.5 * (0.5 * 4 + 16) / 2)


def test_sil_prioritised_replay_draws_by_priority_with_importance_weights():
    buf = SILBuffer(100, 0.0, (1,), (), np.int64)
    buf.add_rollout(
        np.arange(4, dtype=np.float32).reshape(4, 1, 1),
        np.zeros((4, 1), np.int64),
        col([1, 2, 3, 4]),
        col([1, 1, 1, 1]),
    )  # four one-step episodes
    buf.update_priorities(np.arange(4), [1.0, 1.0, 1.0, 7.0])
    _, _, _, weights, idx = buf.sample(20_000, np.random.default_rng(0), alpha=1.0, beta=0.5)
    np.testing.assert_allclose(np.bincount(idx, minlength=4) / len(idx), [0.1, 0.1, 0.1, 0.7], atol=0.01)
    # w_i = (N P(i))^-beta / max_j (N P(j))^-beta: 1 for the rarely drawn steps, (0.1 / 0.7)^0.5 for the frequent one
    np.testing.assert_allclose(weights[idx == 3], (0.1 / 0.7) ** 0.5, rtol=1e-6)
    np.testing.assert_allclose(weights[idx != 3], 1.0, rtol=1e-6)
    # a new step gets the largest priority so far; uniform sampling (alpha 0) weighs every step 1
    buf.add_rollout(np.zeros((1, 1, 1), np.float32), np.zeros((1, 1), np.int64), col([0]), col([1]))
    assert buf.priority[4] == 7.0
    _, _, _, weights, _ = buf.sample(8, np.random.default_rng(0))
    assert (weights.numpy() == 1.0).all()
    again = SILBuffer(100, 0.0, (1,), (), np.int64)
    again.load_state_dict(buf.state_dict())  # priorities survive a checkpoint
    np.testing.assert_array_equal(again.priority[:5], buf.priority[:5])


def test_sil_oh2018_preset_updates_priorities_and_scales_the_loss():
    from course_lib.agents import PPO, PPOConfig, SILConfig

    config = SILConfig.oh2018(min_size=100)
    assert (config.priority_alpha, config.value_coef, config.loss_weight, config.positive_value_only) == (
        0.6,
        0.01,
        0.1,
        True,
    )
    with pytest.raises(ValueError, match="loss_weight"):
        SILConfig(loss_weight=-1.0).validate()
    agent = PPO("Pendulum-v1", PPOConfig(n_steps=256, num_minibatches=4, num_epochs=1, sil=config))
    agent.learn(256, progress=False)  # one rollout, then 10 prioritised SIL updates on its 200-step episode
    assert agent.sil.buffer.size == 200 and len(agent.log.losses["sil/p"]["value"]) == 1
    assert not np.allclose(agent.sil.buffer.priority[:200], 1.0)  # priorities now hold sampled steps' (R - V)+


def test_mean_only_imitation_leaves_the_std_alone():
    from course_lib.agents.networks import GaussianPolicy

    torch.manual_seed(0)
    policy = GaussianPolicy(3, 2, hidden=(8,))
    obs, far_actions = torch.randn(16, 3), torch.full((16, 2), 3.0)  # old actions far from the mean
    for detach, std_moves in ((False, True), (True, False)):
        policy.zero_grad()
        log_p, _ = policy.log_prob_entropy(obs, far_actions, detach_std=detach)
        (-log_p.mean()).backward()
        assert (policy.log_std.grad is not None and policy.log_std.grad.abs().sum() > 0) == std_moves
        assert policy.net[-1].weight.grad.abs().sum() > 0  # the mean moves either way


def test_sil_options_are_checked():
    from course_lib.agents import PPO, PPOConfig, SILConfig

    with pytest.raises(ValueError, match="weight_schedule"):
        SILConfig(weight_schedule="cosine").validate()
    with pytest.raises(ValueError, match="schedule_end"):
        SILConfig(weight_schedule="linear", schedule_end=0.0)
    # The start-only recipe is the source's SIL with a weight that reaches 0 a quarter of the way through.
    start = SILConfig.start_only(imitate_std=False)
    assert (start.weight_schedule, start.schedule_end, start.imitate_std) == ("linear", 0.25, False)
    assert start.updates_per_rollout == SILConfig().updates_per_rollout
    with pytest.raises(ValueError, match="Gaussian policy"):
        PPO("CartPole-v1", PPOConfig(sil=SILConfig(imitate_std=False)))


def test_sil_buffer_stores_discounted_returns_of_finished_episodes_only():
    buf = SILBuffer(100, 0.5, (1,), (), np.int64)
    obs = np.arange(4, dtype=np.float32).reshape(4, 1, 1)
    # Episode A spans t=0..1 (ends at t=1); episode B starts at t=2 and is still running.
    buf.add_rollout(obs, np.zeros((4, 1), np.int64), col([1, 2, 3, 4]), col([0, 1, 0, 0]))
    assert buf.size == 2
    np.testing.assert_allclose(buf.returns[:2], [1 + 0.5 * 2, 2])
    # B ends in the next rollout: its returns include the pending steps.
    buf.add_rollout(obs[:1], np.zeros((1, 1), np.int64), col([8]), col([1]))
    assert buf.size == 5
    np.testing.assert_allclose(buf.returns[2:5], [3 + 0.5 * 4 + 0.25 * 8, 4 + 0.5 * 8, 8])


def test_sil_buffer_can_keep_only_chosen_episodes():
    buf = SILBuffer(100, 0.5, (1,), (), np.int64)
    obs = np.arange(4, dtype=np.float32).reshape(4, 1, 1)
    ends, keep = col([0, 1, 0, 1]), col([0, 0, 0, 1]).astype(bool)  # two episodes; only the second succeeded
    buf.add_rollout(obs, np.zeros((4, 1), np.int64), col([1, 2, 3, 4]), ends, keep)
    assert buf.size == 2 and buf.obs[:2, 0].tolist() == [2.0, 3.0]
    np.testing.assert_allclose(buf.returns[:2], [3 + 0.5 * 4, 4])


# ----------------------------------------------------------------------------- SAC squashing
def test_squashed_log_prob_matches_change_of_variables():
    torch.manual_seed(0)
    mean, log_std = torch.randn(1000, 3), torch.randn(1000, 3).clamp(-2, 1)
    noise = torch.randn(1000, 3)
    u = mean + log_std.exp() * noise
    ours = squashed_log_prob(u, noise, log_std)
    base = torch.distributions.Normal(mean, log_std.exp())
    reference = (base.log_prob(u) - torch.log(1 - torch.tanh(u) ** 2)).sum(-1)
    ok = torch.tanh(u).abs().max(-1).values < 0.999  # where the naive formula is still accurate
    torch.testing.assert_close(ours[ok], reference[ok], rtol=1e-4, atol=1e-4)


def test_squashed_log_prob_stays_finite_for_saturated_actions():
    u = torch.tensor([[30.0, -30.0]])
    value = squashed_log_prob(u, torch.zeros_like(u), torch.zeros_like(u))
    assert torch.isfinite(value).all()
    # log(1 - tanh(30)^2) ~ log(4) - 60: the correction adds about 2 * (60 - log 4)
    assert value.item() == pytest.approx(-math.log(2 * math.pi) + 2 * (60 - math.log(4)), rel=1e-4)


# ----------------------------------------------------------------------------- PPO's tanh-squashed Gaussian
def constant_tanh_policy(mean: list[float], log_std: list[float]) -> TanhGaussianPolicy:
    """A TanhGaussianPolicy whose pre-tanh mean is ``mean`` whatever the observation."""
    pi = TanhGaussianPolicy(2, len(mean), (4,))
    with torch.no_grad():
        pi.net[-1].weight.zero_()
        pi.net[-1].bias.copy_(torch.tensor(mean))
        pi.log_std.copy_(torch.tensor(log_std))
    return pi


def test_tanh_gaussian_log_prob_matches_a_numeric_density():
    # The density of a = tanh(u), u ~ N(m, s^2), by finite differences of its distribution function
    # P(a' <= a) = Phi((atanh(a) - m) / s): no change-of-variables formula is assumed.
    m, s = 0.7, 0.8
    pi = constant_tanh_policy([m], [math.log(s)])
    a = torch.tensor([-0.95, -0.5, 0.0, 0.3, 0.8, 0.99])
    log_p, _ = pi.log_prob_entropy(torch.zeros(len(a), 2), a[:, None])
    h, phi = 1e-4, torch.distributions.Normal(0.0, 1.0).cdf
    cdf = lambda x: phi((torch.atanh(x.double()) - m) / s)  # noqa: E731
    numeric = (cdf(a + h) - cdf(a - h)) / (2 * h)
    torch.testing.assert_close(log_p.exp().double(), numeric, rtol=2e-3, atol=0.0)


def test_tanh_gaussian_actions_stay_in_bounds_and_deterministic_is_tanh_of_the_mean():
    pi = constant_tanh_policy([40.0, -0.3], [1.0, 1.0])  # a mean far beyond the bound on the first wheel
    obs = torch.zeros(2000, 2)
    sampled = pi.act(obs, generator=torch.Generator().manual_seed(0))
    assert sampled.abs().max() <= 1.0 and sampled[:, 1].min() < -0.9 and sampled[:, 1].max() > 0.9
    torch.testing.assert_close(pi.act(obs[:1], deterministic=True), torch.tanh(torch.tensor([[40.0, -0.3]])))
    log_p, _ = pi.log_prob_entropy(obs, sampled)  # saturated actions (tanh(40) == 1.0) keep a finite log-prob
    assert torch.isfinite(log_p).all()


class RecordActions(gym.Wrapper):
    """Keeps every action the env receives."""

    def __init__(self, env):
        super().__init__(env)
        self.received = []

    def step(self, action):
        self.received.append(np.array(action, np.float32))
        return self.env.step(action)


@pytest.mark.parametrize("action_dist", ["gaussian", "tanh"])
def test_sil_memory_holds_the_executed_actions_only_with_the_tanh_policy(action_dist, tmp_path):
    from course_lib.agents import PPO, PPOConfig, SILConfig, load_policy

    agent = PPO(
        lambda: RecordActions(gym.make("Pendulum-v1")),
        PPOConfig(n_steps=256, num_minibatches=4, num_epochs=1, action_dist=action_dist, sil=SILConfig()),
    )
    agent.learn(256, progress=False)  # one rollout: Pendulum's first 200-step episode reaches SIL's memory
    received = np.array(agent.envs.envs[0].received[:200])  # torques in [-2, 2]
    stored = agent.sil.buffer.actions[:200]  # the policy's actions, in [-1, 1] units
    assert agent.sil.buffer.size == 200
    if action_dist == "tanh":
        assert type(agent.actor) is TanhGaussianPolicy and np.abs(stored).max() <= 1.0
        np.testing.assert_allclose(2.0 * stored, received, rtol=1e-5, atol=1e-6)
    else:  # the Gaussian's samples leave the bounds (std 1 at the start); the env executes them clipped
        assert (np.abs(stored) > 1.0).mean() > 0.2
        np.testing.assert_allclose(2.0 * np.clip(stored, -1, 1), received, rtol=1e-5, atol=1e-6)
        assert not np.allclose(2.0 * stored, received)
    agent.save(tmp_path / "pendulum.pt")  # the checkpoint rebuilds the same kind of policy
    policy, obs = load_policy(tmp_path / "pendulum.pt"), agent.raw_obs[0]
    assert type(policy.actor) is type(agent.actor)
    np.testing.assert_allclose(policy.act(obs), agent.act(obs, deterministic=True))


def test_sil_can_keep_the_executed_clipped_action_of_a_gaussian_policy():
    from course_lib.agents import PPO, PPOConfig, SILConfig

    agent = PPO(
        lambda: RecordActions(gym.make("Pendulum-v1")),
        PPOConfig(n_steps=256, num_minibatches=4, num_epochs=1, sil=SILConfig(imitate_executed=True)),
    )
    agent.learn(256, progress=False)
    received = np.array(agent.envs.envs[0].received[:200])
    stored = agent.sil.buffer.actions[:200]
    assert np.abs(stored).max() <= 1.0 and (np.abs(stored) == 1.0).mean() > 0.2  # samples beyond the bounds, clipped
    np.testing.assert_allclose(2.0 * stored, received, rtol=1e-5, atol=1e-6)  # exactly what the env executed


def test_std_schedule_sets_the_std_log_linearly_and_no_gradient_moves_it(tmp_path):
    from course_lib.agents import PPO, PPOConfig, SILConfig, load_policy

    config = PPOConfig(n_steps=64, num_minibatches=2, num_epochs=2, std_schedule=(1.0, 0.1), sil=SILConfig(min_size=0))
    agent = PPO(lambda: gym.make("Pendulum-v1"), config)
    stds = []
    agent.learn(64 * 4, callback=lambda a: stds.append(float(a.actor.log_std.exp()[0])), progress=False)
    # The std of each rollout is set from the progress at its start (0, 1/4, 2/4, 3/4), and neither PPO's
    # nor SIL's gradient steps (SIL's start in the last rollout, once the first 200-step episode has ended)
    # change it.
    np.testing.assert_allclose(stds, [0.1 ** (k / 4) for k in range(4)], rtol=1e-5)
    assert agent.sil.buffer.size == 200
    assert not agent.actor.log_std.requires_grad
    agent.save(tmp_path / "p.pt")
    assert load_policy(tmp_path / "p.pt").actor.log_std.exp()[0].item() == pytest.approx(stds[-1], rel=1e-5)
    for bad in [(1.0,), (1.0, 0.0), (-1.0, 0.1)]:
        with pytest.raises(ValueError, match="std_schedule"):
            PPOConfig(std_schedule=bad)
    with pytest.raises(ValueError, match="std_schedule needs continuous actions"):
        PPO(lambda: gym.make("CartPole-v1"), PPOConfig(n_steps=64, num_minibatches=2, std_schedule=(1.0, 0.1)))


def test_sil_with_its_own_optimizer_leaves_ppo_adam_statistics_alone(tmp_path):
    from course_lib.agents import PPO, PPOConfig, SILConfig

    config = PPOConfig(n_steps=200, num_minibatches=2, num_epochs=1, sil=SILConfig(min_size=0, separate_optimizer=True))
    agent = PPO(lambda: gym.make("Pendulum-v1"), config)
    agent.learn(200, progress=False)  # one rollout, one finished 200-step episode in SIL's memory
    main = agent.optimizers["main"]
    before = [main.state[p]["exp_avg_sq"].clone() for g in main.param_groups for p in g["params"]]
    weights = [p.detach().clone() for p in agent.critic.parameters()]  # Pendulum's R < V: only the value loss acts
    agent.sil.update()
    after = [main.state[p]["exp_avg_sq"] for g in main.param_groups for p in g["params"]]
    assert all(torch.equal(a, b) for a, b in zip(before, after, strict=True))  # PPO's Adam did not see SIL's gradients
    assert any(
        not torch.equal(w, p) for w, p in zip(weights, agent.critic.parameters(), strict=True)
    )  # SIL's own Adam stepped
    assert "sil/grad_norm" in agent.log.losses and "grad_norm" in agent.log.losses
    agent.save(tmp_path / "run.pt")
    again = PPO(lambda: gym.make("Pendulum-v1"), config)
    again.load_state(tmp_path / "run.pt")  # both optimisers come back
    sil_state = again.optimizers["sil"].state_dict()["state"]
    assert sil_state and all(
        torch.equal(sil_state[k]["exp_avg_sq"], v["exp_avg_sq"])
        for k, v in agent.optimizers["sil"].state_dict()["state"].items()
    )


def test_squashed_policy_actions_in_bounds_and_deterministic_is_tanh_mean():
    pi = SquashedGaussianPolicy(3, 2, (16,))
    obs = torch.randn(64, 3)
    a, logp = pi.sample(obs, torch.Generator().manual_seed(0))
    assert a.abs().max() <= 1 and logp.shape == (64,)
    mean, _ = pi._mean_log_std(obs)
    torch.testing.assert_close(pi.act(obs, deterministic=True), torch.tanh(mean))


# ----------------------------------------------------------------------------- TD3 smoothing
class Constant(torch.nn.Module):
    def __init__(self, value):
        super().__init__()
        self.value = value

    def forward(self, obs):
        return torch.full((obs.shape[0], 2), self.value)


def test_target_policy_smoothing_noise_is_clipped_and_actions_bounded():
    g = torch.Generator().manual_seed(0)
    obs = torch.zeros(20000, 3)
    a = smoothed_target_action(Constant(0.0), obs, noise_std=10.0, noise_clip=0.5, generator=g)
    assert a.abs().max().item() == pytest.approx(0.5)  # huge noise, clipped to +-0.5
    a = smoothed_target_action(Constant(0.0), obs, noise_std=0.2, noise_clip=5.0, generator=g)
    assert a.std().item() == pytest.approx(0.2, rel=0.05)  # unclipped: the noise std
    assert a.mean().abs().item() < 0.01
    a = smoothed_target_action(Constant(0.9), obs, noise_std=0.2, noise_clip=0.5, generator=g)
    assert a.max().item() == 1.0 and a.min().item() >= 0.4 - 1e-6  # kept inside the action bounds


# ----------------------------------------------------------------------------- other pieces
def test_policies_log_prob_entropy_match_torch_distributions():
    torch.manual_seed(0)
    obs = torch.randn(5, 4)
    cat = CategoricalPolicy(4, 3, (8,))
    a = cat.act(obs, generator=torch.Generator().manual_seed(1))
    lp, ent = cat.log_prob_entropy(obs, a)
    ref = torch.distributions.Categorical(logits=cat.net(obs))
    torch.testing.assert_close(lp, ref.log_prob(a))
    torch.testing.assert_close(ent, ref.entropy())
    gauss = GaussianPolicy(4, 2, (8,), log_std_init=-0.5)
    a = gauss.act(obs, generator=torch.Generator().manual_seed(1))
    lp, ent = gauss.log_prob_entropy(obs, a)
    ref = torch.distributions.Normal(gauss.net(obs), gauss.log_std.exp())
    torch.testing.assert_close(lp, ref.log_prob(a).sum(-1))
    torch.testing.assert_close(ent, ref.entropy().sum(-1))


def test_running_mean_std_matches_batch_statistics():
    rng = np.random.default_rng(0)
    data = rng.normal([5.0, -3.0], [2.0, 0.1], size=(3000, 2))
    rms = RunningMeanStd((2,))
    for chunk in np.split(data, 30):
        rms.update(chunk)
    np.testing.assert_allclose(rms.mean, data.mean(0), rtol=1e-4)
    np.testing.assert_allclose(rms.var, data.var(0), rtol=1e-3)
    z = rms.normalize(data)
    np.testing.assert_allclose(z.mean(0), 0, atol=1e-3)
    np.testing.assert_allclose(z.std(0), 1, atol=1e-3)


def test_replay_buffer_ring_overwrites_oldest():
    buf = ReplayBuffer(3, (1,), (), np.int64)
    for i in range(5):
        buf.add(
            np.full((1, 1), i), np.array([i]), np.array([i]), np.full((1, 1), i + 1), np.array([0.0]), np.array([0.9])
        )
    assert buf.size == 3 and sorted(buf.rewards.tolist()) == [2, 3, 4]
    obs, actions, rewards, next_obs, _, discounts = buf.sample(50, np.random.default_rng(0))
    torch.testing.assert_close(discounts, torch.full((50,), 0.9))
    assert set(rewards.tolist()) <= {2.0, 3.0, 4.0}
    torch.testing.assert_close(next_obs[:, 0], obs[:, 0] + 1)


def test_action_map_scales_non_symmetric_box():
    amap = ActionMap(gym.spaces.Box(0.0, 1.0, (3,)))
    np.testing.assert_allclose(amap(np.array([[-1.0, 0.0, 1.0]])), [[0.0, 0.5, 1.0]])
    np.testing.assert_allclose(amap(np.array([[-5.0, 0.5, 5.0]])), [[0.0, 0.75, 1.0]])  # clipped first
    assert ActionMap(gym.spaces.Discrete(3, start=2))(np.array([0, 2])).tolist() == [2, 4]


def test_polyak_update():
    a, b = mlp(2, (3,), 1), mlp(2, (3,), 1)
    before = [p.clone() for p in a.parameters()]
    polyak_update(a, b, 0.25)
    for pa, p0, pb in zip(a.parameters(), before, b.parameters(), strict=True):
        torch.testing.assert_close(pa, 0.75 * p0 + 0.25 * pb)


def test_mlp_forward_and_gradients_are_nn_sequential_s_bit_for_bit():
    # MLP skips nn.Module.__call__ per layer; the arithmetic, the gradients and the checkpoint keys must not change
    net = mlp(4, (8, 8), 3, "tanh", orthogonal=True)
    ref = torch.nn.Sequential(*net)  # the same layer objects, called the usual way
    assert (
        list(net.state_dict()) == list(ref.state_dict()) == [f"{i}.{k}" for i in (0, 2, 4) for k in ("weight", "bias")]
    )
    x = torch.randn(5, 4)
    out, ref_out = net(x), ref(x)
    assert torch.equal(out, ref_out)
    (g,) = torch.autograd.grad(out.pow(2).sum(), net[0].weight)
    (g_ref,) = torch.autograd.grad(ref_out.pow(2).sum(), ref[0].weight)
    assert torch.equal(g, g_ref)


def test_clip_grad_norm_matches_torch():
    from course_lib.agents.networks import clip_grad_norm

    nets = [mlp(3, (5,), 2) for _ in range(2)]
    x = torch.randn(7, 3)
    for net in nets:
        (net(x).pow(2).sum() * 10).backward()
    ours, ref = list(nets[0].parameters()), list(nets[1].parameters())
    for p, q in zip(ours, ref, strict=True):
        q.grad = p.grad.clone()
    n1 = clip_grad_norm(ours, 0.5)
    n2 = torch.nn.utils.clip_grad_norm_(ref, 0.5)
    torch.testing.assert_close(n1, n2)
    for p, q in zip(ours, ref, strict=True):
        torch.testing.assert_close(p.grad, q.grad)


def test_replay_buffer_takes_several_envs_at_once_across_the_wrap():
    buf = ReplayBuffer(5, (1,), (), np.int64)
    for step in range(4):  # two envs: transitions 2 step and 2 step + 1
        ids = np.array([2 * step, 2 * step + 1])
        buf.add(ids[:, None], ids, ids.astype(np.float32), ids[:, None] + 100, np.zeros(2), np.full(2, 0.9))
    assert buf.size == 5 and buf.pos == 3
    assert buf.rewards.tolist() == [5.0, 6.0, 7.0, 3.0, 4.0]  # 5, 6, 7 overwrote 0, 1, 2
    np.testing.assert_array_equal(buf.next_obs[:, 0], buf.obs[:, 0] + 100)
    np.testing.assert_array_equal(buf.actions, buf.obs[:, 0])


def _n_step_episode(n: int, terminated: bool) -> tuple:
    """One env, rewards 1, 2, 3, 4 from states 0..3, the episode ending at the 4th step."""
    steps = NStepReturns(n, gamma=0.5, n_envs=1)
    out = []
    for t in range(4):
        end = t == 3
        ready = steps.add(
            np.array([[t]]),
            np.array([t]),
            np.array([t + 1.0]),
            np.array([[t + 1]]),
            np.array([end and terminated]),
            np.array([end]),
        )
        out.append(ready)
    return out


def test_n_step_returns_sum_n_rewards_then_flush_the_episode_end():
    out = _n_step_episode(2, terminated=True)
    assert out[0] == ()  # the first step waits for its second reward
    obs, actions, returns, next_obs, terminated, discounts = out[1]
    assert obs[:, 0].tolist() == [0] and returns.tolist() == [1 + 0.5 * 2] and next_obs[:, 0].tolist() == [2]
    assert discounts.tolist() == [0.25] and terminated.tolist() == [0.0]
    obs, actions, returns, next_obs, terminated, discounts = out[3]  # the end: steps 2 and 3 leave
    assert obs[:, 0].tolist() == [2, 3] and actions.tolist() == [2, 3]
    assert returns.tolist() == [3 + 0.5 * 4, 4.0]
    assert next_obs[:, 0].tolist() == [4, 4]  # both bootstrap (or not) from the final state
    assert discounts.tolist() == [0.25, 0.5] and terminated.tolist() == [1.0, 1.0]


def test_n_step_returns_keep_the_bootstrap_of_a_truncated_episode():
    *_, (obs, _, returns, _, terminated, discounts) = _n_step_episode(3, terminated=False)
    assert obs[:, 0].tolist() == [1, 2, 3] and terminated.tolist() == [0.0, 0.0, 0.0]
    assert returns.tolist() == [2 + 0.5 * 3 + 0.25 * 4, 3 + 0.5 * 4, 4.0]
    assert discounts.tolist() == [0.125, 0.25, 0.5]


def test_n_step_returns_keep_each_env_apart():
    steps = NStepReturns(2, gamma=1.0, n_envs=2)
    ends = np.array([False, False])
    assert (
        steps.add(np.array([[0], [10]]), np.array([0, 10]), np.array([1.0, 10.0]), np.array([[1], [11]]), ends, ends)
        == ()
    )
    obs, _, returns, next_obs, _, _ = steps.add(
        np.array([[1], [11]]), np.array([1, 11]), np.array([2.0, 20.0]), np.array([[2], [12]]), ends, ends
    )
    assert obs[:, 0].tolist() == [0, 10] and returns.tolist() == [3.0, 30.0] and next_obs[:, 0].tolist() == [2, 12]


def test_n_step_returns_with_n_1_are_the_one_step_transitions():
    steps = NStepReturns(1, gamma=0.9, n_envs=1)
    *_, returns, _, _, discounts = steps.add(
        np.array([[0]]), np.array([0]), np.array([5.0]), np.array([[1]]), np.array([False]), np.array([False])
    )
    assert returns.tolist() == [5.0] and discounts.tolist() == [np.float32(0.9)]
    with pytest.raises(ValueError, match="n must be a positive integer"):
        NStepReturns(0, gamma=0.9, n_envs=1)


def test_replay_memory_of_an_old_checkpoint_gets_its_one_step_discounts():
    buf = ReplayBuffer(4, (1,), (), np.int64)
    buf.add(np.zeros((2, 1)), np.zeros(2, np.int64), np.ones(2), np.ones((2, 1)), np.zeros(2), np.full(2, 0.5))
    state = buf.state_dict()
    del state["discounts"]  # as written before the ring kept discounts
    fresh = ReplayBuffer(4, (1,), (), np.int64)
    with pytest.raises(ValueError, match="no discounts"):
        fresh.load_state_dict(state)
    fresh.load_state_dict(state, gamma=0.99)
    np.testing.assert_allclose(fresh.discounts[:2], 0.99)


def test_td3_action_penalty_keeps_the_actor_off_its_bounds():
    """With a heavy penalty on the actor's squared action, its actions shrink towards the centre; with none
    (the paper's TD3) nothing pulls them in."""
    import numpy as np

    from course_lib.agents import TD3, TD3Config

    def mean_square(penalty):
        c = TD3Config(seed=0, hidden=(32,), learning_starts=100, batch_size=32, action_penalty=penalty, torch_threads=1)
        agent = TD3("Pendulum-v1", c)
        agent.learn(600, progress=False)
        obs = np.random.default_rng(0).uniform(-1, 1, (256, 3)).astype(np.float32)
        with torch.no_grad():
            return float(agent.actor(agent.obs_tensor(obs)).pow(2).mean())

    free, penalised = mean_square(0.0), mean_square(1000.0)
    assert penalised < 0.01 < free


def test_td3_preactivation_penalty_revives_an_actor_output_stuck_past_its_tanh():
    """An actor output driven far past its tanh (here started at -50; the underwater robot's thrusters drifted
    to -39 and -89) gets an exactly zero gradient: neither the critic nor the penalty on the action can move it,
    and the thruster stays off. The penalty on the output before the tanh still can."""
    import numpy as np

    from course_lib.agents import TD3, TD3Config

    def mean_preactivation(**penalty):
        c = TD3Config(seed=0, hidden=(32,), learning_starts=100, batch_size=32, learning_rate=1e-2, torch_threads=1)
        agent = TD3("Pendulum-v1", dataclasses.replace(c, **penalty))
        with torch.no_grad():
            for actor in (agent.actor, agent.actor_target):
                actor.net[-1].bias.fill_(-50.0)
        agent.learn(600, progress=False)
        obs = np.random.default_rng(0).uniform(-1, 1, (256, 3)).astype(np.float32)
        with torch.no_grad():
            return float(agent.actor.preactivation(agent.obs_tensor(obs)).mean())

    stuck = mean_preactivation()
    assert stuck < -49 and mean_preactivation(action_penalty=1000.0) == stuck
    assert mean_preactivation(preactivation_penalty=1.0) > -20


def _train_with(make_optimizer, steps, start=None):
    """Two nets in two parameter groups with their own learning rates (PPO's), a parameter that
    gets no gradient; ``steps`` Adam steps (``start``: (params, optimizer state) to continue from)."""
    torch.manual_seed(0)
    actor, critic, unused = mlp(3, (8,), 2), mlp(3, (8,), 1), torch.nn.Parameter(torch.ones(2))
    params = [*actor.parameters(), *critic.parameters(), unused]
    x = torch.randn(16, 3)
    groups = [{"params": actor.parameters(), "lr": 1e-2}, {"params": [*critic.parameters(), unused], "lr": 3e-3}]
    opt = make_optimizer(groups, 1e-2, eps=1e-5)
    if start is not None:
        with torch.no_grad():
            for p, q in zip(params, start[0], strict=True):
                p.copy_(q)
        opt.load_state_dict(start[1])
    for _ in range(steps):
        opt.zero_grad(set_to_none=True)
        (actor(x).pow(2).mean() + critic(x).sin().mean()).backward()
        opt.step()
    return [p.detach().clone() for p in params], opt.state_dict()


def torch_adam(groups, lr, **kwargs):
    return torch.optim.Adam(groups, lr=lr, fused=True, **kwargs)


def test_fused_adam_is_torch_adam_bit_for_bit_and_its_state_dict_is_torchs():
    ours, theirs = _train_with(adam, 6), _train_with(torch_adam, 6)
    assert all(torch.equal(a, b) for a, b in zip(ours[0], theirs[0], strict=True))
    assert torch.equal(ours[0][-1], torch.ones(2))  # no gradient, no step
    assert not torch.equal(ours[0][0], _train_with(adam, 0)[0][0])  # the others moved
    # torch's optimizer state, loaded into the short step, continues exactly as torch's own
    halfway = _train_with(torch_adam, 3)
    resumed = _train_with(adam, 3, start=halfway)
    assert all(torch.equal(a, b) for a, b in zip(resumed[0], theirs[0], strict=True))
    assert resumed[1]["state"][0]["step"].item() == 6


def test_adam_refuses_settings_its_short_step_does_not_implement():
    with pytest.raises(ValueError, match="amsgrad"):
        adam(mlp(2, (4,), 1).parameters(), 1e-3, amsgrad=True)


def test_fused_adam_steps_each_group_once_when_a_parameter_takes_its_first_step_late():
    # the critic gets gradients from the third step on, when the actor's state already exists
    finals = []
    for make in (adam, torch_adam):
        torch.manual_seed(0)
        actor, critic = mlp(3, (8,), 2), mlp(3, (8,), 1)
        x = torch.randn(16, 3)
        opt = make([{"params": actor.parameters()}, {"params": critic.parameters(), "lr": 3e-3}], 1e-2)
        for step in range(5):
            opt.zero_grad()
            loss = actor(x).pow(2).mean() + (critic(x).sin().mean() if step >= 2 else 0.0)
            loss.backward()
            opt.step()
        finals.append([p.detach().clone() for p in (*actor.parameters(), *critic.parameters())])
    assert all(torch.equal(a, b) for a, b in zip(*finals, strict=True))
