"""The networks every agent is built from: an MLP builder, five policies, Q and value nets.

All policies act in a *normalised* action space: a discrete index ``0..n-1``, or a
vector in ``[-1, 1]^d`` that the agent scales to the environment's bounds. Every
acting network has the same method ``act(obs, deterministic, generator)``, so that
``course_lib.load_policy`` can run any of them.

Sampling takes an explicit ``torch.Generator`` (the agent's own), so that a run is
reproducible whatever else uses torch's global random state.
"""

from __future__ import annotations

import itertools
import math
import weakref
from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

ACTIVATIONS = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU, "silu": nn.SiLU}
LOG_2PI = math.log(2.0 * math.pi)


class MLP(nn.Sequential):
    """``nn.Sequential`` whose forward calls each layer's ``forward`` itself: the same arithmetic,
    without ``nn.Module.__call__``'s hook dispatch per layer. For the small networks and batches of
    robot control that dispatch is a large share of the time (DQN acting on one observation, or
    learning from batches of 32: benchmarks/agents_vs_sb3.py). Hooks on the layers inside do not fire."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        for layer in self._modules.values():
            x = layer.forward(x)  # type: ignore[union-attr]
        return x


def mlp(
    in_dim: int,
    hidden: tuple[int, ...],
    out_dim: int,
    activation: str = "tanh",
    orthogonal: bool = False,
    out_gain: float = 1.0,
) -> MLP:
    """Linear -> activation -> ... -> Linear. ``orthogonal`` uses the PPO initialisation
    (gain sqrt(2) on hidden layers, ``out_gain`` on the last), as in stable-baselines3."""
    layers = hidden_layers(in_dim, hidden, activation)
    layers.append(nn.Linear(hidden[-1] if hidden else in_dim, out_dim))
    if orthogonal:
        linears = [m for m in layers if isinstance(m, nn.Linear)]
        for i, layer in enumerate(linears):
            nn.init.orthogonal_(layer.weight, gain=out_gain if i == len(linears) - 1 else math.sqrt(2))
            nn.init.zeros_(layer.bias)
    return MLP(*layers)


def hidden_layers(in_dim: int, hidden: tuple[int, ...], activation: str) -> list[nn.Module]:
    """Linear -> activation for each hidden size: an MLP's body, without its output layer."""
    sizes = (in_dim, *hidden)
    layers: list[nn.Module] = []
    for a, b in itertools.pairwise(sizes):
        layers += [nn.Linear(a, b), ACTIVATIONS[activation]()]
    return layers


def epsilon_greedy(q: torch.Tensor, epsilon: float, deterministic: bool, generator: Any) -> Any:
    """The argmax over the last axis of ``q``, or with probability ``epsilon`` (when not
    ``deterministic``) a uniformly random choice instead, drawn for each entry on its own."""
    greedy = q.argmax(-1)
    if deterministic or epsilon == 0:
        return greedy
    explore = torch.rand(greedy.shape, generator=generator, device=greedy.device) < epsilon
    random = torch.randint(q.shape[-1], greedy.shape, generator=generator, device=greedy.device)
    return torch.where(explore, random, greedy)


# ----------------------------------------------------------------------------- policies
class CategoricalPolicy(nn.Module):
    """pi(a|s) = softmax(logits(s)) over ``n`` discrete actions (PPO on discrete spaces)."""

    def __init__(self, obs_dim: int, n_actions: int, hidden=(64, 64), activation="tanh"):
        super().__init__()
        self.net = mlp(obs_dim, hidden, n_actions, activation, orthogonal=True, out_gain=0.01)

    def act(self, obs: torch.Tensor, deterministic: bool = False, generator: torch.Generator | None = None) -> Any:
        logits = self.net(obs)
        if deterministic:
            return logits.argmax(-1)
        return torch.multinomial(torch.softmax(logits, -1), 1, generator=generator).squeeze(-1)

    def log_prob_entropy(self, obs: torch.Tensor, actions: torch.Tensor) -> tuple:
        log_p = torch.log_softmax(self.net(obs), -1)
        entropy = -(log_p.exp() * log_p).sum(-1)
        return log_p.gather(-1, actions.long().unsqueeze(-1)).squeeze(-1), entropy


class GaussianPolicy(nn.Module):
    """pi(a|s) = N(mean(s), diag(exp(log_std))^2), log_std a learned vector independent of s
    (PPO on continuous spaces). Samples are unbounded; the agent clips them to [-1, 1]."""

    def __init__(self, obs_dim: int, act_dim: int, hidden=(64, 64), activation="tanh", log_std_init=0.0):
        super().__init__()
        self.net = mlp(obs_dim, hidden, act_dim, activation, orthogonal=True, out_gain=0.01)
        self.log_std = nn.Parameter(torch.full((act_dim,), float(log_std_init)))

    def act(self, obs: torch.Tensor, deterministic: bool = False, generator: torch.Generator | None = None) -> Any:
        mean = self.net(obs)
        if deterministic:
            return mean
        return mean + self.log_std.exp() * torch.randn(mean.shape, generator=generator, device=mean.device)

    def log_prob_entropy(self, obs: torch.Tensor, actions: torch.Tensor, detach_std: bool = False) -> tuple:
        """log pi(a|s) and the entropy. ``detach_std``: treat the std as a constant, so a loss
        on log pi moves the mean only (self-imitation's ``imitate_std=False``)."""
        mean, log_std = self.net(obs), (self.log_std.detach() if detach_std else self.log_std)
        z = (actions - mean) / log_std.exp()
        log_p = (-0.5 * z.pow(2) - log_std - 0.5 * LOG_2PI).sum(-1)
        entropy = (0.5 + 0.5 * LOG_2PI + log_std).sum().expand(mean.shape[:-1])
        return log_p, entropy


class TanhGaussianPolicy(GaussianPolicy):
    """a = tanh(u), u ~ N(mean(s), diag(exp(log_std))^2), log_std a learned vector (PPO's
    ``action_dist="tanh"``). Every action lies inside [-1, 1], so the action PPO and SIL score
    is the one the robot executes, and the deterministic action tanh(mean) saturates only
    smoothly, where the plain Gaussian's clip(mean) sits at the bound whenever |mean| > 1.

    ``log_prob_entropy`` takes the executed action a and recovers u = atanh(a) (a clamped just
    inside the bounds, as float32 rounds tanh(u) to +-1 beyond |u| ~ 9); the log-probability
    carries the change-of-variables term of ``squashed_log_prob``. The squashed distribution's
    entropy has no closed form: the entropy returned is that of u (for an entropy bonus)."""

    EPS = 1e-6  # |a| <= 1 - EPS before atanh: u stays within +-7.25

    def act(self, obs: torch.Tensor, deterministic: bool = False, generator: torch.Generator | None = None) -> Any:
        return torch.tanh(super().act(obs, deterministic, generator))

    def log_prob_entropy(self, obs: torch.Tensor, actions: torch.Tensor, detach_std: bool = False) -> tuple:
        mean, log_std = self.net(obs), (self.log_std.detach() if detach_std else self.log_std)
        u = torch.atanh(actions.clamp(-1.0 + self.EPS, 1.0 - self.EPS))
        log_std = log_std.expand(mean.shape)
        log_p = squashed_log_prob(u, (u - mean) / log_std.exp(), log_std)
        entropy = (0.5 + 0.5 * LOG_2PI + log_std).sum(-1)
        return log_p, entropy


class SquashedGaussianPolicy(nn.Module):
    """a = tanh(u), u ~ N(mean(s), std(s)^2) (SAC). The tanh keeps actions in [-1, 1]; its
    log-probability needs the change-of-variables correction in ``squashed_log_prob``."""

    LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0  # the usual SAC bounds, as in stable-baselines3

    def __init__(self, obs_dim: int, act_dim: int, hidden=(256, 256), activation="relu"):
        super().__init__()
        self.net = mlp(obs_dim, hidden, 2 * act_dim, activation)

    def _mean_log_std(self, obs):
        mean, log_std = self.net(obs).chunk(2, dim=-1)
        return mean, log_std.clamp(self.LOG_STD_MIN, self.LOG_STD_MAX)

    def sample(self, obs: torch.Tensor, generator: torch.Generator | None = None) -> tuple:
        """A reparameterised sample (gradients flow through it) and its log-probability."""
        mean, log_std = self._mean_log_std(obs)
        noise = torch.randn(mean.shape, generator=generator, device=mean.device)
        u = mean + log_std.exp() * noise
        return torch.tanh(u), squashed_log_prob(u, noise, log_std)

    def act(self, obs: torch.Tensor, deterministic: bool = False, generator: torch.Generator | None = None) -> Any:
        mean, log_std = self._mean_log_std(obs)
        if deterministic:
            return torch.tanh(mean)
        return torch.tanh(mean + log_std.exp() * torch.randn(mean.shape, generator=generator, device=mean.device))


def squashed_log_prob(u: torch.Tensor, noise: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """log pi(tanh(u)) = log N(u) - sum log(1 - tanh(u)^2).

    ``noise = (u - mean) / std``. The correction uses the identity
    log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2u)), which stays finite for large |u|.
    """
    gaussian = (-0.5 * noise.pow(2) - log_std - 0.5 * LOG_2PI).sum(-1)
    correction = (2.0 * (math.log(2.0) - u - F.softplus(-2.0 * u))).sum(-1)
    return gaussian - correction


class DeterministicActor(nn.Module):
    """a = tanh(mu(s)) (TD3). Acting stochastically adds Gaussian noise of std ``noise_std``."""

    def __init__(self, obs_dim: int, act_dim: int, hidden=(256, 256), activation="relu", noise_std=0.1):
        super().__init__()
        self.net = mlp(obs_dim, hidden, act_dim, activation)
        self.noise_std = noise_std

    def forward(self, obs: torch.Tensor) -> Any:
        return torch.tanh(self.preactivation(obs))

    def preactivation(self, obs: torch.Tensor) -> Any:
        """mu(s) before the tanh: where it is large, tanh is flat and the actor's gradient vanishes."""
        return self.net(obs)

    def act(self, obs: torch.Tensor, deterministic: bool = False, generator: torch.Generator | None = None) -> Any:
        a = self(obs)
        if deterministic or self.noise_std == 0:
            return a
        return (a + self.noise_std * torch.randn(a.shape, generator=generator, device=a.device)).clamp(-1.0, 1.0)


# ----------------------------------------------------------------------------- critics
class DiscreteQNetwork(nn.Module):
    """Q(s, .) for every discrete action at once (DQN). Acting is greedy, or epsilon-greedy."""

    def __init__(self, obs_dim: int, n_actions: int, hidden=(64, 64), activation="relu", epsilon=0.0):
        super().__init__()
        self.net = mlp(obs_dim, hidden, n_actions, activation)
        self.epsilon = epsilon  # used only when acting with deterministic=False

    def forward(self, obs: torch.Tensor) -> Any:
        return self.net(obs)

    def act(self, obs: torch.Tensor, deterministic: bool = False, generator: torch.Generator | None = None) -> Any:
        return epsilon_greedy(self(obs), self.epsilon, deterministic, generator)


class BranchingQNetwork(nn.Module):
    """Q_d(s, .) for each branch d of a factorised action (DQN on a MultiDiscrete space; Tavakoli,
    Pardo and Kormushev's action branching, docs/sources.md): one choice per joint instead of one
    among every combination. 18 joints with 5 levels each are 18 x 5 = 90 outputs where a flat
    Q-head would need 5^18 (about 4 x 10^12).

    A shared trunk, then the dueling form per branch: Q_d(s, a_d) = V(s) + A_d(s, a_d) - mean_a A_d(s, a),
    so the state's value is learned once for all branches."""

    def __init__(self, obs_dim: int, nvec: Any, hidden=(256, 256), activation="relu", epsilon=0.0):
        super().__init__()
        nvec = [int(n) for n in nvec]
        if len(set(nvec)) != 1:
            raise ValueError(f"every branch must have the same number of choices, got {nvec}")
        self.branches, self.choices = len(nvec), nvec[0]
        self.trunk = MLP(*hidden_layers(obs_dim, hidden, activation))
        width = hidden[-1] if hidden else obs_dim
        self.value = nn.Linear(width, 1)
        self.advantages = nn.Linear(width, self.branches * self.choices)
        self.epsilon = epsilon  # used only when acting with deterministic=False

    def forward(self, obs: torch.Tensor) -> Any:
        """(batch, branches, choices)."""
        h = self.trunk(obs)
        adv = self.advantages(h).unflatten(-1, (self.branches, self.choices))
        return self.value(h).unsqueeze(-1) + adv - adv.mean(-1, keepdim=True)

    def act(self, obs: torch.Tensor, deterministic: bool = False, generator: torch.Generator | None = None) -> Any:
        return epsilon_greedy(self(obs), self.epsilon, deterministic, generator)  # each branch on its own


class QNetwork(nn.Module):
    """Q(s, a) for a continuous action (SAC, TD3): the MLP reads [s, a]."""

    def __init__(self, obs_dim: int, act_dim: int, hidden=(256, 256), activation="relu"):
        super().__init__()
        self.net = mlp(obs_dim + act_dim, hidden, 1, activation)

    def forward(self, obs: torch.Tensor, actions: torch.Tensor) -> Any:
        return self.net(torch.cat([obs, actions], -1)).squeeze(-1)


class TwinQ(nn.Module):
    """Two independent Q networks; taking their minimum curbs overestimation (TD3, SAC).

    Kept as two plain MLPs: on one CPU thread, both stacked into one batched network (weights of
    shape (2, in, out), ``torch.baddbmm``) measured no faster than the two separate matmuls."""

    def __init__(self, obs_dim: int, act_dim: int, hidden=(256, 256), activation="relu"):
        super().__init__()
        self.q1 = QNetwork(obs_dim, act_dim, hidden, activation)
        self.q2 = QNetwork(obs_dim, act_dim, hidden, activation)

    def forward(self, obs: torch.Tensor, actions: torch.Tensor) -> tuple:
        x = torch.cat([obs, actions], -1)  # the same [s, a] for both: built once
        return self.q1.net(x).squeeze(-1), self.q2.net(x).squeeze(-1)


class ValueNetwork(nn.Module):
    """V(s) (the PPO critic)."""

    def __init__(self, obs_dim: int, hidden=(64, 64), activation="tanh"):
        super().__init__()
        self.net = mlp(obs_dim, hidden, 1, activation, orthogonal=True, out_gain=1.0)

    def forward(self, obs: torch.Tensor) -> Any:
        return self.net(obs).squeeze(-1)


class FusedAdam(torch.optim.Adam):
    """``torch.optim.Adam(fused=True)`` (one kernel call updates every tensor, several times faster
    than the default per-tensor loop for the small networks of robot control) with a short
    ``step``: the same kernel on the same state, without the generic bookkeeping around it (step
    hooks, profiler ranges, grouping by device and dtype), which costs more than the kernel itself
    when an update takes a millisecond (DQN: benchmarks/agents_vs_sb3.py). The first step, which
    creates the state, is torch's own; state dicts are torch's, so checkpoints load either way."""

    UNSUPPORTED = ("amsgrad", "maximize", "differentiable", "capturable", "decoupled_weight_decay")

    def add_param_group(self, param_group: dict) -> None:
        super().add_param_group(param_group)  # (torch's __init__ adds every group through here)
        if any(self.param_groups[-1].get(k) for k in self.UNSUPPORTED):
            raise ValueError(f"FusedAdam's short step does not implement {', '.join(self.UNSUPPORTED)}")

    @torch.no_grad()
    def step(self, closure: Any = None) -> None:  # type: ignore[override]
        if closure is not None:
            raise ValueError("FusedAdam.step takes no closure")
        todo = []
        for group in self.param_groups:
            params = [p for p in group["params"] if p.grad is not None]
            states = [self.state[p] for p in params]
            if not all(states):  # a tensor's first step: torch's own step creates its state (every group's)
                super().step()
                return
            if params:
                todo.append((group, params, states))
        for group, params, states in todo:
            steps = [s["step"] for s in states]
            torch._foreach_add_(steps, 1)
            beta1, beta2 = group["betas"]
            torch._fused_adam_(
                params,
                [p.grad for p in params],
                [s["exp_avg"] for s in states],
                [s["exp_avg_sq"] for s in states],
                [],
                steps,
                amsgrad=False,
                lr=group["lr"],
                beta1=beta1,
                beta2=beta2,
                weight_decay=group["weight_decay"],
                eps=group["eps"],
                maximize=False,
                grad_scale=None,
                found_inf=None,
            )

    def zero_grad(self, set_to_none: bool = True) -> None:
        if not set_to_none:
            return super().zero_grad(set_to_none=False)
        for group in self.param_groups:
            for p in group["params"]:
                p.grad = None


def adam(params: Any, lr: float, **kwargs: Any) -> FusedAdam:
    """Adam with the fused kernel (``FusedAdam``; same arithmetic as ``torch.optim.Adam``)."""
    return FusedAdam(params, lr=lr, fused=True, **kwargs)


def clip_grad_norm(params: list[torch.Tensor], max_norm: float) -> torch.Tensor:
    """Scale all gradients together so that their global L2 norm is at most ``max_norm``
    (what ``torch.nn.utils.clip_grad_norm_`` does, in three fused calls). Returns the norm."""
    grads = [p.grad for p in params if p.grad is not None]
    norm = torch.linalg.vector_norm(torch.stack(torch._foreach_norm(grads)))
    torch._foreach_mul_(grads, (max_norm / (norm + 1e-6)).clamp(max=1.0))
    return norm


_PARAMS: weakref.WeakKeyDictionary[nn.Module, list] = weakref.WeakKeyDictionary()


def params_of(module: nn.Module) -> list[torch.Tensor]:
    """``list(module.parameters())``, remembered: walking the module tree every update is slow."""
    if module not in _PARAMS:
        _PARAMS[module] = list(module.parameters())
    return _PARAMS[module]


@torch.no_grad()
def polyak_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """target <- (1 - tau) target + tau source, for every parameter (tau = 1 copies)."""
    torch._foreach_lerp_(params_of(target), params_of(source), tau)  # one call for all tensors
