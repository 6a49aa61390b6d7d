"""Self-imitation learning (Oh et al., 2018) as an add-on to PPO, exactly as the mobile-robot
source gives it ([sources: mobile robot], section 3.3)::

    after each PPO rollout:
        split the rollout into episodes; for each finished episode store (s_t, a_t, R_t),
            R_t = sum_k gamma^k r_{t+k}, in a ring buffer B (about 1e5 transitions)
        if |B| >= 5000: repeat 10 times:
            sample a batch of 128 (s, a, R) from B
            A+   = clip(max(0, R - V(s)), 0, 10)          only better-than-expected actions
            L_pi = -mean(A+ * log pi(a|s))
            L_V  = 0.5 * mean((V(s) - clip(R, -200, 200))^2)
            gradient step on L_pi + 0.5 * L_V (PPO's optimiser, global norm clipped to 0.5)
        log sil/p, sil/v, sil/n

PPO's own data collection and clipped updates are unchanged. The memory keeps raw observations and
normalises them when it samples (with ``normalize_obs`` on, the statistics move on while old steps
stay in memory). Use it with ``PPO(env, PPOConfig(sil=SILConfig()))``.

Options beyond the source, all off by default, for the instability that chapter 06
diagnoses (SIL imitates old, noisy actions, which widens the policy):

- ``imitate_std=False``: the imitation loss moves the mean only; the action spread stays PPO's;
- ``weight_schedule="linear"``: the SIL loss weight falls from 1 to 0 over training, so SIL
  speeds up the start and plain PPO finishes; ``schedule_end=0.25``: it reaches 0 a quarter of the
  way through, and plain PPO trains the remaining three quarters;
- ``successful_only=True``: the memory keeps only episodes that reached the goal, so the
  early steps of an episode that ended in a crash are never imitated, however well they paid;
- ``SILConfig.oh2018()``: SIL as its paper's PPO code gives it: prioritised replay by (R - V)+,
  importance weights, a one-sided value loss of weight 0.01, the SIL loss x0.1;
- ``imitate_executed=True``: the memory keeps the executed (clipped) action, not the Gaussian's sample;
- ``value_coef=0``: SIL leaves the critic to PPO (its value loss is still logged as ``sil/v``);
- ``separate_optimizer=True``: SIL steps with an Adam of its own, so that its large gradients
  (``sil/grad_norm`` against PPO's ``grad_norm``, both logged before clipping) do not fill the
  running second moments that scale PPO's steps.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import torch

from course_lib.agents.base import check_field_types
from course_lib.agents.buffers import SILBuffer
from course_lib.agents.networks import adam, clip_grad_norm


@dataclasses.dataclass
class SILConfig:
    """Self-imitation settings; every default is the source's ([sources: mobile robot], 3.3)."""

    gamma: float = 0.99  # discount of the stored returns R_t
    capacity: int = 100_000  # ring buffer size, "capacity ~1e5 transitions"
    min_size: int = 5000  # updates start once the buffer holds this many transitions
    updates_per_rollout: int = 10  # SIL gradient steps after each PPO rollout
    batch_size: int = 128
    advantage_clip: float = 10.0  # A+ is clipped to [0, advantage_clip]
    # The text clips target returns to [-200, 200]; its hyper-parameter list says "return clip = 10".
    # We follow the text (the equation), which the issue also quotes.
    return_clip: float = 200.0  # value targets are clipped to [-return_clip, return_clip]
    value_coef: float = 0.5  # L_SIL = L_pi + value_coef * L_V
    max_grad_norm: float = 0.5  # global-norm gradient clip
    # The source fits V to the stored returns both ways; Oh et al. (2018) only where R > V, so that old,
    # worse episodes do not drag V down against PPO's own targets. False: the source's.
    positive_value_only: bool = False
    # False: the imitation loss sees the Gaussian's std as a constant (it moves the mean only).
    imitate_std: bool = True
    # "linear": the SIL loss is weighted by 1 - progress / schedule_end (1 at the start, 0 from schedule_end on,
    # progress being step / total_steps).
    weight_schedule: str = "constant"
    schedule_end: float = 1.0
    # True: remember only episodes that reached the goal (info["is_success"] or info["success"]).
    successful_only: bool = False
    # Prioritised replay (Oh et al., 2018): sample steps in proportion to (R - V)+ ^ priority_alpha, weighted by
    # importance weights of exponent priority_beta. 0: uniform sampling, the source's.
    priority_alpha: float = 0.0
    priority_beta: float = 0.1
    # The SIL loss is multiplied by this (Oh et al.'s PPO+SIL code: 0.1; the source: 1).
    loss_weight: float = 1.0
    # True: SIL steps with an Adam of its own (PPO's step sizes). Shared (the source's), SIL's gradients, far larger
    # than PPO's normalised-advantage ones, fill Adam's running second moments, which then shrink PPO's steps.
    separate_optimizer: bool = False
    # True: the memory keeps the executed action, a Gaussian's sample clipped to the bounds [-1, 1], so that SIL never
    # pulls the mean towards a value beyond the bounds that acted the same as the bound itself.
    imitate_executed: bool = False

    @classmethod
    def oh2018(cls, **overrides: Any) -> SILConfig:
        """Self-imitation as Oh, Guo, Singh and Lee (ICML 2018) give it for PPO (their ppo2_sil code for
        MuJoCo): prioritised replay (alpha 0.6, beta 0.1), a one-sided value loss of weight 0.01, batch 512, a
        5e4-step memory, 10 updates per rollout, the SIL loss x0.1. Their advantage clip (1) is in units of
        their normalised reward; this course's SIL sees the env's reward, so the source's clip (10) stays."""
        base = dict(
            priority_alpha=0.6,
            priority_beta=0.1,
            value_coef=0.01,
            positive_value_only=True,
            batch_size=512,
            capacity=50_000,
            updates_per_rollout=10,
            loss_weight=0.1,
        )
        return cls(**{**base, **overrides})

    @classmethod
    def start_only(cls, **overrides: Any) -> SILConfig:
        """Self-imitation for the start of training only: the source's settings, with the SIL loss weighted
        1 -> 0 over the first quarter of training and plain PPO after it. On the mobile robot the source's
        SIL reaches 80 % sooner than PPO and then falls back; this keeps the head start and lets PPO finish
        (chapter 06, section 8; ``benchmarks/mobile_bounded.py``)."""
        return cls(**{"weight_schedule": "linear", "schedule_end": 0.25, **overrides})

    def __post_init__(self):
        self.validate()

    def validate(self) -> None:
        check_field_types(self)
        if self.batch_size > self.capacity:
            raise ValueError(
                f"SILConfig.batch_size = {self.batch_size!r} is invalid: it must not exceed capacity = "
                f"{self.capacity} (a batch is drawn from the SIL buffer)"
            )
        for name in ("capacity", "updates_per_rollout", "batch_size", "advantage_clip", "return_clip", "max_grad_norm"):
            if not getattr(self, name) > 0:
                raise ValueError(f"SILConfig.{name} = {getattr(self, name)!r} is invalid: it must be positive")
        if not 0.0 <= self.gamma <= 1.0:
            raise ValueError(f"SILConfig.gamma = {self.gamma!r} is invalid: it must lie in [0, 1]")
        if not 0 <= self.min_size <= self.capacity:
            raise ValueError(f"SILConfig.min_size = {self.min_size!r} is invalid: it must lie in [0, capacity]")
        if not 0.0 < self.schedule_end <= 1.0:
            raise ValueError(
                f"SILConfig.schedule_end = {self.schedule_end!r} is invalid: it must lie in (0, 1] (a fraction of training)"
            )
        if self.weight_schedule not in ("constant", "linear"):
            raise ValueError(
                f"SILConfig.weight_schedule = {self.weight_schedule!r} is invalid: use 'constant' or 'linear'"
            )
        for name in ("value_coef", "priority_alpha", "priority_beta", "loss_weight"):
            if getattr(self, name) < 0:
                raise ValueError(f"SILConfig.{name} = {getattr(self, name)!r} is invalid: it must be >= 0")


def sil_losses(
    log_prob: torch.Tensor,
    values: torch.Tensor,
    returns: torch.Tensor,
    advantage_clip: float,
    return_clip: float,
    positive_value_only: bool = False,
    weights: torch.Tensor | None = None,
) -> tuple:
    """The two SIL losses of a batch. Only positive advantages count: an action that did
    worse than expected (R < V) gets zero weight. The weight is a constant (no gradient
    flows through V into the policy loss). ``positive_value_only``: the value loss too counts
    only R > V (Oh et al., 2018), instead of the source's two-sided fit. ``weights``: per-sample
    importance weights (prioritised replay); None: all 1."""
    weights = torch.ones_like(returns) if weights is None else weights
    advantage = (returns - values).detach().clamp(0.0, advantage_clip)
    policy_loss = -(weights * advantage * log_prob).mean()
    target = returns.clamp(-return_clip, return_clip)
    error = target - values
    if positive_value_only:
        error = error.clamp(min=0.0)
    value_loss = 0.5 * (weights * error.pow(2)).mean()
    return policy_loss, value_loss


class SelfImitation:
    """The SIL stage of one PPO agent: its buffer and its extra updates."""

    def __init__(self, config: SILConfig, agent):
        self.config, self.agent = config, agent
        if not config.imitate_std and not hasattr(agent.actor, "log_std"):
            raise ValueError(
                "SILConfig.imitate_std=False needs a Gaussian policy (a continuous action space); "
                f"this agent's policy is a {type(agent.actor).__name__}"
            )
        self.buffer = SILBuffer(
            config.capacity, config.gamma, agent.observation_space.shape, agent.action_shape, agent.action_dtype
        )
        if config.separate_optimizer:  # the same parameter groups as PPO's optimiser, with statistics of its own
            main = agent.optimizers["main"]
            agent.optimizers["sil"] = adam(
                [{"params": g["params"], "lr": g["lr"]} for g in main.param_groups], 1e-3, eps=1e-5
            )

    def add_rollout(
        self,
        raw_obs: np.ndarray,
        actions: np.ndarray,
        rewards: np.ndarray,
        ends: np.ndarray,
        successes: np.ndarray | None = None,
    ) -> None:
        """One rollout, with the *raw* observations (they are normalised when sampled);
        ``successes[t, i]``: the episode that ended at (t, i) reached its goal."""
        if self.config.imitate_executed and getattr(self.agent.action_map, "bounded", False):
            actions = np.clip(actions, -1.0, 1.0)  # what ActionMap sent to the env, in the policy's units
        self.buffer.add_rollout(raw_obs, actions, rewards, ends, successes if self.config.successful_only else None)

    def update(self) -> None:
        c, agent = self.config, self.agent
        agent.record("sil/n", torch.tensor(float(self.buffer.size)))
        if self.buffer.size < max(c.min_size, 1):  # nothing to imitate before the first episode ends
            return
        progress = agent.step / max(1, agent.total_steps)
        weight = 1.0 if c.weight_schedule == "constant" else max(0.0, 1.0 - progress / c.schedule_end)
        weight *= c.loss_weight
        if weight == 0.0:
            return
        optimizer = agent.optimizers["sil" if c.separate_optimizer else "main"]
        for group, main_group in zip(optimizer.param_groups, agent.optimizers["main"].param_groups, strict=True):
            group["lr"] = main_group["lr"]  # PPO's schedule sets the step size of both
        params = [p for g in optimizer.param_groups for p in g["params"]]
        for _ in range(c.updates_per_rollout):
            obs, actions, returns, weights, idx = self.buffer.sample(
                c.batch_size, agent.rng, c.priority_alpha, c.priority_beta
            )
            # The memory holds raw observations, normalised here with today's statistics: a step stored
            # 100k steps ago, normalised then, would reach the networks on a scale they no longer use.
            obs = torch.as_tensor(agent.normalize(obs.numpy()), dtype=torch.float32)
            log_prob, _ = (
                agent.actor.log_prob_entropy(obs, actions)
                if c.imitate_std
                else agent.actor.log_prob_entropy(obs, actions, detach_std=True)
            )
            values = agent.critic(obs)
            policy_loss, value_loss = sil_losses(
                log_prob, values, returns, c.advantage_clip, c.return_clip, c.positive_value_only, weights
            )
            if c.priority_alpha > 0:  # a step's priority: its clipped advantage, as the policy loss weighs it
                self.buffer.update_priorities(idx, (returns - values).detach().clamp(0.0, c.advantage_clip).numpy())
            optimizer.zero_grad(set_to_none=True)
            (weight * (policy_loss + c.value_coef * value_loss)).backward()
            agent.record("sil/grad_norm", clip_grad_norm(params, c.max_grad_norm))  # before clipping
            optimizer.step()
            agent.record("sil/p", policy_loss)
            agent.record("sil/v", value_loss)
