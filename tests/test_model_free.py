"""Model-free tabular methods, checked against the exact answers of dynamic programming."""

import gymnasium as gym
import numpy as np
import pytest

import course_lib  # noqa: F401  (registers the GridWorld)
from course_lib import model_free as mf
from course_lib import tabular

GAMMA = 0.95


@pytest.fixture(scope="module")
def grid():
    return gym.make("course_lib/GridWorld-v0")


@pytest.fixture(scope="module")
def cliff():
    return gym.make("course_lib/GridWorld-v0", **mf.CLIFF_WORLD)


@pytest.fixture(scope="module")
def random_policy_values(grid):
    """V of the uniformly random policy on the default world, exactly (chapter 01)."""
    w = grid.unwrapped
    pi = np.full((w.n_states, w.n_actions), 1 / w.n_actions)
    return pi, tabular.policy_evaluation(w.P, w.R, pi, GAMMA)


# -- exploration ----------------------------------------------------------------------------------
def test_epsilon_greedy_frequencies():
    rng = np.random.default_rng(0)
    q = np.array([0.0, 2.0, 1.0, -1.0])
    picks = np.bincount([mf.epsilon_greedy(q, 0.2, rng) for _ in range(20_000)], minlength=4) / 20_000
    # greedy action: 1 - 0.2 + 0.2 / 4 = 0.85; each other one 0.2 / 4 = 0.05
    assert picks == pytest.approx([0.05, 0.85, 0.05, 0.05], abs=0.01)
    assert picks == pytest.approx(mf.epsilon_greedy_probs(q, 0.2), abs=0.01)


def test_epsilon_greedy_breaks_ties_at_random():
    rng = np.random.default_rng(1)
    q = np.array([1.0, 0.0, 1.0, 1.0])
    picks = np.bincount([mf.epsilon_greedy(q, 0.0, rng) for _ in range(9_000)], minlength=4) / 9_000
    assert picks == pytest.approx([1 / 3, 0, 1 / 3, 1 / 3], abs=0.02)
    assert mf.epsilon_greedy_probs(q, 0.0) == pytest.approx([1 / 3, 0, 1 / 3, 1 / 3])
    assert mf.epsilon_greedy(np.array([0.0, 5.0]), 0.0, rng) == 1  # a single best action is always picked


def test_epsilon_schedules():
    assert np.all(mf.epsilon_schedule(5, 0.3, kind="constant") == 0.3)
    assert mf.epsilon_schedule(5, 1.0, 0.2, kind="linear", decay_episodes=4) == pytest.approx([1.0, 0.8, 0.6, 0.4, 0.2])
    exp = mf.epsilon_schedule(6, 1.0, 0.01, kind="exponential", decay_episodes=4)
    assert exp == pytest.approx([1.0, 0.01**0.25, 0.1, 0.01**0.75, 0.01, 0.01])
    assert np.all(np.diff(mf.epsilon_schedule(100, 1.0, 0.05)) <= 0)


# -- prediction -----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "method, kwargs, tolerance",
    [
        (mf.mc_prediction, dict(), 0.06),
        (mf.td0_prediction, dict(alpha=0.02), 0.06),
    ],
)
def test_prediction_converges_to_exact_values(grid, random_policy_values, method, kwargs, tolerance):
    """After 2000 episodes (seeds 0-4: RMS errors 0.020-0.049), against 0.08-0.59 after 100."""
    pi, V_true = random_policy_values
    result = method(grid, pi, GAMMA, episodes=2000, seed=0, **kwargs)
    errors = mf.rms_error(result.history, V_true, ~grid.unwrapped.terminal)
    assert result.history.shape == (2000, grid.unwrapped.n_states)
    assert errors[-1] < tolerance, f"{method.__name__}: RMS error {errors[-1]:.3f} after 2000 episodes"
    assert errors[-1] < errors[99] / 3, "the error should keep falling after the first 100 episodes"
    assert np.allclose(result.V[grid.unwrapped.terminal], 0.0), "terminal states have value 0"


def test_deterministic_policy_is_accepted(grid):
    w = grid.unwrapped
    best = tabular.value_iteration(w.P, w.R, GAMMA).policy
    V = mf.td0_prediction(grid, best, GAMMA, episodes=300, alpha=0.1, seed=0).V
    V_true = tabular.policy_evaluation(w.P, w.R, best, GAMMA)
    assert V[w.start_state] == pytest.approx(V_true[w.start_state], abs=0.05)


# -- control --------------------------------------------------------------------------------------
def test_q_learning_finds_an_optimal_policy(grid):
    """The learned greedy policy takes optimal actions on the states it walks through, and is
    worth V* from the start.

    "Optimal actions", not "value iteration's actions": on this grid several actions are
    exactly optimal in some cells (e.g. right or down at (0, 2)), and value iteration breaks
    such ties by index. An action counts as optimal when Q*(s, a) is within 0.005 of V*(s)
    (the start's two best actions differ by 0.004).
    """
    w = grid.unwrapped
    vi = tabular.value_iteration(w.P, w.R, GAMMA)
    result = mf.q_learning(grid, GAMMA, alpha=0.1, epsilon=0.2, episodes=2000, seed=0)
    path = [s for s in mf.greedy_path(w, result.policy) if not w.terminal[s]]
    assert w.terminal[mf.greedy_path(w, result.policy)[-1]], "the greedy path should end at the goal"
    for s in path:
        gap = vi.V[s] - vi.Q[s, result.policy[s]]
        assert gap <= 0.005, f"cell {w.cells[s]}: learned action loses {gap:.3f} against the optimal one"
    V_learned = tabular.policy_evaluation(w.P, w.R, result.policy, GAMMA)
    assert V_learned[w.start_state] >= vi.V[w.start_state] - 0.05
    assert result.returns.shape == result.lengths.shape == result.epsilons.shape == (2000,)


def test_sarsa_walks_safe_q_learning_walks_the_edge(cliff):
    """Sutton and Barto (2018), Example 6.6: with epsilon = 0.1, SARSA learns the path away from
    the cliff and earns more while training; Q-learning learns the shortest path along the edge."""
    w = cliff.unwrapped
    sarsa = mf.sarsa(cliff, 1.0, alpha=0.5, epsilon=0.1, episodes=500, seed=0)
    qlearn = mf.q_learning(cliff, 1.0, alpha=0.5, epsilon=0.1, episodes=500, seed=0)
    sarsa_path, q_path = mf.greedy_path(w, sarsa.policy), mf.greedy_path(w, qlearn.policy)
    edge_row = w.n_rows - 2
    assert w.grid[w.cells[q_path[-1]]] == "G" and w.grid[w.cells[sarsa_path[-1]]] == "G"
    assert len(q_path) - 1 == 13, "Q-learning: the shortest path, 13 steps along the cliff"
    assert {w.cells[s][0] for s in q_path[1:-1]} == {edge_row}
    assert len(sarsa_path) - 1 > 13 and min(w.cells[s][0] for s in sarsa_path) < edge_row
    # online returns while exploring: the safe path pays off, the edge loses walkers to the cliff
    assert sarsa.returns[100:].mean() > qlearn.returns[100:].mean() + 5


def test_plot_paths_draws_each_path(cliff):
    from course_lib.viz.value_maps import plot_paths

    path = [cliff.unwrapped.index[cell] for cell in ((3, 0), (2, 0), (2, 1))]
    ax = plot_paths(cliff, {"a": path, "b": path[:2]})
    assert len(ax.lines) == 2 and ax.lines[0].get_label() == "a (2 steps)"
    assert np.allclose(ax.lines[0].get_xdata() - ax.lines[0].get_xdata()[0], [0, 0, 1])


def test_expected_sarsa_learns_a_safe_path(cliff):
    w = cliff.unwrapped
    result = mf.expected_sarsa(cliff, 1.0, alpha=0.5, epsilon=0.1, episodes=300, seed=0)
    path = mf.greedy_path(w, result.policy)
    assert w.grid[w.cells[path[-1]]] == "G" and len(path) - 1 < 20


def test_schedule_is_used_per_episode(cliff):
    eps = mf.epsilon_schedule(50, 1.0, 0.0, kind="linear")
    result = mf.sarsa(cliff, 1.0, alpha=0.5, epsilon=eps, episodes=50, seed=0)
    assert np.array_equal(result.epsilons, eps)


# -- reproducibility and argument checks ----------------------------------------------------------
@pytest.mark.parametrize("method", [mf.sarsa, mf.q_learning, mf.expected_sarsa])
def test_same_seed_same_result(cliff, method):
    a = method(cliff, 0.99, alpha=0.5, epsilon=0.2, episodes=30, seed=7)
    b = method(cliff, 0.99, alpha=0.5, epsilon=0.2, episodes=30, seed=7)
    c = method(cliff, 0.99, alpha=0.5, epsilon=0.2, episodes=30, seed=8)
    assert np.array_equal(a.Q, b.Q) and np.array_equal(a.returns, b.returns)
    assert not np.array_equal(a.returns, c.returns)


def test_prediction_same_seed_same_result(grid, random_policy_values):
    pi, _ = random_policy_values
    for method in (mf.mc_prediction, mf.td0_prediction):
        first, second = method(grid, pi, episodes=20, seed=3), method(grid, pi, episodes=20, seed=3)
        assert np.array_equal(first.history, second.history)


def test_rms_error_by_hand():
    assert mf.rms_error([1.0, 3.0, 9.0], [0.0, 0.0, 9.0]) == pytest.approx(np.sqrt(10 / 3))
    assert mf.rms_error([[1.0, 3.0, 9.0], [0.0, 0.0, 0.0]], [0.0, 0.0, 9.0], mask=[True, True, False]) == pytest.approx(
        [np.sqrt(5), 0.0]
    )


def test_agent_stream_is_not_the_environment_stream():
    """gymnasium seeds the env from the seed as default_rng does: the agent must not draw the same numbers."""
    env_rng = np.random.default_rng(5)
    assert not np.array_equal(mf.agent_rng(5).random(10), env_rng.random(10))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(alpha=0.0), "alpha"),
        (dict(alpha=1.5), "alpha"),
        (dict(epsilon=-0.1), "epsilon"),
        (dict(epsilon=1.1), "epsilon"),
        (dict(epsilon=np.full(3, 0.1)), "one value per episode"),
        (dict(gamma=1.2), "gamma"),
        (dict(episodes=0), "episodes"),
        (dict(Q0=np.zeros((3, 4))), "Q0 must have shape"),
    ],
)
def test_control_refuses_bad_arguments(cliff, kwargs, message):
    args = dict(gamma=0.9, alpha=0.5, epsilon=0.1, episodes=5) | kwargs
    with pytest.raises(ValueError, match=message):
        mf.q_learning(cliff, **args)


def test_other_bad_arguments_are_refused(grid):
    n = grid.unwrapped.n_states
    with pytest.raises(ValueError, match="deterministic policy"):
        mf.td0_prediction(grid, np.zeros(n - 1, dtype=int))
    with pytest.raises(ValueError, match="stochastic policy"):
        mf.mc_prediction(grid, np.full((n, 4), 0.5))
    with pytest.raises(ValueError, match="alpha"):
        mf.mc_prediction(grid, np.zeros(n, dtype=int), alpha=2.0)
    with pytest.raises(ValueError, match="one state"):
        mf.epsilon_greedy(np.zeros((2, 4)), 0.1, np.random.default_rng(0))
    with pytest.raises(ValueError, match="epsilon"):
        mf.epsilon_greedy(np.zeros(4), 2.0, np.random.default_rng(0))
    with pytest.raises(ValueError, match="Generator"):
        mf.epsilon_greedy(np.zeros(4), 0.1, 0)
    with pytest.raises(ValueError, match="kind"):
        mf.epsilon_schedule(10, kind="cosine")
    with pytest.raises(ValueError, match="exponential"):
        mf.epsilon_schedule(10, 1.0, 0.0, kind="exponential")
    with pytest.raises(ValueError, match="states"):
        mf.rms_error(np.zeros((5, n - 1)), np.zeros(n))
    with pytest.raises(ValueError, match="Discrete"):
        mf.q_learning(gym.make("CartPole-v1"), episodes=1)
