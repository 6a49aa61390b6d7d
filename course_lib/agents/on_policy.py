"""What the on-policy agents share: their policy networks, the rollout, and its advantages.

PPO, A2C and REINFORCE act with the same policy networks (a softmax for discrete actions, a
Gaussian or tanh-squashed Gaussian for continuous ones), so that chapter 05's comparison of the
three measures the update rule, not the network. PPO and A2C collect the same fixed-length
rollouts (``n_steps`` in each of ``num_envs`` envs) and score them with the same GAE advantages;
they differ only in what they do with them (PPO: epochs of clipped-ratio minibatch steps; A2C:
one plain policy-gradient step)::

    raw, successes = collect_rollout(agent, keep_raw=...)
    batch = rollout_advantages(agent)       # obs, actions, old log-probs, advantages, returns
"""

from __future__ import annotations

from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
import torch

from course_lib.agents.buffers import compute_gae
from course_lib.agents.checkpoint import flat_dim
from course_lib.agents.networks import CategoricalPolicy, GaussianPolicy, TanhGaussianPolicy


def policy_network(c: Any, observation_space: gym.Space, action_space: gym.Space) -> Any:
    """The policy of an on-policy config ``c`` (``actor_hidden``, ``activation``, and for continuous
    actions ``action_dist`` and ``log_std_init``)."""
    obs_dim = flat_dim(observation_space)
    if hasattr(action_space, "n"):
        return CategoricalPolicy(obs_dim, int(action_space.n), c.actor_hidden, c.activation)
    policy = TanhGaussianPolicy if getattr(c, "action_dist", "gaussian") == "tanh" else GaussianPolicy
    return policy(obs_dim, flat_dim(action_space), c.actor_hidden, c.activation, c.log_std_init)


def collect_rollout(agent: Any, keep_raw: bool = False) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Fill ``agent.buffer`` with ``n_steps`` steps of every env under the current policy. With
    ``keep_raw`` also return the raw (unnormalised) observations and which steps ended an episode
    in success (self-imitation keeps them: its memory outlives the normaliser's statistics)."""
    c, buf = agent.config, agent.buffer
    raw = np.empty((c.n_steps, *agent.raw_obs.shape), np.float32) if keep_raw else None
    successes = np.zeros((c.n_steps, c.num_envs), bool) if keep_raw else None
    for t in range(c.n_steps):
        if raw is not None:
            raw[t] = agent.raw_obs
        obs = agent.normalize(agent.raw_obs)
        with torch.inference_mode():  # acting: the action goes to numpy, never to autograd
            action = agent.actor.act(torch.from_numpy(obs), generator=agent.generator).numpy()
        _, rewards, terminated, truncated, final_obs = agent.env_step(action)
        buf.add(t, obs, action, rewards, terminated, truncated, agent.normalize(final_obs))
        if successes is not None:
            successes[t] = agent.last_success & (terminated | truncated)
    return raw, successes


class Batch(NamedTuple):
    """A rollout flattened to (n_steps * num_envs, ...) tensors for the update."""

    obs: torch.Tensor
    actions: torch.Tensor
    old_log_prob: torch.Tensor  # log pi_old(a|s) of the policy that acted
    advantages: torch.Tensor  # GAE(gamma, lambda)
    returns: torch.Tensor  # advantages + values: the critic's regression targets


def rollout_advantages(agent: Any) -> Batch:
    """The old log-probabilities, values and GAE advantages of the rollout in ``agent.buffer`` (the
    critic evaluated once for the whole rollout; episodes cut by a time limit bootstrapped)."""
    c, buf = agent.config, agent.buffer
    obs, actions = buf.flat(buf.obs, buf.actions)
    value_of = lambda o: agent.critic(torch.from_numpy(o)).numpy()  # noqa: E731  (any leading shape)
    with torch.no_grad():
        old_log_prob, _ = agent.actor.log_prob_entropy(obs, actions)
        values = value_of(buf.obs)  # (n_steps, num_envs)
        next_values = buf.next_values(values, value_of(agent.normalize(agent.raw_obs)), value_of)
    advantages, returns = compute_gae(buf.rewards, values, next_values, buf.terminated, buf.ends, c.gamma, c.gae_lambda)
    advantages, returns = buf.flat(advantages, returns)
    return Batch(obs, actions, old_log_prob, advantages, returns)
