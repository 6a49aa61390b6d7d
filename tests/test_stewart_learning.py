"""The Stewart rows of the experiment matrix, their reward, and what their training produced.

Training SAC from scratch to a useful policy takes tens of thousands of steps (minutes on
this machine; ``benchmarks/matrix_train.py``), far over a unit test's budget, and a few
thousand steps are not enough for a reliable improvement (SAC's first critic estimates are
noise: short probes got worse before they got better). So the learning is checked on its
product: the committed checkpoint, trained by the row itself, must do measurably better than
doing nothing on seeds it never trained on.
"""

import itertools
import json
import math

import gymnasium as gym
import numpy as np
import pytest

import course_lib  # noqa: F401  (registers the environments)
from course_lib import experiments
from course_lib.agents import load_policy
from course_lib.analysis import reward_lessons as lessons
from course_lib.analysis import training_phases
from course_lib.envs.stewart_rewards import PrecisionReward
from course_lib.experiments.stewart import ENV_KWARGS
from course_lib.viz.live_panel import play_episode


def test_every_algorithm_has_a_stewart_row():
    from course_lib.agents import registry

    for algo in registry.names():
        exp = experiments.get("stewart", algo)
        exp.config.validate()
        assert exp.env_kwargs == ENV_KWARGS
        env = exp.make_env()
        held = 6 if algo == "dqn" else 0  # DQN's increments: the held leg commands are observed too
        assert env.observation_space.shape == (24 + held,)
    dqn_env = experiments.get("stewart", "dqn").make_env()  # a branching head: one choice per leg
    assert dqn_env.action_space == gym.spaces.MultiDiscrete([5] * 6)
    levels = experiments.get("stewart", "dqn", "levels").make_env()  # the first row's 13-action menu
    assert isinstance(levels.action_space, gym.spaces.Discrete) and levels.action_space.n == 13
    assert experiments.get("stewart", "ppo_sil").config.sil is not None


def test_precision_reward_is_positive_bounded_and_falls_with_the_error():
    env = PrecisionReward(gym.make("course_lib/Stewart-v0", **ENV_KWARGS))
    base = gym.make("course_lib/Stewart-v0", **ENV_KWARGS)
    errors = [0.0, 0.001, 0.005, 0.02, 0.1]
    shaped = []
    for e in errors:
        shaped.append(
            env.wide_weight * math.exp(-e / env.wide_scale) + env.fine_weight * math.exp(-((e / env.fine_scale) ** 2))
        )
    assert all(a > b for a, b in itertools.pairwise(shaped)) and shaped[0] == pytest.approx(10.0) and shaped[-1] > 0
    env.reset(seed=3)
    base.reset(seed=3)
    a = np.full(6, 0.2, np.float32)
    _, r, _, _, info = env.step(a)
    _, r0, _, _, _ = base.step(a)
    e = info["position_error"]
    assert r - r0 == pytest.approx(5 * math.exp(-e / 0.03) + 5 * math.exp(-((e / 0.005) ** 2)))


@pytest.mark.parametrize("bad", [dict(wide_weight=-1.0), dict(fine_scale=0.0), dict(wide_scale=float("nan"))])
def test_precision_reward_rejects_bad_settings(bad):
    with pytest.raises(ValueError, match="PrecisionReward"):
        PrecisionReward(gym.make("course_lib/Stewart-v0"), **bad)


def test_the_reward_hacking_loophole_and_its_fix():
    out = lessons.reward_hacking(steps=200)
    unbounded, course_reward = out.values()
    assert unbounded["drop"]["fell"] and unbounded["drop"]["steps"] < 100
    assert unbounded["drop"]["return"] > unbounded["hold still"]["return"]  # the loophole
    assert (
        course_reward["drop"]["return"]
        < course_reward["hold still"]["return"]
        < course_reward["track (IK+PD)"]["return"]
    )


def test_training_phases_are_found_on_a_rising_curve():
    steps = np.arange(0, 100_000, 1000)
    returns = 1000 / (1 + np.exp(-(steps - 40_000) / 5000))  # a logistic rise around 40k
    ph = training_phases(steps, returns, window=1)
    assert 20_000 <= ph["exploration_end_step"] < 40_000 < ph["rapid_learning_end_step"] <= 60_000
    assert training_phases(steps, np.zeros(len(steps))) == {}


def test_the_trained_sac_checkpoint_tracks_the_circle():
    """What 1e5 steps of SAC learned (benchmarks/results/stewart_agents.json has the full table):
    to keep the platform up for whole episodes, where doing nothing lets it sag onto a stroke end,
    and to track the circle within millimetres, on seeds it never saw."""
    exp = experiments.get("stewart", "sac")
    if not exp.checkpoint.exists():
        pytest.skip("no SAC checkpoint yet: python -m course_lib train --robot stewart --algo sac, then promote")
    record = json.loads(exp.checkpoint.with_suffix(".json").read_text())
    assert record["experiment"] == "stewart_sac" and record["total_steps"] <= 100_000
    env = exp.make_env()
    policy = load_policy(exp.checkpoint, env)
    seeds = (4242, 4243)  # no training or benchmark episode used these
    options = {"trajectory": "circle"}
    learned = [play_episode(env, policy, seed=s, options=options) for s in seeds]
    still = [play_episode(env, lambda obs: np.zeros(6, np.float32), seed=s, options=options) for s in seeds]
    assert all(z["terminated"] for z in still)  # with no force the platform sags onto a stroke end
    assert all(e["steps"] == 1000 for e in learned)  # full 10 s episodes
    assert max(e["rms_mm"] for e in learned) < 10.0  # the chapter's aim is 5 mm on the benchmark's seeds
