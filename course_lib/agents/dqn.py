"""Deep Q-Network (Mnih et al., 2015), with an optional Double-DQN target (van Hasselt et al., 2016).

Pseudocode (chapter 04)::

    repeat:
        with probability epsilon take a random action, else argmax_a Q(s, a)
        store (s, a, r, s', terminated) in the replay buffer
        every train_freq steps, gradient_steps times:
            sample a batch;  y = r + gamma * (1 - terminated) * max_a' Q_target(s', a')
            (Double DQN:     y = r + gamma * (1 - terminated) * Q_target(s', argmax_a' Q(s', a')))
            minimise Huber(Q(s, a) - y)
        every target_update_interval steps: Q_target <- Q
    epsilon decays linearly from epsilon_start to epsilon_end over exploration_fraction of training

Discrete actions only; a continuous robot needs ``course_lib.envs.wrappers.DiscretizeAction``.
On a MultiDiscrete space (``DiscretizeAction(mode="branches")``: one choice per joint) the
Q-network has one head per branch (``BranchingQNetwork``, Tavakoli et al.'s action branching):
each branch is greedy on its own Q_d, and every branch learns toward one shared target, the
mean over branches of their next values::

    y = r + gamma * (1 - terminated) * mean_d Q_target_d(s', argmax_a Q_d(s', a))
    minimise mean_d Huber(Q_d(s, a_d) - y)
"""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np
import torch
import torch.nn.functional as F

from course_lib.agents.base import OffPolicyAgent, OffPolicyConfig
from course_lib.agents.checkpoint import flat_dim
from course_lib.agents.networks import (
    BranchingQNetwork,
    DiscreteQNetwork,
    adam,
    clip_grad_norm,
    params_of,
    polyak_update,
)


@dataclasses.dataclass
class DQNConfig(OffPolicyConfig):
    """DQN settings. The defaults are rl-baselines3-zoo's tuned CartPole-v1 values, which also
    suit small robot tasks; the underwater source's settings are its rows' (``experiments/underwater.py``)."""

    learning_rate: float = 2.3e-3  # Adam step size
    buffer_size: int = 100_000
    batch_size: int = 64
    learning_starts: int = 1000
    gamma: float = 0.99
    train_freq: int = 256  # collect this many steps, then ...
    gradient_steps: int = 128  # ... take this many gradient steps
    target_update_interval: int = 10  # env steps between target-network updates
    tau: float = 1.0  # 1: copy the online network; < 1: Polyak averaging
    epsilon_start: float = 1.0  # exploration probability at the start ...
    epsilon_end: float = 0.04  # ... decays linearly to this ...
    exploration_fraction: float = 0.16  # ... over this fraction of the training steps
    double_dqn: bool = False  # pick the next action with the online net, evaluate it with the target
    huber: bool = True  # Huber (smooth L1) loss; False: squared error
    max_grad_norm: float = 10.0  # global gradient-norm clip
    hidden: tuple[int, ...] = (256, 256)
    activation: str = "relu"

    def validate(self) -> None:
        super().validate()
        self._positive("learning_rate", "target_update_interval", "max_grad_norm")
        self._probability("tau", "epsilon_start", "epsilon_end", "exploration_fraction")
        self._require("tau", self.tau > 0, "must be in (0, 1]")
        self._require("hidden", all(h > 0 for h in self.hidden), "sizes must be positive")


class DQN(OffPolicyAgent):
    Config = DQNConfig
    config: DQNConfig
    algo = "DQN"
    action_spaces = (gym.spaces.Discrete, gym.spaces.MultiDiscrete)
    wrong_action_space = (
        "DQN chooses among a finite set of actions: wrap a continuous env with "
        "course_lib.envs.wrappers.DiscretizeAction, or use PPO, SAC or TD3."
    )

    @classmethod
    def make_actor(cls, c: DQNConfig, observation_space: gym.Space, action_space: gym.Space) -> Any:
        if isinstance(action_space, gym.spaces.MultiDiscrete):
            return BranchingQNetwork(
                flat_dim(observation_space), action_space.nvec, c.hidden, c.activation, c.epsilon_end
            )
        return DiscreteQNetwork(
            flat_dim(observation_space), int(action_space.n), c.hidden, c.activation, epsilon=c.epsilon_end
        )

    def build(self) -> None:
        c = self.config
        self.q = self.networks["actor"] = self.make_actor(c, self.observation_space, self.action_space)
        self.q_target = self.networks["q_target"] = self.make_actor(c, self.observation_space, self.action_space)
        self.q_target.load_state_dict(self.q.state_dict())
        self.optimizers["q"] = adam(self.q.parameters(), c.learning_rate)
        self.build_replay()

    def epsilon(self) -> float:
        c = self.config
        progress = self.step / max(1.0, c.exploration_fraction * self.total_steps)
        return c.epsilon_start + min(1.0, progress) * (c.epsilon_end - c.epsilon_start)

    def explore(self, raw_obs: np.ndarray) -> Any:
        # One choice per env, or per env and branch (each branch explores on its own).
        shape = (self.num_envs, flat_dim(self.action_space)) if self.branched else (self.num_envs,)
        choices = self.action_space.nvec[0] if self.branched else self.n_actions
        explore = self.rng.random(shape) < self.epsilon()
        if explore.all():  # no need to evaluate the network
            return self.rng.integers(0, choices, shape)
        with torch.inference_mode():  # acting: the action goes to numpy, never to autograd
            greedy = self.q(self.obs_tensor(raw_obs)).argmax(-1).cpu().numpy()
        return np.where(explore, self.rng.integers(0, choices, shape), greedy)

    def update(self) -> None:
        c = self.config
        obs, actions, rewards, next_obs, terminated, discounts = self.sample()
        with torch.no_grad():
            next_q = self.q_target(next_obs)
            if c.double_dqn:
                best = self.q(next_obs).argmax(-1, keepdim=True)
                next_value = next_q.gather(-1, best).squeeze(-1)
            else:
                next_value = next_q.max(-1).values
            if self.branched:  # one target for every branch: the mean of the branches' next values
                next_value = next_value.mean(-1)
            target = rewards + discounts * (1.0 - terminated) * next_value
        q_taken = self.q(obs).gather(-1, actions.unsqueeze(-1)).squeeze(-1)  # (batch,) or (batch, branches)
        if self.branched:
            target = target.unsqueeze(-1).expand_as(q_taken)
        loss = F.smooth_l1_loss(q_taken, target) if c.huber else F.mse_loss(q_taken, target)

        self.optimizers["q"].zero_grad(set_to_none=True)
        loss.backward()
        clip_grad_norm(params_of(self.q), c.max_grad_norm)
        self.optimizers["q"].step()
        self.record("q_loss", loss)

    def after_step(self) -> None:
        if (self.step // self.num_envs) % self.config.target_update_interval == 0:
            polyak_update(self.q_target, self.q, self.config.tau)
