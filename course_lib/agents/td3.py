"""Twin Delayed DDPG (Fujimoto et al., 2018).

Pseudocode (chapter 08)::

    repeat:
        a = clip(mu(s) + N(0, exploration_noise), -1, 1) (uniform random before learning_starts)
        store (s, a, r, s', terminated); sample a batch
        target policy smoothing: a' = clip(mu_target(s') + clip(N(0, target_noise), -c, c), -1, 1)
        twin critics:            y = r + gamma (1 - terminated) min_i Q_target_i(s', a')
                                 minimise sum_i (Q_i(s, a) - y)^2
        every policy_delay updates (delayed actor):
            maximise Q_1(s, mu(s));  mu_target, Q_target <- Polyak averages
            (optional, 0 in the paper: minus action_penalty * mu(s)^2 and preactivation_penalty * u(s)^2,
             u = mu before its tanh, which keep the actor off the flat ends of the tanh)

Continuous (Box) actions only, squashed into the bounds by tanh.
"""

from __future__ import annotations

import copy
import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from course_lib.agents.base import OffPolicyAgent, OffPolicyConfig
from course_lib.agents.checkpoint import flat_dim
from course_lib.agents.networks import DeterministicActor, TwinQ, adam, params_of, polyak_update


@dataclasses.dataclass
class TD3Config(OffPolicyConfig):
    """TD3 settings; defaults are the TD3 paper's (with stable-baselines3's batch and warm-up)."""

    learning_rate: float = 1e-3  # Adam step size, actor and critics
    hidden: tuple[int, ...] = (256, 256)
    tau: float = 0.005  # Polyak factor of the target networks
    policy_delay: int = 2  # critic updates per actor (and target) update
    exploration_noise: float = 0.1  # std of the Gaussian noise on actions while collecting
    target_noise: float = 0.2  # std of the target policy smoothing noise ...
    target_noise_clip: float = 0.5  # ... clipped to +-this
    activation: str = "relu"
    # weight of the actor's mean squared (normalised) action in its loss; 0: the paper's TD3. Nothing else keeps a
    # deterministic actor off the bounds of its tanh (SAC has its entropy term): see benchmarks/action_saturation.py
    action_penalty: float = 0.0
    # weight of the actor's mean squared output *before* its tanh; 0: the paper's TD3. Where that output is large the
    # tanh is flat, so the critic's gradient no longer reaches the actor and a thruster can stay off for good (the
    # underwater robot's bottom thruster: see the underwater TD3 row); a penalty on the action itself vanishes there too
    preactivation_penalty: float = 0.0

    def validate(self) -> None:
        super().validate()
        self._positive("learning_rate", "policy_delay")
        self._require("tau", 0 < self.tau <= 1, "must be in (0, 1]")
        for name in (
            "exploration_noise",
            "target_noise",
            "target_noise_clip",
            "action_penalty",
            "preactivation_penalty",
        ):
            self._require(name, getattr(self, name) >= 0, "must be >= 0")
        self._require("hidden", all(h > 0 for h in self.hidden), "sizes must be positive")


def smoothed_target_action(
    actor_target: Any,
    next_obs: np.ndarray,
    noise_std: float,
    noise_clip: float,
    generator: torch.Generator | None = None,
) -> Any:
    """Target policy smoothing: the target action plus clipped Gaussian noise, kept in [-1, 1],
    so the critic's target is an average over nearby actions, not a sharp peak."""
    action = actor_target(next_obs)
    noise = (torch.randn(action.shape, generator=generator, device=action.device) * noise_std).clamp(
        -noise_clip, noise_clip
    )
    return (action + noise).clamp(-1.0, 1.0)


class TD3(OffPolicyAgent):
    Config = TD3Config
    config: TD3Config
    algo = "TD3"
    action_spaces = (gym.spaces.Box,)
    wrong_action_space = (
        "TD3 needs continuous actions: use the env's continuous variant "
        "(e.g. course_lib/UnderwaterContinuous-v0), or DQN or PPO for discrete actions."
    )

    @classmethod
    def make_actor(cls, c: TD3Config, observation_space: gym.Space, action_space: gym.Space) -> DeterministicActor:
        return DeterministicActor(
            flat_dim(observation_space), flat_dim(action_space), c.hidden, c.activation, noise_std=c.exploration_noise
        )

    def build(self) -> None:
        c = self.config
        self.networks["actor"] = self.make_actor(c, self.observation_space, self.action_space)
        self.actor_target = self.networks["actor_target"] = copy.deepcopy(self.actor)
        self.critic = self.networks["critic"] = TwinQ(self.obs_dim, flat_dim(self.action_space), c.hidden, c.activation)
        self.critic_target = self.networks["critic_target"] = copy.deepcopy(self.critic)
        self.optimizers["actor"] = adam(self.actor.parameters(), c.learning_rate)
        self.optimizers["critic"] = adam(self.critic.parameters(), c.learning_rate)
        self.n_updates = 0
        self.build_replay()

    def update(self) -> None:
        c = self.config
        obs, actions, rewards, next_obs, terminated, discounts = self.sample()

        # Twin critics towards the smoothed, pessimistic target.
        with torch.no_grad():
            next_actions = smoothed_target_action(
                self.actor_target, next_obs, c.target_noise, c.target_noise_clip, self.generator
            )
            target = rewards + discounts * (1.0 - terminated) * torch.min(*self.critic_target(next_obs, next_actions))
        q1, q2 = self.critic(obs, actions)
        critic_loss = (q1 - target).pow(2).mean() + (q2 - target).pow(2).mean()
        self.optimizers["critic"].zero_grad(set_to_none=True)
        critic_loss.backward()
        self.optimizers["critic"].step()
        self.record("critic_loss", critic_loss)

        # Delayed actor and target updates.
        self.n_updates += 1
        if self.n_updates % c.policy_delay == 0:
            preactivation = self.actor.preactivation(obs)
            policy_actions = torch.tanh(preactivation)
            actor_loss = -self.critic.q1(obs, policy_actions).mean()
            if c.action_penalty:
                actor_loss = actor_loss + c.action_penalty * policy_actions.pow(2).mean()
            if c.preactivation_penalty:
                actor_loss = actor_loss + c.preactivation_penalty * preactivation.pow(2).mean()
            self.optimizers["actor"].zero_grad(set_to_none=True)
            actor_loss.backward(inputs=params_of(self.actor))  # the critic's weight gradients are not needed
            self.optimizers["actor"].step()
            polyak_update(self.actor_target, self.actor, c.tau)
            polyak_update(self.critic_target, self.critic, c.tau)
            self.record("actor_loss", actor_loss)

    def extra_state(self, include_buffer: bool) -> dict:
        return {**super().extra_state(include_buffer), "n_updates": self.n_updates}

    def load_extra_state(self, state: dict) -> None:
        super().load_extra_state(state)
        self.n_updates = state["n_updates"]
