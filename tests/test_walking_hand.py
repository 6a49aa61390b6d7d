"""benchmarks/humanoid_walk.py hand: a walking policy measured alone and with the helping hand of training."""

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from course_lib import experiments  # noqa: E402
from humanoid_walk import alone_and_with_hand, policies_of  # noqa: E402


def test_the_hand_pushes_a_robot_that_does_not_step_over_and_alone_it_stands():
    exp = experiments.get("humanoid", "sac", "walk")
    env = exp.make_env()
    shape = env.action_space.shape
    env.close()
    r = alone_and_with_hand(lambda obs: np.zeros(shape, np.float32), exp, episodes=1)  # the PD stand's own pose
    assert abs(r["alone"]["mean_speed"]) < 0.05 and r["alone"]["mean_seconds"] > 9.9  # the PD stand stands still
    # pushed forward, a robot that does not step falls on its face within seconds
    assert r["with_hand"]["mean_seconds"] < 5 and r["with_hand"]["mean_speed"] > 0.02


def test_the_policies_of_a_run_come_by_step_then_the_final_one(tmp_path):
    (tmp_path / "snapshots").mkdir()
    for name in ("step100000.pt", "step20000.pt", "notes.txt"):
        (tmp_path / "snapshots" / name).write_text("")
    assert [s for s, _ in policies_of(tmp_path)] == [20000, 100000]
    (tmp_path / experiments.POLICY_FILE).write_text("")
    assert [s for s, _ in policies_of(tmp_path)] == [20000, 100000, "final"]
