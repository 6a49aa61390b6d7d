"""benchmarks/mobile_agents.py direction: the share of steps driven backwards, read from the robot's pose."""

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from course_lib import experiments  # noqa: E402
from mobile_agents import drive  # noqa: E402


class Constant:
    """A policy with one action, whatever it sees."""

    def __init__(self, action):
        self.action = np.array(action, np.float32)

    def act(self, obs, deterministic=True):
        return self.action


@pytest.mark.parametrize(
    "action, share",
    [((-1.0, -1.0), "backward_share"), ((1.0, 1.0), "forward_share"), ((1.0, -1.0), "on_the_spot_share")],
)
def test_a_constant_policy_is_read_as_the_way_it_drives(action, share):
    env = experiments.get("mobilenav", "ppo").make_env()
    result = drive(Constant(action), env, episodes=2, deterministic=True)
    assert result[share] > 0.9 and result["episodes"] == 2
    assert result["success_rate"] + result["contact_rate"] + result["time_out_rate"] == pytest.approx(1.0)
    if share == "on_the_spot_share":  # spinning on the spot never reaches the goal nor an obstacle
        assert result["time_out_rate"] == 1.0
