"""Model-free tabular methods: learning V and Q from experience instead of from the model.

``course_lib.tabular`` sweeps over the model ``P`` and ``R``. The functions here never look
at it: they only call ``env.reset()`` and ``env.step(action)``, as an agent on a robot must,
and keep one number per state (``V[s]``) or per state-action pair (``Q[s, a]``).

- ``epsilon_greedy`` and ``epsilon_schedule``: exploration;
- ``mc_prediction``: V of a given policy from complete returns (first-visit Monte Carlo);
- ``td0_prediction``: V of a given policy by bootstrapping, TD(0);
- ``sarsa``, ``q_learning``, ``expected_sarsa``: control, one shared loop and three targets.

The names and the update rules follow Sutton and Barto (2018), chapters 5 and 6. Every
function takes a ``seed``: the same seed gives the same result.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm.auto import tqdm

from course_lib.tabular import as_stochastic, greedy_policy

# The cliff-walking world of Sutton and Barto (2018), Example 6.6, as GridWorld options:
# a deterministic 4 x 12 grid whose shortest path runs along a row of traps ("the cliff").
# Every step costs 1 and falling costs 100 (and ends the episode).
# Use it as ``gym.make("course_lib/GridWorld-v0", **CLIFF_WORLD)``.
CLIFF_WORLD = dict(
    layout=(
        "............",
        "............",
        "............",
        "STTTTTTTTTTG",
    ),
    slip=0.0,
    step_reward=-1.0,
    goal_reward=-1.0,
    trap_reward=-100.0,
)


# -- checks: a wrong argument is refused by name, before any episode runs --------------------
def _check_alpha(alpha) -> float:
    if not (isinstance(alpha, (int, float, np.floating)) and 0.0 < float(alpha) <= 1.0):
        raise ValueError(f"the step size alpha must be a number in (0, 1], got {alpha!r}")
    return float(alpha)


def _check_gamma(gamma) -> float:
    if not (isinstance(gamma, (int, float, np.floating)) and 0.0 <= float(gamma) <= 1.0):
        raise ValueError(f"the discount gamma must be a number in [0, 1], got {gamma!r}")
    return float(gamma)


def _check_episodes(episodes) -> int:
    if isinstance(episodes, bool) or not isinstance(episodes, (int, np.integer)) or episodes < 1:
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    return int(episodes)


def _check_epsilons(epsilon, episodes: int) -> np.ndarray:
    """One exploration rate per episode, from a number or from an ``epsilon_schedule`` array."""
    eps = np.asarray(epsilon, dtype=float)
    if eps.ndim == 0:
        eps = np.full(episodes, float(eps))
    if eps.shape != (episodes,):
        raise ValueError(
            f"epsilon must be a number or one value per episode (shape ({episodes},)), got shape {eps.shape}"
        )
    if not np.all((eps >= 0.0) & (eps <= 1.0)):
        raise ValueError(f"epsilon must be a probability in [0, 1], got values from {eps.min()} to {eps.max()}")
    return eps


def _tabular_sizes(env) -> tuple[int, int]:
    """Number of states and actions of a discrete environment (a GridWorld, or any Discrete one)."""
    obs, act = env.observation_space, env.action_space
    if not (hasattr(obs, "n") and hasattr(act, "n")):
        raise ValueError(f"tabular methods need Discrete observation and action spaces, got {obs} and {act}")
    return int(obs.n), int(act.n)


def _check_policy(policy, n_states: int, n_actions: int) -> np.ndarray:
    """A policy as a probability table pi[s, a], from one action per state or from such a table."""
    policy = np.asarray(policy)
    if policy.ndim == 1:
        if (
            policy.shape != (n_states,)
            or not np.issubdtype(policy.dtype, np.integer)
            or policy.min() < 0
            or policy.max() >= n_actions
        ):
            raise ValueError(
                f"a deterministic policy must be {n_states} integer actions in 0..{n_actions - 1}, "
                f"got shape {policy.shape} and dtype {policy.dtype}"
            )
    elif policy.shape != (n_states, n_actions) or not np.allclose(policy.sum(axis=1), 1.0) or policy.min() < 0:
        raise ValueError(
            f"a stochastic policy must be a table pi[s, a] of shape ({n_states}, {n_actions}) "
            f"whose rows are probabilities, got shape {policy.shape}"
        )
    return as_stochastic(policy, n_actions)


def _check_table(table, shape: tuple, name: str) -> np.ndarray:
    table = np.array(table, dtype=float)  # a copy: the caller's initial values stay as they were
    if table.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {table.shape}")
    return table


# -- exploration -------------------------------------------------------------------------------
def epsilon_greedy(q_values: Any, epsilon: float, rng: np.random.Generator) -> int:
    """Pick an action from one state's action values.

    With probability ``epsilon`` a uniformly random action (which may be the greedy one),
    otherwise ``argmax_a Q(s, a)`` with ties broken at random, so that an untrained table
    (all zeros) does not always push the agent the same way::

        pi(a | s) = 1 - epsilon + epsilon / |A|   if a is the greedy action
                    epsilon / |A|                 otherwise
    """
    q_values = np.asarray(q_values, dtype=float)
    if q_values.ndim != 1 or len(q_values) == 0:
        raise ValueError(
            f"epsilon_greedy takes the action values of one state (a 1-D array), got shape {q_values.shape}"
        )
    if not (isinstance(epsilon, (int, float, np.floating)) and 0.0 <= float(epsilon) <= 1.0):
        raise ValueError(f"epsilon must be a probability in [0, 1], got {epsilon!r}")
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a np.random.Generator (np.random.default_rng(seed)), got {type(rng).__name__}")
    if rng.random() < epsilon:
        return int(rng.integers(len(q_values)))
    best = np.flatnonzero(q_values == q_values.max())
    return int(best[rng.integers(len(best))])


def epsilon_greedy_probs(q_values: Any, epsilon: float) -> np.ndarray:
    """The probabilities with which ``epsilon_greedy`` picks each action (tied best actions share)."""
    q_values = np.asarray(q_values, dtype=float)
    best = q_values == q_values.max()
    return epsilon / len(q_values) + (1.0 - epsilon) * best / best.sum()


def epsilon_schedule(
    episodes: int, start: float = 1.0, end: float = 0.05, kind: str = "linear", decay_episodes: int | None = None
) -> np.ndarray:
    """One exploration rate per episode: explore a lot first, then exploit more.

    - ``"constant"``: epsilon_k = start;
    - ``"linear"``: epsilon_k = start + (end - start) * k / decay_episodes, then end;
    - ``"exponential"``: epsilon_k = start * (end / start) ** (k / decay_episodes), then end
      (the same fraction lost every episode; needs end > 0).

    ``decay_episodes`` defaults to all the episodes. Pass the array as ``epsilon=`` to the
    control functions.
    """
    episodes = _check_episodes(episodes)
    for name, value in (("start", start), ("end", end)):
        if not (isinstance(value, (int, float, np.floating)) and 0.0 <= value <= 1.0):
            raise ValueError(f"epsilon_schedule {name} must be a probability in [0, 1], got {value!r}")
    decay = episodes if decay_episodes is None else _check_episodes(decay_episodes)
    k = np.minimum(np.arange(episodes), decay)
    if kind == "constant":
        return np.full(episodes, float(start))
    if kind == "linear":
        return start + (end - start) * k / decay
    if kind == "exponential":
        if start <= 0 or end <= 0:
            raise ValueError(f"an exponential schedule needs start > 0 and end > 0, got start={start}, end={end}")
        return start * (end / start) ** (k / decay)
    raise ValueError(f"epsilon_schedule kind must be 'constant', 'linear' or 'exponential', got {kind!r}")


# -- prediction: V of a given policy -------------------------------------------------------------
@dataclass
class PredictionResult:
    """What a prediction method learned: V, and V after every episode (for learning curves)."""

    V: np.ndarray
    history: np.ndarray  # history[k] = V after episode k + 1, shape (episodes, states)
    lengths: np.ndarray  # steps of each episode


def agent_rng(seed: int) -> np.random.Generator:
    """The agent's random stream (its action choices) for a run seeded with ``seed``.

    Not ``np.random.default_rng(seed)``: gymnasium seeds the environment's stream from the
    same number in the same way, so the agent's draws would be the very numbers that decide
    the slips, and the agent would learn about a world where slipping depends on what it
    picked. A child of the seed gives an independent stream.
    """
    return np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0])


def _episodes(env, episodes: int, seed: int, desc: str, progress: bool):
    """Seed the environment once (then each reset continues its random stream), with a progress bar."""
    env.reset(seed=seed)
    env.action_space.seed(seed)
    return tqdm(range(episodes), desc=desc, unit="episode", disable=not progress)


def _generate_episode(env, pi: np.ndarray, rng: np.random.Generator):
    """Follow pi from a reset until the episode ends: lists of states, actions and rewards."""
    s, _ = env.reset()
    states, actions, rewards = [], [], []
    while True:
        a = int(rng.choice(len(pi[s]), p=pi[s]))
        s2, r, terminated, truncated, _ = env.step(a)
        states.append(s)
        actions.append(a)
        rewards.append(r)
        if terminated or truncated:
            return states, actions, rewards
        s = s2


def mc_prediction(
    env: gym.Env,
    policy: Any,
    gamma: float = 0.95,
    episodes: int = 1000,
    alpha: float | None = None,
    seed: int = 0,
    progress: bool = False,
) -> PredictionResult:
    """First-visit Monte Carlo prediction of V^pi.

    After each episode, walk back through it computing the return G_t = r_t + gamma G_{t+1};
    at the first visit of each state s_t::

        V(s_t) <- V(s_t) + alpha (G_t - V(s_t))

    With ``alpha=None`` the step is 1 / N(s_t) (N counts first visits), so V(s) is the plain
    average of the returns seen from s; a number gives constant-alpha MC. ``policy`` is one
    action per state or a table pi[s, a]. An episode cut by a time limit is used as it is
    (its return misses what would have come after, gamma^T V(s_T)).
    """
    n_states, n_actions = _tabular_sizes(env)
    pi = _check_policy(policy, n_states, n_actions)
    gamma, episodes = _check_gamma(gamma), _check_episodes(episodes)
    alpha = None if alpha is None else _check_alpha(alpha)
    rng = agent_rng(seed)
    V, visits = np.zeros(n_states), np.zeros(n_states)
    history, lengths = np.zeros((episodes, n_states)), np.zeros(episodes, dtype=int)
    for k in _episodes(env, episodes, seed, "Monte Carlo", progress):
        states, _, rewards = _generate_episode(env, pi, rng)
        first_visit: dict[int, int] = {}
        for t, s in enumerate(states):
            first_visit.setdefault(s, t)
        G = 0.0
        for t in reversed(range(len(states))):
            G = rewards[t] + gamma * G
            s = states[t]
            if first_visit[s] == t:
                visits[s] += 1
                step = 1.0 / visits[s] if alpha is None else alpha
                V[s] += step * (G - V[s])
        history[k], lengths[k] = V, len(states)
    return PredictionResult(V=V, history=history, lengths=lengths)


def td0_prediction(
    env: gym.Env,
    policy: Any,
    gamma: float = 0.95,
    episodes: int = 1000,
    alpha: float = 0.1,
    seed: int = 0,
    progress: bool = False,
) -> PredictionResult:
    """TD(0) prediction of V^pi: update after every step, bootstrapping on the next state's estimate::

        V(s) <- V(s) + alpha [r + gamma V(s') - V(s)]

    with V(s') = 0 when s' is terminal. An episode cut by a time limit still bootstraps on
    V(s'): the world did not end there, the clock did.
    """
    n_states, n_actions = _tabular_sizes(env)
    pi = _check_policy(policy, n_states, n_actions)
    gamma, episodes, alpha = _check_gamma(gamma), _check_episodes(episodes), _check_alpha(alpha)
    rng = agent_rng(seed)
    V = np.zeros(n_states)
    history, lengths = np.zeros((episodes, n_states)), np.zeros(episodes, dtype=int)
    for k in _episodes(env, episodes, seed, "TD(0)", progress):
        s, _ = env.reset()
        done, t = False, 0
        while not done:
            a = int(rng.choice(n_actions, p=pi[s]))
            s2, r, terminated, truncated, _ = env.step(a)
            target = r + gamma * V[s2] * (not terminated)
            V[s] += alpha * (target - V[s])
            s, done, t = s2, terminated or truncated, t + 1
        history[k], lengths[k] = V, t
    return PredictionResult(V=V, history=history, lengths=lengths)


def rms_error(V: Any, V_true: Any, mask: Any = None) -> np.ndarray:
    """Root-mean-square error sqrt(mean_s (V(s) - V_true(s))^2) over the states in ``mask``.

    ``V`` may be one value table or a history of them (one row per episode): then the
    result is one error per episode, a learning curve.
    """
    V, V_true = np.asarray(V, float), np.asarray(V_true, float)
    if V.shape[-1] != V_true.shape[-1]:
        raise ValueError(f"V has {V.shape[-1]} states but V_true has {V_true.shape[-1]}")
    mask = np.ones(V_true.shape[-1], bool) if mask is None else np.asarray(mask, bool)
    return np.sqrt(np.mean((V[..., mask] - V_true[mask]) ** 2, axis=-1))


# -- control: Q, then the greedy policy ---------------------------------------------------------
@dataclass
class ControlResult:
    """What a control method learned: Q, and a log of what happened while it learned."""

    Q: np.ndarray
    returns: np.ndarray  # undiscounted sum of rewards of each training episode (the online return)
    lengths: np.ndarray  # steps of each training episode
    epsilons: np.ndarray  # exploration rate of each training episode

    @property
    def policy(self) -> np.ndarray:
        """The greedy policy of the learned Q (ties go to the lowest action index)."""
        return greedy_policy(self.Q)


def sarsa_target(Q: np.ndarray, r: float, s2: int, a2: int, gamma: float, epsilon: float) -> float:
    """SARSA (on-policy): r + gamma Q(s', a'), with a' the action the agent will really take next."""
    return r + gamma * Q[s2, a2]


def q_learning_target(Q: np.ndarray, r: float, s2: int, a2: int, gamma: float, epsilon: float) -> float:
    """Q-learning (off-policy): r + gamma max_a' Q(s', a'), the value of acting greedily from s'."""
    return r + gamma * Q[s2].max()


def expected_sarsa_target(Q: np.ndarray, r: float, s2: int, a2: int, gamma: float, epsilon: float) -> float:
    """Expected SARSA: r + gamma sum_a' pi(a' | s') Q(s', a'), averaged over the epsilon-greedy policy."""
    return r + gamma * epsilon_greedy_probs(Q[s2], epsilon) @ Q[s2]


def td_control(
    env: gym.Env,
    target: Callable[[np.ndarray, float, int, int, float, float], float],
    gamma: float = 0.95,
    alpha: float = 0.1,
    epsilon: float | np.ndarray = 0.1,
    episodes: int = 500,
    seed: int = 0,
    Q0: Any = None,
    progress: bool = False,
    desc: str = "TD control",
) -> ControlResult:
    """The loop that SARSA, Q-learning and Expected SARSA share; only the ``target`` differs::

        for each episode:
            s = reset();  a = epsilon_greedy(Q[s])
            until the episode ends:
                s', r = step(a);  a' = epsilon_greedy(Q[s'])
                Q(s, a) <- Q(s, a) + alpha [target(r, s', a') - Q(s, a)]
                s, a = s', a'

    The target is r alone when s' is terminal. The next action a' is picked before the
    update, as SARSA needs; for Q-learning this makes no difference except when s' = s.
    ``epsilon`` is a number or one value per episode (``epsilon_schedule``).
    """
    n_states, n_actions = _tabular_sizes(env)
    gamma, alpha, episodes = _check_gamma(gamma), _check_alpha(alpha), _check_episodes(episodes)
    epsilons = _check_epsilons(epsilon, episodes)
    Q = np.zeros((n_states, n_actions)) if Q0 is None else _check_table(Q0, (n_states, n_actions), "Q0")
    rng = agent_rng(seed)
    returns, lengths = np.zeros(episodes), np.zeros(episodes, dtype=int)
    for k in _episodes(env, episodes, seed, desc, progress):
        eps = epsilons[k]
        s, _ = env.reset()
        a = epsilon_greedy(Q[s], eps, rng)
        done, t = False, 0
        while not done:
            s2, reward, terminated, truncated, _ = env.step(a)
            r = float(reward)
            a2 = epsilon_greedy(Q[s2], eps, rng)
            y = r if terminated else target(Q, r, s2, a2, gamma, eps)
            Q[s, a] += alpha * (y - Q[s, a])
            returns[k] += r
            s, a, done, t = s2, a2, terminated or truncated, t + 1
        lengths[k] = t
    return ControlResult(Q=Q, returns=returns, lengths=lengths, epsilons=epsilons)


def sarsa(
    env: gym.Env,
    gamma: float = 0.95,
    alpha: float = 0.1,
    epsilon: float | np.ndarray = 0.1,
    episodes: int = 500,
    seed: int = 0,
    Q0: Any = None,
    progress: bool = False,
) -> ControlResult:
    """SARSA: ``td_control`` with Q(s, a) <- Q(s, a) + alpha [r + gamma Q(s', a') - Q(s, a)]."""
    return td_control(env, sarsa_target, gamma, alpha, epsilon, episodes, seed, Q0, progress, "SARSA")


def q_learning(
    env: gym.Env,
    gamma: float = 0.95,
    alpha: float = 0.1,
    epsilon: float | np.ndarray = 0.1,
    episodes: int = 500,
    seed: int = 0,
    Q0: Any = None,
    progress: bool = False,
) -> ControlResult:
    """Q-learning: ``td_control`` with Q(s, a) <- Q(s, a) + alpha [r + gamma max_a' Q(s', a') - Q(s, a)]."""
    return td_control(env, q_learning_target, gamma, alpha, epsilon, episodes, seed, Q0, progress, "Q-learning")


def expected_sarsa(
    env: gym.Env,
    gamma: float = 0.95,
    alpha: float = 0.1,
    epsilon: float | np.ndarray = 0.1,
    episodes: int = 500,
    seed: int = 0,
    Q0: Any = None,
    progress: bool = False,
) -> ControlResult:
    """Expected SARSA: ``td_control`` with
    Q(s, a) <- Q(s, a) + alpha [r + gamma sum_a' pi(a'|s') Q(s', a') - Q(s, a)]."""
    return td_control(env, expected_sarsa_target, gamma, alpha, epsilon, episodes, seed, Q0, progress, "Expected SARSA")


# -- looking at what was learned ----------------------------------------------------------------
def greedy_path(env: gym.Env, policy: Any, max_steps: int = 100) -> list[int]:
    """The states visited from the start when each action has its most likely outcome.

    Uses the GridWorld's model only to draw the path (on a slip-free world it is exactly the
    path the policy walks); stops at a terminal state, after ``max_steps``, or on a loop.
    """
    world: Any = getattr(env, "unwrapped", env)  # Any: the GridWorld's model is not part of gymnasium's Env
    s, path = world.start_state, [world.start_state]
    for _ in range(max_steps):
        if world.terminal[s]:
            break
        s = int(np.argmax(world.P[s, int(policy[s])]))
        if s in path:
            path.append(s)
            break
        path.append(s)
    return path
