"""REINFORCE with a learned value baseline (Williams, 1992): the policy gradient, as chapter 05 derives it.

Pseudocode (chapter 05)::

    for k = 0, 1, 2, ...:
        run the policy pi_theta for episodes_per_update whole episodes
        for every step t of every episode: G_t = sum_{t' >= t} gamma^(t' - t) r_t'     (reward-to-go)
        policy loss  = -mean_t [ log pi_theta(a_t|s_t) * (G_t - V_phi(s_t)) ]          (V_phi held fixed)
        value loss   =  mean_t [ (V_phi(s_t) - G_t)^2 ]
        one Adam step on each

A teaching algorithm: no clipping, no GAE, no minibatches, no epochs. It learns from each
batch of episodes once and throws them away. Compare ``ppo.py``, which reuses each rollout for
several epochs and keeps each step small with its clipped objective.

Use it as ``REINFORCE(env, REINFORCEConfig(...))`` with one env (``num_envs = 1``): it waits for
whole episodes.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from course_lib.agents.base import Agent, AgentConfig
from course_lib.agents.networks import ValueNetwork, adam
from course_lib.agents.on_policy import policy_network


@dataclasses.dataclass
class REINFORCEConfig(AgentConfig):
    """REINFORCE settings; the defaults learn CartPole-v1 in about 100k steps."""

    learning_rate: float = 3e-3  # Adam step size of the policy
    critic_learning_rate: float = 3e-3  # Adam step size of the value baseline
    episodes_per_update: int = 8  # whole episodes per gradient step
    gamma: float = 0.99  # discount factor
    baseline: bool = True  # subtract V_phi(s_t) from G_t (False: plain REINFORCE)
    actor_hidden: tuple[int, ...] = (64, 64)
    critic_hidden: tuple[int, ...] = (64, 64)
    activation: str = "tanh"
    log_std_init: float = 0.0  # continuous actions: initial log std of the Gaussian

    def validate(self) -> None:
        super().validate()
        self._positive("learning_rate", "critic_learning_rate", "episodes_per_update")
        self._probability("gamma")
        self._require("num_envs", self.num_envs == 1, "must be 1: REINFORCE learns from whole episodes of one env")
        self._require("activation", self.activation in ("tanh", "relu", "elu", "silu"), "must be tanh/relu/elu/silu")


def reward_to_go(rewards: Any, gamma: float, last_value: float = 0.0) -> np.ndarray:
    """G_t = r_t + gamma * r_{t+1} + ... for one episode, computed backwards: G_t = r_t + gamma * G_{t+1}.

    ``last_value`` is the value of the state after the last step: 0 when the episode terminated,
    V(s_T) when a time limit cut it (the episode would have gone on)."""
    rewards = np.asarray(rewards, dtype=np.float64)
    returns = np.empty_like(rewards)
    running = float(last_value)
    for t in reversed(range(len(rewards))):
        running = rewards[t] + gamma * running
        returns[t] = running
    return returns


def reinforce_loss(
    log_probs: torch.Tensor, returns: torch.Tensor, baselines: torch.Tensor | None = None
) -> torch.Tensor:
    """-mean_t[log pi(a_t|s_t) * (G_t - b(s_t))]. Its gradient is minus the policy-gradient estimate.
    The baseline is detached: it weighs the log-probabilities and is not trained through this loss."""
    weights = returns if baselines is None else returns - baselines.detach()
    return -(log_probs * weights).mean()


class REINFORCE(Agent):
    Config = REINFORCEConfig
    config: REINFORCEConfig
    algo = "REINFORCE"

    @classmethod
    def make_actor(cls, c: REINFORCEConfig, observation_space: gym.Space, action_space: gym.Space) -> Any:
        """The on-policy agents' networks (a softmax or a Gaussian), so that chapter 05's comparison is fair."""
        return policy_network(c, observation_space, action_space)

    def build(self) -> None:
        c = self.config
        self.networks["actor"] = self.make_actor(c, self.observation_space, self.action_space)
        self.critic = self.networks["critic"] = ValueNetwork(self.obs_dim, c.critic_hidden, c.activation)
        self.optimizers["actor"] = adam(self.actor.parameters(), c.learning_rate)
        self.optimizers["critic"] = adam(self.critic.parameters(), c.critic_learning_rate)

    def run_episode(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """One whole episode with the current policy -> (obs, actions, rewards, value after the last step)."""
        obs, actions, rewards = [], [], []
        while True:
            o = self.normalize(self.raw_obs)
            with torch.no_grad():
                a = self.actor.act(torch.from_numpy(o), generator=self.generator).numpy()
            _, r, terminated, truncated, final_obs = self.env_step(a)
            obs.append(o[0])
            actions.append(a[0])
            rewards.append(r[0])
            if terminated[0] or truncated[0]:
                break
        last_value = 0.0
        if truncated[0] and not terminated[0] and self.config.baseline:  # cut by a time limit: bootstrap
            with torch.no_grad():
                last_value = self.critic(torch.from_numpy(self.normalize(final_obs))).item()
        return np.array(obs), np.array(actions), np.array(rewards), last_value

    def iteration(self, max_steps: int) -> None:
        c = self.config
        # 1. Collect whole episodes; 2. the reward-to-go of every step.
        batch = [self.run_episode() for _ in range(c.episodes_per_update)]
        obs = torch.as_tensor(np.concatenate([b[0] for b in batch]))
        actions = torch.as_tensor(np.concatenate([b[1] for b in batch]))
        returns = torch.as_tensor(
            np.concatenate([reward_to_go(b[2], c.gamma, b[3]) for b in batch]), dtype=torch.float32
        )

        # 3. The policy step: log pi weighted by G_t - V(s_t).
        log_prob, _ = self.actor.log_prob_entropy(obs, actions)
        values = self.critic(obs) if c.baseline else None
        policy_loss = reinforce_loss(log_prob, returns, values)
        self.optimizers["actor"].zero_grad(set_to_none=True)
        policy_loss.backward()
        self.optimizers["actor"].step()
        self.record("policy_loss", policy_loss)

        # 4. The baseline step: V(s_t) regressed on G_t.
        if c.baseline:
            value_loss = (self.critic(obs) - returns).pow(2).mean()
            self.optimizers["critic"].zero_grad(set_to_none=True)
            value_loss.backward()
            self.optimizers["critic"].step()
            self.record("value_loss", value_loss)
