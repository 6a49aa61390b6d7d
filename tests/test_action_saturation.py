"""benchmarks/action_saturation.py: the share of a policy's action components at the bounds."""

import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from action_saturation import saturation  # noqa: E402


class Constant:
    def __init__(self, action):
        self.action = np.asarray(action, np.float32)

    def act(self, obs, deterministic=True):
        return self.action


def test_a_bang_bang_policy_is_all_at_the_bounds_and_a_centred_one_none():
    env = gym.make("Pendulum-v1")  # actions in [-2, 2]: normalised before they are judged
    try:
        bang = saturation(Constant([2.0]), env, steps=250)
        centred = saturation(Constant([0.5]), env, steps=250)
    finally:
        env.close()
    assert bang["share_at_bounds"] == 1.0 and bang["mean_abs_action"] == 1.0
    assert centred["share_at_bounds"] == 0.0 and centred["mean_abs_action"] == 0.25
    assert bang["episodes_begun"] == 2  # Pendulum ends at 200 steps, the next episode began


def test_a_td3_actor_shows_its_output_before_the_tanh_and_a_stuck_component_is_named():
    import torch

    from course_lib.agents import TD3, TD3Config

    agent = TD3("Pendulum-v1", TD3Config(seed=0, hidden=(8,), torch_threads=1))
    with torch.no_grad():
        agent.actor.net[-1].weight.zero_()
        agent.actor.net[-1].bias.fill_(-50.0)  # the one output pushed far past its tanh
    env = gym.make("Pendulum-v1")
    try:
        stuck = saturation(agent.policy(), env, steps=50)
        constant = saturation(Constant([0.5]), env, steps=5)
    finally:
        env.close()
    assert stuck["preactivation"] == {"mean": [-50.0], "min": [-50.0], "max": [-50.0]}
    assert stuck["share_at_bounds_per_component"] == [1.0]
    assert "preactivation" not in constant  # no actor to look into
