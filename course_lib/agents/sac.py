"""Soft Actor-Critic (Haarnoja et al., 2018), with automatic entropy tuning.

Pseudocode (chapter 07)::

    repeat:
        a ~ pi(.|s) (uniform random before learning_starts); store (s, a, r, s', terminated)
        sample a batch
        critics: y = r + gamma (1 - terminated) (min_i Q_target_i(s', a') - alpha log pi(a'|s')), a' ~ pi(.|s')
                 minimise sum_i (Q_i(s, a) - y)^2 / 2
        actor:   a~ ~ pi(.|s) reparameterised; minimise alpha log pi(a~|s) - min_i Q_i(s, a~)
        alpha:   minimise -log_alpha (log pi(a~|s) + target_entropy)   (keeps the entropy near its target)
        Q_target <- (1 - tau) Q_target + tau Q

Continuous (Box) actions only, squashed into the bounds by tanh.
"""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import torch

from course_lib.agents.base import OffPolicyAgent, OffPolicyConfig
from course_lib.agents.checkpoint import flat_dim
from course_lib.agents.networks import SquashedGaussianPolicy, TwinQ, adam, params_of, polyak_update


@dataclasses.dataclass
class SACConfig(OffPolicyConfig):
    """SAC settings. Network, learning rate, gamma, batch and buffer are the Stewart source's
    ([sources: parallel robots], section 5.2); the rest are stable-baselines3's defaults."""

    learning_rate: float = 3e-4  # Stewart source 5.2: "3 x 10^-4, standard for SAC"
    hidden: tuple[int, ...] = (256, 256)  # Stewart source 5.2: policy network MLP [256, 256]
    gamma: float = 0.99  # Stewart source 5.2: long horizon (10 s episodes)
    batch_size: int = 256  # Stewart source 5.2
    buffer_size: int = 1_000_000  # Stewart source 5.2: replay buffer 10^6
    learning_starts: int = 100  # random actions before the first update
    tau: float = 0.005  # Polyak factor of the target critics
    autotune_alpha: bool = True  # learn the entropy temperature alpha
    alpha: float = 1.0  # initial (or, without autotuning, fixed) temperature
    target_entropy: float | None = None  # None: -(action dimension)
    activation: str = "relu"

    def validate(self) -> None:
        super().validate()
        self._positive("learning_rate", "alpha")
        self._require("tau", 0 < self.tau <= 1, "must be in (0, 1]")
        self._require("hidden", all(h > 0 for h in self.hidden), "sizes must be positive")


class SAC(OffPolicyAgent):
    Config = SACConfig
    config: SACConfig
    algo = "SAC"
    action_spaces = (gym.spaces.Box,)
    wrong_action_space = (
        "SAC needs continuous actions: use the env's continuous variant "
        "(e.g. course_lib/UnderwaterContinuous-v0), or DQN or PPO for discrete actions."
    )

    @classmethod
    def make_actor(cls, c: SACConfig, observation_space: gym.Space, action_space: gym.Space) -> SquashedGaussianPolicy:
        return SquashedGaussianPolicy(flat_dim(observation_space), flat_dim(action_space), c.hidden, c.activation)

    def build(self) -> None:
        c = self.config
        self.networks["actor"] = self.make_actor(c, self.observation_space, self.action_space)
        act_dim = flat_dim(self.action_space)
        self.critic = self.networks["critic"] = TwinQ(self.obs_dim, act_dim, c.hidden, c.activation)
        self.critic_target = self.networks["critic_target"] = TwinQ(self.obs_dim, act_dim, c.hidden, c.activation)
        self.critic_target.load_state_dict(self.critic.state_dict())
        self.log_alpha = torch.tensor(float(c.alpha)).log().requires_grad_(c.autotune_alpha)
        self.target_entropy = -float(act_dim) if c.target_entropy is None else c.target_entropy
        self.optimizers["actor"] = adam(self.actor.parameters(), c.learning_rate)
        self.optimizers["critic"] = adam(self.critic.parameters(), c.learning_rate)
        if c.autotune_alpha:
            self.optimizers["alpha"] = adam([self.log_alpha], c.learning_rate)
        self.build_replay()

    def update(self) -> None:
        c = self.config
        obs, actions, rewards, next_obs, terminated, discounts = self.sample()
        alpha = self.log_alpha.detach().exp()

        # Critics: soft Bellman backup from the target critics.
        with torch.no_grad():
            next_actions, next_log_prob = self.actor.sample(next_obs, self.generator)
            next_q = torch.min(*self.critic_target(next_obs, next_actions)) - alpha * next_log_prob
            target = rewards + discounts * (1.0 - terminated) * next_q
        q1, q2 = self.critic(obs, actions)
        critic_loss = 0.5 * ((q1 - target).pow(2).mean() + (q2 - target).pow(2).mean())
        self.optimizers["critic"].zero_grad(set_to_none=True)
        critic_loss.backward()
        self.optimizers["critic"].step()

        # Actor: high soft value. Gradients go to the actor only (backward(inputs=...)
        # skips the critics' weight gradients, which nobody would use).
        new_actions, log_prob = self.actor.sample(obs, self.generator)
        actor_loss = (alpha * log_prob - torch.min(*self.critic(obs, new_actions))).mean()
        self.optimizers["actor"].zero_grad(set_to_none=True)
        actor_loss.backward(inputs=params_of(self.actor))
        self.optimizers["actor"].step()

        # Temperature: raise alpha when the entropy is below its target, lower it when above.
        if c.autotune_alpha:
            alpha_loss = -(self.log_alpha * (log_prob.detach() + self.target_entropy)).mean()
            self.optimizers["alpha"].zero_grad(set_to_none=True)
            alpha_loss.backward()
            self.optimizers["alpha"].step()

        polyak_update(self.critic_target, self.critic, c.tau)
        self.record("critic_loss", critic_loss)
        self.record("actor_loss", actor_loss)
        self.record("alpha", alpha)

    def extra_state(self, include_buffer: bool) -> dict:
        return {**super().extra_state(include_buffer), "log_alpha": self.log_alpha.detach().clone()}

    def load_extra_state(self, state: dict) -> None:
        super().load_extra_state(state)
        with torch.no_grad():
            self.log_alpha.copy_(state["log_alpha"])
