"""Where experience waits to be learned from.

- ``compute_gae`` and ``RolloutBuffer``: one on-policy rollout and its advantages (PPO).
- ``ReplayBuffer``: a ring of past transitions sampled uniformly (DQN, SAC, TD3).
- ``NStepReturns``: turns one-step transitions into n-step ones before they enter the ring.
- ``SILBuffer``: a ring of past (state, action, discounted return) of finished episodes
  (self-imitation, [sources: mobile robot] section 3.3).

Arrays are preallocated numpy arrays of shape (time, env, ...); batches come out as
torch tensors that share their memory where they can.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch


def compute_gae(
    rewards: np.ndarray,
    values: np.ndarray,
    next_values: np.ndarray,
    terminated: np.ndarray,
    ends: np.ndarray,
    gamma: float,
    lam: float,
) -> tuple:
    """Generalised advantage estimation over a rollout of shape (T, n_envs).

    ``next_values[t]`` is V of the state reached after step t (the true final state when an
    episode ended there). A terminated step has no future (its bootstrap is masked out); a
    truncated one (time limit) keeps it. Either way the advantage chain stops at ``ends``:

        delta_t = r_t + gamma * (1 - terminated_t) * V(s_{t+1}) - V(s_t)
        A_t     = delta_t + gamma * lam * (1 - end_t) * A_{t+1}

    Returns (advantages, returns = advantages + values).
    """
    advantages = np.zeros_like(rewards)
    deltas = rewards + gamma * (1.0 - terminated) * next_values - values
    carry = gamma * lam * (1.0 - ends)
    last = np.zeros_like(rewards[0])
    for t in reversed(range(len(rewards))):
        last = deltas[t] + carry[t] * last
        advantages[t] = last
    return advantages, advantages + values


class RolloutBuffer:
    """One rollout of ``n_steps`` steps in each of ``n_envs`` environments."""

    def __init__(self, n_steps: int, n_envs: int, obs_shape, action_shape, action_dtype):
        shape = (n_steps, n_envs)
        self.obs = np.zeros(shape + tuple(obs_shape), np.float32)
        self.actions = np.zeros(shape + tuple(action_shape), action_dtype)
        self.rewards = np.zeros(shape, np.float32)
        self.terminated = np.zeros(shape, np.float32)
        self.ends = np.zeros(shape, np.float32)  # terminated or truncated
        # Final observations of episodes cut by a time limit: their value is bootstrapped.
        self.truncated_obs: list[tuple[int, int, np.ndarray]] = []
        self.n_steps, self.n_envs = n_steps, n_envs

    def add(
        self,
        t: Any,
        obs: np.ndarray,
        actions: np.ndarray,
        rewards: np.ndarray,
        terminated: np.ndarray,
        truncated: np.ndarray,
        final_obs: np.ndarray,
    ) -> None:
        self.obs[t], self.actions[t], self.rewards[t] = obs, actions, rewards
        self.terminated[t], self.ends[t] = terminated, terminated | truncated
        for i in np.flatnonzero(truncated & ~terminated):
            self.truncated_obs.append((t, int(i), final_obs[i]))

    def next_values(self, values: np.ndarray, last_values: np.ndarray, value_fn: Any) -> np.ndarray:
        """V(s_{t+1}) for every step: the next row of ``values``, the value of the last
        observation for the final row, and ``value_fn`` of the true final state where a time
        limit cut an episode (terminated episodes are masked out in ``compute_gae``)."""
        nxt = np.concatenate([values[1:], last_values[None]], 0)
        if self.truncated_obs:
            t, i, final = zip(*self.truncated_obs, strict=True)
            nxt[list(t), list(i)] = value_fn(np.stack(final))
        self.truncated_obs = []
        return nxt

    def flat(self, *arrays: Any) -> list:
        """(T, n_envs, ...) numpy arrays -> (T * n_envs, ...) torch tensors."""
        return [torch.from_numpy(np.ascontiguousarray(a).reshape(-1, *a.shape[2:])) for a in arrays]


class ReplayBuffer:
    """A ring of the last ``capacity`` transitions (s, a, r, s', terminated, discount). ``discount``
    is what multiplies the bootstrap value of s': gamma for a one-step transition, gamma^k for a
    k-step one (``NStepReturns``). The ring is kept in CPU memory (where the environments' arrays
    arrive); sampled batches go to ``device``."""

    def __init__(self, capacity: int, obs_shape, action_shape, action_dtype, device: Any = "cpu"):
        self.device = torch.device(device)
        self.obs = np.zeros((capacity, *obs_shape), np.float32)
        self.next_obs = np.zeros((capacity, *obs_shape), np.float32)
        self.actions = np.zeros((capacity, *action_shape), action_dtype)
        self.rewards = np.zeros(capacity, np.float32)
        self.terminated = np.zeros(capacity, np.float32)
        self.discounts = np.zeros(capacity, np.float32)
        self.capacity, self.pos, self.size = capacity, 0, 0

    def add(
        self,
        obs: np.ndarray,
        actions: np.ndarray,
        rewards: np.ndarray,
        next_obs: np.ndarray,
        terminated: np.ndarray,
        discounts: np.ndarray,
    ) -> None:
        """Add transitions (arrays with a leading axis: one per environment, or however many
        ``NStepReturns`` released)."""
        n, p = len(rewards), self.pos
        if n == 0:
            return
        # The usual case is one slice assignment per array; else the ring wraps within this batch.
        rows: Any = slice(p, p + n) if p + n <= self.capacity else (p + np.arange(n)) % self.capacity
        self.obs[rows], self.actions[rows], self.rewards[rows] = obs, actions, rewards
        self.next_obs[rows], self.terminated[rows], self.discounts[rows] = next_obs, terminated, discounts
        self.pos = (p + n) % self.capacity
        self.size = min(self.size + n, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator, normalize: Any = None) -> tuple:
        """A uniform batch as torch tensors; ``normalize`` maps raw observations if given
        (observations are stored raw, so the current normaliser statistics apply)."""
        idx = rng.integers(0, self.size, batch_size)
        obs, next_obs = self.obs[idx], self.next_obs[idx]
        if normalize is not None:
            obs, next_obs = normalize(obs), normalize(next_obs)
        batch = (obs, self.actions[idx], self.rewards[idx], next_obs, self.terminated[idx], self.discounts[idx])
        return tuple(torch.from_numpy(x).to(self.device) for x in batch)  # .to: no copy on the CPU

    FIELDS = ("obs", "next_obs", "actions", "rewards", "terminated", "discounts")

    def state_dict(self) -> dict:
        n = self.size
        return {"pos": self.pos, "size": n, **{k: torch.from_numpy(getattr(self, k)[:n].copy()) for k in self.FIELDS}}

    def load_state_dict(self, state: dict, gamma: float | None = None) -> None:
        """``gamma``: the discount of the one-step transitions of a checkpoint written before the
        ring kept discounts (such a checkpoint has no ``discounts``)."""
        n = state["size"]
        for k in self.FIELDS:
            if k == "discounts" and k not in state:
                if gamma is None:
                    raise ValueError("this replay memory has no discounts: pass the agent's gamma")
                self.discounts[:n] = gamma
                continue
            getattr(self, k)[:n] = state[k].numpy()
        self.pos, self.size = state["pos"], n


class NStepReturns:
    """n-step transitions for the replay memory (Sutton and Barto, section 7.1; Hessel et al.'s Rainbow, docs/sources.md).

    Each environment's last ``n`` steps wait here. When the oldest of them has ``n`` steps after
    it, it leaves as the transition

        (s_t, a_t, r_t + gamma r_{t+1} + ... + gamma^(n-1) r_{t+n-1}, s_{t+n}, terminated, gamma^n)

    and when an episode ends, every step still waiting leaves with the k < n rewards it has left,
    bootstrapping from the episode's final state with gamma^k (not at all if it terminated). The
    rewards come from the behaviour policy with no correction, as in Rainbow: off-policy, the
    intermediate actions were an older policy's, so the target is biased, and the bias grows with
    ``n`` (what shrinks is the weight gamma^n on the bootstrapped value). ``n = 1`` gives the one-step transitions unchanged. Steps waiting when a run is
    checkpointed are not saved (at most n - 1 per environment).
    """

    def __init__(self, n: int, gamma: float, n_envs: int):
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"n must be a positive integer, got {n!r}")
        self.n, self.gamma = n, gamma
        self.pending: list[list[tuple]] = [[] for _ in range(n_envs)]  # per env: (obs, action, reward)

    def add(
        self,
        obs: np.ndarray,
        actions: np.ndarray,
        rewards: np.ndarray,
        next_obs: np.ndarray,
        terminated: np.ndarray,
        ends: np.ndarray,
    ) -> tuple:
        """One step of every environment in; the transitions ready to store out, as arrays
        (obs, actions, returns, next_obs, terminated, discounts) with a leading axis of 0 or more."""
        out: list[tuple] = []
        for i, queue in enumerate(self.pending):
            queue.append((obs[i], actions[i], float(rewards[i])))
            if ends[i]:
                while queue:  # the episode is over: every waiting step leaves with what it has
                    out.append(self._leave(queue, next_obs[i], float(terminated[i])))
            elif len(queue) == self.n:
                out.append(self._leave(queue, next_obs[i], 0.0))
        if not out:
            return ()
        return tuple(np.stack(column) for column in zip(*out, strict=True))

    def _leave(self, queue: list, next_obs: np.ndarray, terminated: float) -> tuple:
        ret = 0.0
        for _, _, reward in reversed(queue):
            ret = reward + self.gamma * ret
        obs, action, _ = queue.pop(0)
        discount = self.gamma ** (len(queue) + 1)
        return obs, action, np.float32(ret), next_obs, np.float32(terminated), np.float32(discount)


class SILBuffer:
    """Self-imitation memory: (s, a, R) of finished episodes, R the discounted return from s.

    Rollouts arrive as (T, n_envs) arrays; each environment's unfinished episode waits in
    ``pending`` until its end arrives in a later rollout, then its returns
    R_t = r_t + gamma * R_{t+1} are computed backwards and written to the ring.
    """

    def __init__(self, capacity: int, gamma: float, obs_shape, action_shape, action_dtype):
        self.obs = np.zeros((capacity, *obs_shape), np.float32)
        self.actions = np.zeros((capacity, *action_shape), action_dtype)
        self.returns = np.zeros(capacity, np.float32)
        # Prioritised replay (Oh et al., 2018; used by ``sample`` when alpha > 0): a step's priority is its
        # last clipped advantage (R - V)+; a new step gets the largest priority seen, so it is sampled soon.
        self.priority = np.ones(capacity, np.float64)
        self.max_priority = 1.0
        self.capacity, self.gamma, self.pos, self.size = capacity, gamma, 0, 0
        self.pending: dict[int, list] = {}

    def add_rollout(
        self,
        obs: np.ndarray,
        actions: np.ndarray,
        rewards: np.ndarray,
        ends: np.ndarray,
        keep: np.ndarray | None = None,
    ) -> None:
        """``keep[t, i]`` (optional): store the episode that ends at (t, i) only if True."""
        for i in range(obs.shape[1]):
            start = 0
            for t in list(np.flatnonzero(ends[:, i])) + [None]:
                stop = len(rewards) if t is None else int(t) + 1
                piece = (obs[start:stop, i], actions[start:stop, i], rewards[start:stop, i])
                self.pending.setdefault(i, []).append(piece)
                if t is not None:
                    episode = [np.concatenate(parts) for parts in zip(*self.pending.pop(i), strict=True)]
                    if keep is None or keep[t, i]:
                        self._store(*episode)
                start = stop

    def _store(self, obs, actions, rewards) -> None:
        returns = np.zeros(len(rewards), np.float32)
        running = 0.0
        for t in reversed(range(len(rewards))):
            running = rewards[t] + self.gamma * running
            returns[t] = running
        idx = (self.pos + np.arange(len(rewards))) % self.capacity
        self.obs[idx], self.actions[idx], self.returns[idx] = obs, actions, returns
        self.priority[idx] = self.max_priority
        self.pos = int((self.pos + len(rewards)) % self.capacity)
        self.size = min(self.size + len(rewards), self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator, alpha: float = 0.0, beta: float = 0.0) -> tuple:
        """A batch (obs, actions, returns, importance weights, indices). ``alpha`` = 0: uniform (weights 1);
        ``alpha`` > 0: step i drawn with probability P(i) ~ priority_i^alpha, and weighted by
        (size * P(i))^-beta / max_j (size * P(j))^-beta, which undoes the bias of that choice in part."""
        if alpha == 0.0:
            idx, weights = rng.integers(0, self.size, batch_size), np.ones(batch_size, np.float32)
        else:
            p = self.priority[: self.size] ** alpha
            p /= p.sum()
            idx = rng.choice(self.size, batch_size, p=p)
            weights = ((self.size * p[idx]) ** -beta / (self.size * p.min()) ** -beta).astype(np.float32)
        return (
            torch.from_numpy(self.obs[idx]),
            torch.from_numpy(self.actions[idx]),
            torch.from_numpy(self.returns[idx]),
            torch.from_numpy(weights),
            idx,
        )

    def update_priorities(self, idx: np.ndarray, priorities: np.ndarray) -> None:
        priorities = np.maximum(np.asarray(priorities, np.float64), 1e-6)
        self.priority[idx] = priorities
        self.max_priority = max(self.max_priority, float(priorities.max()))

    def state_dict(self) -> dict:
        n = self.size
        return {
            "pos": self.pos,
            "size": n,
            "obs": torch.from_numpy(self.obs[:n].copy()),
            "actions": torch.from_numpy(self.actions[:n].copy()),
            "returns": torch.from_numpy(self.returns[:n].copy()),
            "priority": torch.from_numpy(self.priority[:n].copy()),
            "max_priority": self.max_priority,
        }

    def load_state_dict(self, state: dict) -> None:
        n = state["size"]
        self.obs[:n], self.actions[:n] = state["obs"].numpy(), state["actions"].numpy()
        self.returns[:n] = state["returns"].numpy()
        if "priority" in state:  # memories saved before prioritised replay existed keep priority 1
            self.priority[:n], self.max_priority = state["priority"].numpy(), state["max_priority"]
        self.pos, self.size = state["pos"], n
