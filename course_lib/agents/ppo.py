"""Proximal Policy Optimisation (Schulman et al., 2017), for discrete and continuous actions.

Pseudocode (chapter 05, and the humanoid [sources: humanoid])::

    repeat:
        collect n_steps steps in each env with the current policy
        compute advantages with GAE, and returns = advantages + values
        for each epoch:
            for each of num_minibatches minibatches:
                ratio  = pi_new(a|s) / pi_old(a|s)
                L_clip = min(ratio * A, clip(ratio, 1 - eps, 1 + eps) * A)
                loss   = -L_clip + c1 * L_value - c2 * entropy
                gradient step (global norm clipped)
        [optionally: self-imitation updates, see sil.py]

Use it as ``PPO(env, PPOConfig(...))``; ``PPOConfig(sil=SILConfig())`` adds self-imitation.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from course_lib.agents.base import Agent, AgentConfig
from course_lib.agents.buffers import RolloutBuffer
from course_lib.agents.networks import ValueNetwork, adam, clip_grad_norm
from course_lib.agents.on_policy import collect_rollout, policy_network, rollout_advantages
from course_lib.agents.sil import SelfImitation, SILConfig


@dataclasses.dataclass
class PPOConfig(AgentConfig):
    """PPO settings. Defaults are stable-baselines3's (a sound start for most tasks)."""

    learning_rate: float = 3e-4  # Adam step size (the critic's too unless critic_learning_rate is set)
    critic_learning_rate: float | None = None  # a separate critic step size (underwater source: 1e-3)
    lr_schedule: str = "constant"  # "constant", "linear" (decay to 0) or "adaptive" (KL-driven, see below)
    desired_kl: float = 0.01  # adaptive: shrink the step when the KL to the old policy is above 2x this ...
    adaptive_lr_factor: float = 1.5  # ... by this factor, grow it when below half of it
    adaptive_lr_bounds: tuple[float, float] = (1e-5, 1e-2)  # adaptive: the step size stays in this range
    n_steps: int = 2048  # steps per env per rollout
    num_epochs: int = 10  # passes over each rollout
    num_minibatches: int = 32  # minibatches per pass (minibatch size = n_steps * num_envs / this)
    gamma: float = 0.99  # discount factor
    gae_lambda: float = 0.95  # GAE lambda: bias (0) vs variance (1) of the advantage
    clip_coef: float = 0.2  # epsilon of the clipped surrogate
    anneal_clip: bool = False  # decay clip_coef linearly to 0 with training progress
    value_coef: float = 0.5  # c1: weight of the value loss
    entropy_coef: float = 0.0  # c2: weight of the entropy bonus
    max_grad_norm: float = 0.5  # global gradient-norm clip
    normalize_advantages: bool = True  # advantages -> zero mean, unit std per minibatch
    actor_hidden: tuple[int, ...] = (64, 64)  # hidden layer sizes of the policy network
    critic_hidden: tuple[int, ...] = (64, 64)  # hidden layer sizes of the value network
    activation: str = "tanh"
    log_std_init: float = 0.0  # continuous actions: initial log std of the Gaussian
    # Continuous actions: "gaussian", an unbounded Gaussian whose samples the env's bounds clip (sb3's and
    # the sources'), or "tanh", a tanh-squashed Gaussian whose actions lie inside the bounds, so the
    # action scored is the one executed (see TanhGaussianPolicy and benchmarks/mobile_bounded.py).
    action_dist: str = "gaussian"
    # Continuous actions: (start, end) makes the Gaussian's std a schedule instead of a learned vector: it
    # falls log-linearly from start to end over training, so exploration is wide early and the sampled
    # policy ends close to the deterministic one that is evaluated. None: the std is learned (sb3's).
    std_schedule: tuple[float, float] | None = None
    sil: SILConfig | None = None  # self-imitation add-on ([sources: mobile robot], 3.3); None: off

    def __post_init__(self):
        if isinstance(self.sil, dict):  # read back from a checkpoint
            self.sil = SILConfig(**self.sil)
        super().__post_init__()

    def validate(self) -> None:
        super().validate()
        self._positive(
            "learning_rate", "n_steps", "num_epochs", "num_minibatches", "clip_coef", "max_grad_norm", "desired_kl"
        )
        self._require("adaptive_lr_factor", self.adaptive_lr_factor > 1, "must be greater than 1")
        self._require(
            "critic_learning_rate",
            self.critic_learning_rate is None or self.critic_learning_rate > 0,
            "must be None or positive",
        )
        self._require(
            "lr_schedule",
            self.lr_schedule in ("constant", "linear", "adaptive"),
            "must be 'constant', 'linear' or 'adaptive'",
        )
        self._probability("gamma", "gae_lambda")
        self._require("value_coef", self.value_coef >= 0, "must be >= 0")
        self._require("entropy_coef", self.entropy_coef >= 0, "must be >= 0")
        self._require(
            "num_minibatches",
            self.n_steps * self.num_envs >= self.num_minibatches,
            f"must not exceed n_steps * num_envs = {self.n_steps * self.num_envs}",
        )
        lo, hi = self.adaptive_lr_bounds
        self._require("adaptive_lr_bounds", 0 < lo <= hi, "must be (low, high) with 0 < low <= high")
        self._require("actor_hidden", all(h > 0 for h in self.actor_hidden), "sizes must be positive")
        self._require("critic_hidden", all(h > 0 for h in self.critic_hidden), "sizes must be positive")
        self._require("activation", self.activation in ("tanh", "relu", "elu", "silu"), "must be tanh/relu/elu/silu")
        self._require("action_dist", self.action_dist in ("gaussian", "tanh"), "must be 'gaussian' or 'tanh'")
        if self.std_schedule is not None:
            self._require(
                "std_schedule",
                len(self.std_schedule) == 2 and all(s > 0 for s in self.std_schedule),
                "must be None or (start, end) with both stds positive",
            )
        if self.sil is not None:
            self.sil.validate()


def clipped_surrogate_loss(ratio: torch.Tensor, advantages: torch.Tensor, clip_coef: float) -> torch.Tensor:
    """-E[min(ratio * A, clip(ratio, 1 - eps, 1 + eps) * A)]: no gain from moving the ratio
    beyond the clip range in the direction the advantage favours."""
    unclipped = ratio * advantages
    clipped = ratio.clamp(1.0 - clip_coef, 1.0 + clip_coef) * advantages
    return -torch.min(unclipped, clipped).mean()


class PPO(Agent):
    Config = PPOConfig
    config: PPOConfig
    algo = "PPO"

    @classmethod
    def make_actor(cls, c: PPOConfig, observation_space: gym.Space, action_space: gym.Space) -> Any:
        return policy_network(c, observation_space, action_space)

    def build(self) -> None:
        c = self.config
        self.networks["actor"] = self.make_actor(c, self.observation_space, self.action_space)
        self.critic = self.networks["critic"] = ValueNetwork(self.obs_dim, c.critic_hidden, c.activation)
        self.optimizers["main"] = adam(
            [
                {"params": self.actor.parameters(), "lr": c.learning_rate},
                {"params": self.critic.parameters(), "lr": c.critic_learning_rate or c.learning_rate},
            ],
            c.learning_rate,
            eps=1e-5,
        )
        self.base_lrs = [g["lr"] for g in self.optimizers["main"].param_groups]
        self.lr_scale = 1.0  # the adaptive schedule's multiplier, kept in checkpoints
        self.buffer = RolloutBuffer(
            c.n_steps, c.num_envs, self.observation_space.shape, self.action_shape, self.action_dtype
        )
        self.sil = None if c.sil is None else SelfImitation(c.sil, self)
        if c.std_schedule is not None:
            if not hasattr(self.actor, "log_std"):
                raise ValueError("PPOConfig.std_schedule needs continuous actions (a Gaussian policy)")
            self.actor.log_std.requires_grad_(False)  # set by set_std, never by a gradient
            self.set_std()

    def set_std(self) -> None:
        """The scheduled std: start * (end / start) ** progress, progress = step / total_steps."""
        schedule = self.config.std_schedule
        assert schedule is not None  # build() calls set_std only when a schedule is set
        start, end = schedule
        progress = min(1.0, self.step / max(1, self.total_steps))
        self.actor.log_std.fill_(float(np.log(start) + progress * (np.log(end) - np.log(start))))

    def set_learning_rate(self) -> None:
        if self.config.lr_schedule == "linear":
            self.lr_scale = max(0.0, 1.0 - self.step / max(1, self.total_steps))
        for group, base in zip(self.optimizers["main"].param_groups, self.base_lrs, strict=True):
            group["lr"] = base * self.lr_scale

    def adapt_learning_rate(self, approx_kl: float) -> None:
        """KL-adaptive step size: the humanoid source's "learning rate 1e-5 (adaptive)"."""
        c = self.config
        if approx_kl > 2.0 * c.desired_kl:
            self.lr_scale /= c.adaptive_lr_factor
        elif approx_kl < 0.5 * c.desired_kl:
            self.lr_scale *= c.adaptive_lr_factor
        lo, hi = c.adaptive_lr_bounds
        self.lr_scale = float(np.clip(self.lr_scale, lo / self.base_lrs[0], hi / self.base_lrs[0]))
        self.set_learning_rate()

    def iteration(self, max_steps: int) -> None:
        """One rollout and its updates (the last rollout may run past ``total_steps``)."""
        c = self.config
        # 1. Collect a rollout with the current policy (the critic is evaluated afterwards, in one batch).
        if c.std_schedule is not None:
            self.set_std()
        raw, successes = collect_rollout(self, keep_raw=self.sil is not None)

        # 2. Old log-probabilities, values, and GAE advantages of the whole rollout.
        obs, actions, old_log_prob, advantages, returns = rollout_advantages(self)

        # 3. Epochs x minibatches of clipped-surrogate updates.
        self.set_learning_rate()
        clip = c.clip_coef * (max(0.0, 1.0 - self.step / max(1, self.total_steps)) if c.anneal_clip else 1.0)
        params = [p for g in self.optimizers["main"].param_groups for p in g["params"]]
        n = len(advantages)
        for _ in range(c.num_epochs):
            order = torch.randperm(n, generator=self.generator)
            for idx in order.chunk(c.num_minibatches):
                mb_obs = obs[idx]
                log_prob, entropy = self.actor.log_prob_entropy(mb_obs, actions[idx])
                log_ratio = log_prob - old_log_prob[idx]
                ratio = log_ratio.exp()
                adv = advantages[idx]
                if c.normalize_advantages and len(idx) > 1:
                    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
                policy_loss = clipped_surrogate_loss(ratio, adv, clip)
                value_loss = (self.critic(mb_obs) - returns[idx]).pow(2).mean()
                loss = policy_loss + c.value_coef * value_loss - c.entropy_coef * entropy.mean()

                self.optimizers["main"].zero_grad(set_to_none=True)
                loss.backward()
                grad_norm = clip_grad_norm(params, c.max_grad_norm)
                self.optimizers["main"].step()

                approx_kl = ((ratio - 1.0) - log_ratio).mean().detach()  # k3 estimator of KL(old || new)
                if c.lr_schedule == "adaptive":
                    self.adapt_learning_rate(approx_kl.item())
                self.record("policy_loss", policy_loss)
                self.record("value_loss", value_loss)
                self.record("entropy", entropy.mean())
                self.record("approx_kl", approx_kl)
                self.record("grad_norm", grad_norm)  # before clipping

        # 4. Self-imitation (if configured): extra updates on the best past episodes.
        if self.sil is not None:
            assert raw is not None  # collect_rollout kept the raw observations for SIL (keep_raw)
            self.sil.add_rollout(raw, self.buffer.actions, self.buffer.rewards, self.buffer.ends, successes)
            self.sil.update()

    def extra_state(self, include_buffer: bool) -> dict:
        state: dict[str, Any] = {"lr_scale": self.lr_scale}
        if self.sil is not None and include_buffer:
            state["sil"] = self.sil.buffer.state_dict()
        return state

    def load_extra_state(self, state: dict) -> None:
        self.lr_scale = state.get("lr_scale", 1.0)
        if self.sil is not None and "sil" in state:
            self.sil.buffer.load_state_dict(state["sil"])
