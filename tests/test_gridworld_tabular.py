"""GridWorld and the exact DP methods, checked against values worked out by hand."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import course_lib  # noqa: F401
from course_lib import tabular
from course_lib.envs.gridworld import GridWorldEnv

GAMMA = 0.9


@pytest.fixture
def corridor():
    """S . G with no slip; a step costs 0.1, entering G pays 1."""
    return GridWorldEnv(layout=("S.G",), slip=0.0, step_reward=-0.1)


@pytest.fixture
def slippery():
    """The same corridor, but 20% of moves go sideways (into the edge, so the robot stays)."""
    return GridWorldEnv(layout=("S.G",), slip=0.2, step_reward=-0.1)


def test_registered_and_passes_checkers():
    env = gym.make("course_lib/GridWorld-v0")
    check_env(env.unwrapped)
    from stable_baselines3.common.env_checker import check_env as sb3_check

    sb3_check(GridWorldEnv(), warn=False)


def test_model_rows_are_distributions_and_terminals_absorb():
    env = GridWorldEnv()
    assert np.allclose(env.P.sum(axis=2), 1.0)
    for s in np.flatnonzero(env.terminal):
        assert np.allclose(env.P[s, :, s], 1.0) and np.allclose(env.R[s], 0.0)


def test_slip_model_by_hand(slippery):
    # From the middle cell, "right" reaches G with 0.8; the two sideways slips hit the edge.
    assert slippery.P[1, 1, 2] == pytest.approx(0.8)
    assert slippery.P[1, 1, 1] == pytest.approx(0.2)
    assert slippery.R[1, 1] == pytest.approx(0.8 * 1.0 + 0.2 * -0.1)


def test_step_matches_model_statistically(slippery):
    slippery.reset(seed=0)
    hits = 0
    for _ in range(2000):
        slippery.reset()  # a new episode each time: reaching G ends one (same random stream, no seed)
        slippery.state = 1
        s2, *_ = slippery.step(1)
        hits += s2 == 2
    assert hits / 2000 == pytest.approx(0.8, abs=0.03)


def test_same_seed_same_trajectory():
    def run(seed):
        env = gym.make("course_lib/GridWorld-v0")
        env.reset(seed=seed)
        states = []
        for i in range(50):  # up to the end of the episode: a step after it is refused
            s, _, terminated, truncated, _ = env.step(i % 4)
            states.append(s)
            if terminated or truncated:
                break
        return states

    assert run(3) == run(3)


@pytest.mark.parametrize("bad", [4, -1, 1.5, "up", None, np.nan])
def test_bad_actions_are_refused_by_name(bad):
    env = GridWorldEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="GridWorld-v0 action"):
        env.step(bad)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(layout=("S.", "G")), "same length"),
        (dict(layout=("S.X",)), "unknown cell"),
        (dict(layout=("..G",)), "exactly one start"),
        (dict(slip=1.5), "slip"),
    ],
)
def test_invalid_configs_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        GridWorldEnv(**kwargs)


def test_discounted_return_by_hand():
    assert tabular.discounted_return([1, 1, 1], 0.5) == pytest.approx(1.75)
    assert tabular.discounted_return([], 0.9) == 0


def test_policy_evaluation_by_hand(corridor, slippery):
    left = np.array([3, 3, 3])  # always walk left: never arrives, pays 0.1 forever
    assert np.allclose(tabular.policy_evaluation(corridor.P, corridor.R, left, GAMMA)[:2], [-1.0, -1.0])
    right = np.array([1, 1, 1])
    # V1 = 0.8*1 + 0.2*(-0.1 + 0.9 V1)  ->  V1 = 0.78 / 0.82
    # V0 = 0.8*(-0.1 + 0.9 V1) + 0.2*(-0.1 + 0.9 V0)
    v1 = 0.78 / 0.82
    v0 = (0.8 * (-0.1 + 0.9 * v1) - 0.02) / 0.82
    V = tabular.policy_evaluation(slippery.P, slippery.R, right, GAMMA)
    assert np.allclose(V, [v0, v1, 0.0])


def test_value_and_policy_iteration_by_hand(corridor):
    for result in (
        tabular.value_iteration(corridor.P, corridor.R, GAMMA),
        tabular.policy_iteration(corridor.P, corridor.R, GAMMA),
    ):
        assert np.allclose(result.V, [-0.1 + 0.9 * 1.0, 1.0, 0.0], atol=1e-7)
        assert list(result.policy[:2]) == [1, 1]


def test_value_and_policy_iteration_agree_on_default_world():
    env = GridWorldEnv()
    vi = tabular.value_iteration(env.P, env.R, 0.95)
    pi = tabular.policy_iteration(env.P, env.R, 0.95)
    assert np.allclose(vi.V, pi.V, atol=1e-6)
    assert np.allclose(vi.Q.max(axis=1), vi.V, atol=1e-6)  # Bellman optimality
    assert vi.deltas[-1] < 1e-8 and len(vi.history) == vi.iterations + 1


def test_discount_changes_behaviour():
    """A short-sighted agent values far cells less: V at the start shrinks with gamma."""
    env = GridWorldEnv(step_reward=0.0)
    v_far = tabular.value_iteration(env.P, env.R, 0.99).V[env.start_state]
    v_near = tabular.value_iteration(env.P, env.R, 0.5).V[env.start_state]
    assert v_far > 10 * v_near > 0


def test_model_checks():
    env = GridWorldEnv()
    with pytest.raises(ValueError, match="gamma"):
        tabular.value_iteration(env.P, env.R, 1.0)
    with pytest.raises(ValueError, match="shape"):
        tabular.value_iteration(env.P, env.R[:, :2], 0.9)
