"""Exact dynamic programming on a known MDP: policy evaluation, policy iteration and
value iteration.

The model is two arrays, as ``GridWorldEnv`` exposes them:

- ``P[s, a, s2]``: probability of moving from ``s`` to ``s2`` under action ``a``;
- ``R[s, a]``: expected immediate reward of taking ``a`` in ``s``.

A policy is either an array of actions, one per state (deterministic), or an array
``pi[s, a]`` of probabilities (stochastic). Everything is a few lines of numpy, so each
function reads like its Bellman equation.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from tqdm.auto import tqdm


def _check_model(P: np.ndarray, R: np.ndarray, gamma: float) -> None:
    if P.ndim != 3 or P.shape[0] != P.shape[2]:
        raise ValueError(f"P must have shape (states, actions, states), got {P.shape}")
    if R.shape != P.shape[:2]:
        raise ValueError(f"R must have shape (states, actions) = {P.shape[:2]}, got {R.shape}")
    if not np.allclose(P.sum(axis=2), 1.0):
        raise ValueError("each row P[s, a, :] must sum to 1 (a probability distribution over next states)")
    if not 0.0 <= gamma < 1.0:
        raise ValueError(f"gamma must be in [0, 1) for these methods to converge, got {gamma}")


def as_stochastic(policy: np.ndarray, n_actions: int) -> np.ndarray:
    """Turn a deterministic policy (one action per state) into a probability table pi[s, a]."""
    policy = np.asarray(policy)
    if policy.ndim == 2:
        return policy.astype(float)
    pi = np.zeros((len(policy), n_actions))
    pi[np.arange(len(policy)), policy.astype(int)] = 1.0
    return pi


def discounted_return(rewards: np.ndarray, gamma: float) -> float:
    """G_0 = r_0 + gamma r_1 + gamma^2 r_2 + ..."""
    g = 0.0
    for r in reversed(list(rewards)):
        g = r + gamma * g
    return g


def q_from_v(P: np.ndarray, R: np.ndarray, V: np.ndarray, gamma: float) -> np.ndarray:
    """One Bellman backup: Q(s, a) = R(s, a) + gamma * sum_s2 P(s2 | s, a) V(s2)."""
    return R + gamma * P @ V


def greedy_policy(Q: np.ndarray) -> np.ndarray:
    """The action with the highest Q in each state (ties go to the lowest index)."""
    return np.argmax(Q, axis=1)


def policy_evaluation(
    P: np.ndarray, R: np.ndarray, policy: Any, gamma: float = 0.9, theta: float = 1e-10, max_iterations: int = 100_000
) -> Any:
    """V^pi by repeated Bellman expectation backups, until the largest change is below theta."""
    P, R = np.asarray(P, float), np.asarray(R, float)
    _check_model(P, R, gamma)
    pi = as_stochastic(policy, P.shape[1])
    V = np.zeros(P.shape[0])
    for _ in range(max_iterations):
        V_new = np.sum(pi * q_from_v(P, R, V, gamma), axis=1)
        delta = np.max(np.abs(V_new - V))
        V = V_new
        if delta < theta:
            return V
    raise RuntimeError(f"policy evaluation did not converge in {max_iterations} iterations (last change {delta:.3g})")


@dataclass
class DPResult:
    """What value or policy iteration found, and how it got there."""

    V: np.ndarray
    Q: np.ndarray
    policy: np.ndarray
    iterations: int
    history: list = field(default_factory=list)  # V after each sweep, for plots
    deltas: list = field(default_factory=list)  # largest change of V in each sweep


def value_iteration(
    P: np.ndarray,
    R: np.ndarray,
    gamma: float = 0.9,
    theta: float = 1e-8,
    max_iterations: int = 10_000,
    progress: bool = False,
) -> DPResult:
    """V(s) <- max_a [R(s, a) + gamma sum_s2 P(s2|s, a) V(s2)], sweep after sweep.

    Stops when no state's value changes by more than ``theta``; returns the values, the
    greedy policy, and the history of sweeps (for plotting convergence).
    """
    P, R = np.asarray(P, float), np.asarray(R, float)
    _check_model(P, R, gamma)
    V = np.zeros(P.shape[0])
    history, deltas = [V.copy()], []
    bar = tqdm(desc="value iteration", unit="sweep", disable=not progress)
    for _ in range(max_iterations):
        V_new = q_from_v(P, R, V, gamma).max(axis=1)
        delta = float(np.max(np.abs(V_new - V)))
        V = V_new
        history.append(V.copy())
        deltas.append(delta)
        bar.update(1)
        bar.set_postfix(delta=f"{delta:.2e}")
        if delta < theta:
            break
    else:
        bar.close()
        raise RuntimeError(f"value iteration did not converge in {max_iterations} sweeps (last change {delta:.3g})")
    bar.close()
    Q = q_from_v(P, R, V, gamma)
    return DPResult(V=V, Q=Q, policy=greedy_policy(Q), iterations=len(deltas), history=history, deltas=deltas)


def policy_iteration(P: np.ndarray, R: np.ndarray, gamma: float = 0.9, max_iterations: int = 1_000) -> DPResult:
    """Evaluate the policy, make it greedy, repeat until it stops changing."""
    P, R = np.asarray(P, float), np.asarray(R, float)
    _check_model(P, R, gamma)
    policy = np.zeros(P.shape[0], dtype=int)
    history = []
    for it in range(1, max_iterations + 1):
        V = policy_evaluation(P, R, policy, gamma)
        history.append(V.copy())
        Q = q_from_v(P, R, V, gamma)
        # Keep the current action on ties, so the loop ends instead of flipping between equals.
        best = Q.max(axis=1)
        keep = np.isclose(Q[np.arange(len(policy)), policy], best, rtol=0, atol=1e-12)
        new_policy = np.where(keep, policy, greedy_policy(Q))
        if np.array_equal(new_policy, policy):
            return DPResult(V=V, Q=Q, policy=policy, iterations=it, history=history)
        policy = new_policy
    raise RuntimeError(f"policy iteration did not converge in {max_iterations} iterations")
