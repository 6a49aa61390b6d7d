"""Tests of the evaluation protocol, on GridWorld and a tiny purpose-built env."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

import course_lib
from course_lib.evaluate import EvalResult, compare, evaluate


class DownThenRight:
    """Walks down the left column, then right along the bottom row: 8 steps to G on the default layout."""

    def __init__(self, env):
        self.cells = env.unwrapped.cells
        self.resets = 0
        self.flags = []

    def reset(self):
        self.resets += 1

    def act(self, obs, deterministic=True):
        self.flags.append(deterministic)
        row, _ = self.cells[int(obs)]
        return 2 if row < 4 else 1


class Counter(gym.Env):
    """Walks right on a line; ``info`` reports a collision on steps 2-3 and 6 and a distance."""

    observation_space = spaces.Box(-np.inf, np.inf, (1,), np.float32)
    action_space = spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        self.length = int((options or {}).get("length", 8))
        return np.zeros(1, np.float32), {"collision": False}

    def step(self, action):
        self.t += 1
        info = {"collision": self.t in (2, 3, 6), "distance": float(self.length - self.t), "label": "text"}
        info["success"] = self.t == self.length
        return np.full(1, self.t, np.float32), 1.0, self.t == self.length, False, info


def test_solves_gridworld_exactly():
    env = gym.make("course_lib/GridWorld-v0", slip=0.0)
    policy = DownThenRight(env)
    result = evaluate(policy, env, episodes=5, seed=3, progress=False)
    assert isinstance(result, EvalResult)
    assert math.isnan(result.success_rate)  # GridWorld does not report info["success"]
    assert result.mean_steps == 8 and result.lengths == [8] * 5
    assert result.mean_return == pytest.approx(1.0 - 7 * 0.04)
    assert result.std_return == pytest.approx(0.0)
    assert result.collisions == 0.0
    assert policy.resets == 5  # reset() before every episode
    assert all(policy.flags)  # deterministic=True was passed through


def test_failing_policy_and_deterministic_flag():
    class AlwaysUp:
        def __init__(self):
            self.flags = set()

        def act(self, obs, deterministic=True):
            self.flags.add(deterministic)
            return 0

    policy = AlwaysUp()
    result = evaluate(
        policy,
        "course_lib/GridWorld-v0",
        episodes=3,
        seed=0,
        env_kwargs={"slip": 0.0},
        deterministic=False,
        progress=False,
    )
    assert result.lengths == [100, 100, 100]  # the registered time limit
    assert policy.flags == {False}


def test_same_seed_same_result_and_seeds_differ_per_episode():
    def random_walk_policy():
        rng = np.random.default_rng(0)
        return lambda obs: int(rng.integers(4))

    a = evaluate(random_walk_policy(), "course_lib/GridWorld-v0", episodes=6, seed=11, progress=False)
    b = evaluate(random_walk_policy(), "course_lib/GridWorld-v0", episodes=6, seed=11, progress=False)
    assert a.returns == b.returns and a.lengths == b.lengths
    assert len(set(a.lengths)) > 1  # episodes are not copies of one another


@pytest.mark.parametrize(
    "seed, message",
    [
        (-1, "seed -1 is out of range"),
        ("a", "seed 'a' must be a whole number"),
        (2**70, "out of range"),
        (1.5, "must be a whole number"),
        (2**32 - 1, "the last episode's seed"),
    ],
)
def test_bad_seeds_are_refused_before_any_episode(seed, message):
    with pytest.raises(ValueError, match=message):
        evaluate(lambda obs: 0, Counter(), episodes=2, seed=seed, progress=False)


def test_numpy_seed_gives_the_same_result_as_an_int():
    a = evaluate(lambda obs: 0, "course_lib/GridWorld-v0", episodes=2, seed=np.int64(5), progress=False)
    b = evaluate(lambda obs: 0, "course_lib/GridWorld-v0", episodes=2, seed=5, progress=False)
    assert a.returns == b.returns and a.seed == 5 and type(a.seed) is int


def test_collision_events_extras_and_info_channel():
    seen = []

    class InfoPolicy:
        def act(self, obs, info=None):
            seen.append(info)
            return 1

    result = evaluate(InfoPolicy(), Counter(), episodes=2, progress=False)
    assert result.collisions == 2.0  # two rising edges per episode: steps 2-3 count once, step 6 once
    assert result.collision_rate == 1.0
    assert result.success_rate == 1.0
    assert result.extra == {"distance": 0.0}  # non-numeric keys are skipped
    assert seen[0] == {"collision": False}  # the reset info reaches the first act()
    assert "distance" in seen[1]


def test_reset_options_forms():
    lengths = lambda i: {"length": 4 + i}  # noqa: E731
    r = evaluate(lambda obs: 0, Counter(), episodes=3, reset_options=lengths, progress=False)
    assert r.lengths == [4, 5, 6]
    r = evaluate(lambda obs: 0, Counter(), episodes=2, reset_options=[{"length": 7}, {"length": 9}], progress=False)
    assert r.lengths == [7, 9]
    r = evaluate(lambda obs: 0, Counter(), episodes=2, reset_options={"length": 10}, progress=False)
    assert r.lengths == [10, 10]
    with pytest.raises(ValueError, match="reset_options has 1 entries"):
        evaluate(lambda obs: 0, Counter(), episodes=2, reset_options=[{"length": 7}], progress=False)


def test_bad_arguments_raise_value_error():
    with pytest.raises(ValueError, match="episodes"):
        evaluate(lambda obs: 0, Counter(), episodes=0, progress=False)
    with pytest.raises(ValueError, match="act"):
        evaluate(object(), Counter(), episodes=1, progress=False)
    with pytest.raises(ValueError, match="env_kwargs"):
        evaluate(lambda obs: 0, Counter(), episodes=1, env_kwargs={"slip": 0.0}, progress=False)


def test_tables_and_comparison():
    env = gym.make("course_lib/GridWorld-v0", slip=0.0)
    good = evaluate(DownThenRight(env), env, episodes=2, progress=False, name="down-right")
    bad = evaluate(lambda obs: 0, env, episodes=2, progress=False, name="up")
    text = str(good)
    assert "success_rate" in text and "mean_steps" in text and "down-right" in text
    assert "<table>" in good._repr_html_()
    table = compare({"good": good, "bad": bad})
    text = str(table)
    assert "good" in text and "bad" in text and "mean_return" in text
    assert text.count("\n") >= 8
    assert "<th>bad</th>" in table._repr_html_()
    assert good.to_dict()["mean_steps"] == 8


def test_package_attribute_is_callable():
    r = course_lib.evaluate(lambda obs: 1, Counter(), episodes=2, progress=False)
    assert r.success_rate == 1.0 and r.mean_steps_success == 8
    r = course_lib.evaluate(lambda obs: 1, Counter(), episodes=2, progress=False, reset_options={"length": 3})
    assert r.success_rate == 1.0 and r.mean_steps == 3


def test_predict_style_policy_and_max_steps_cap():
    class SB3Like:  # stable-baselines3 models expose predict(obs, deterministic) -> (action, state)
        def predict(self, obs, deterministic=True):
            return 1, None

    r = evaluate(SB3Like(), Counter(), episodes=1, reset_options={"length": 50}, max_steps=7, progress=False)
    assert r.lengths == [7] and r.success_rate == 0.0


def test_random_policy_is_the_seeded_floor():
    import gymnasium as gym

    from course_lib.controllers.random_policy import RandomPolicy

    env = gym.make("course_lib/GridWorld-v0")
    a = [RandomPolicy(env, seed=4).act(None) for _ in range(1)] + [RandomPolicy(env.action_space, seed=4).act(None)]
    assert a[0] == a[1] and env.action_space.contains(a[0])
    result = course_lib.evaluate(RandomPolicy(env, seed=0), env, episodes=3, seed=0, progress=False, max_steps=50)
    assert result.episodes == 3
