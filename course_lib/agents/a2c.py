"""Advantage actor-critic, A2C (Mnih et al., 2016, synchronous form), the rung between REINFORCE and PPO.

Pseudocode (chapter 05)::

    repeat:
        collect n_steps steps in each env with the current policy
        compute advantages with GAE, and returns = advantages + values
        loss = -mean(log pi(a|s) * A) + c1 * mean((V(s) - return)^2) - c2 * entropy
        one gradient step (global norm clipped)

From REINFORCE it keeps the score-function gradient, but replaces the whole-episode return with a
learned critic's advantage over a short rollout (bootstrapped: lower variance, some bias). PPO then
reuses each rollout for several epochs of minibatch steps, which a plain policy gradient cannot do
safely: after the first step the data come from an older policy, so PPO weights each sample by the
ratio pi_new / pi_old (importance sampling) and clips it (a trust region without TRPO's constraint).
A2C is PPO with one epoch, one minibatch and no ratio: it shares PPO's networks, rollout and
advantages (``course_lib.agents.on_policy``) and differs only in :meth:`A2C.iteration`.

Defaults are stable-baselines3's A2C (n_steps 5, lr 7e-4, lambda 1, value weight 0.5, gradient-norm
clip 0.5, no advantage normalisation), but with Adam instead of RMSprop.
"""

from __future__ import annotations

import dataclasses

from course_lib.agents.networks import clip_grad_norm
from course_lib.agents.on_policy import collect_rollout, rollout_advantages
from course_lib.agents.ppo import PPO, PPOConfig


@dataclasses.dataclass
class A2CConfig(PPOConfig):
    """A2C settings: PPO's fields, with one epoch of one minibatch per rollout (the clip is unused)."""

    learning_rate: float = 7e-4
    n_steps: int = 5
    num_epochs: int = 1
    num_minibatches: int = 1
    gae_lambda: float = 1.0  # n-step returns: sb3's A2C default
    normalize_advantages: bool = False

    def validate(self) -> None:
        super().validate()
        self._require("num_epochs", self.num_epochs == 1, "must be 1: A2C takes one step per rollout")
        self._require("num_minibatches", self.num_minibatches == 1, "must be 1: A2C steps on the whole rollout")
        self._require("sil", self.sil is None, "self-imitation is PPO's option (PPOConfig(sil=...))")


class A2C(PPO):
    Config = A2CConfig
    config: A2CConfig
    algo = "A2C"

    def iteration(self, max_steps: int) -> None:
        """One rollout and one gradient step on all of it."""
        c = self.config
        if c.std_schedule is not None:
            self.set_std()
        collect_rollout(self)
        batch = rollout_advantages(self)
        adv = batch.advantages
        if c.normalize_advantages and len(adv) > 1:
            adv = (adv - adv.mean()) / (adv.std() + 1e-8)

        self.set_learning_rate()
        log_prob, entropy = self.actor.log_prob_entropy(batch.obs, batch.actions)
        policy_loss = -(log_prob * adv).mean()  # the policy gradient with the critic's advantage
        value_loss = (self.critic(batch.obs) - batch.returns).pow(2).mean()
        loss = policy_loss + c.value_coef * value_loss - c.entropy_coef * entropy.mean()
        self.optimizers["main"].zero_grad(set_to_none=True)
        loss.backward()
        params = [p for g in self.optimizers["main"].param_groups for p in g["params"]]
        grad_norm = clip_grad_norm(params, c.max_grad_norm)
        self.optimizers["main"].step()
        self.record("policy_loss", policy_loss)
        self.record("value_loss", value_loss)
        self.record("entropy", entropy.mean())
        self.record("grad_norm", grad_norm)
