"""Every pretrained policy under course_lib/checkpoints/ belongs to a registered experiment, loads
with that experiment's env (spaces, wrappers) and acts, and has the record of the run beside it."""
import json

import numpy as np
import pytest

from course_lib import experiments
from course_lib.agents import load_policy
from course_lib.experiments import CHECKPOINT_DIR

CHECKPOINTS = sorted(CHECKPOINT_DIR.glob("*.pt"))


def test_there_are_checkpoints():
    assert len(CHECKPOINTS) >= 10


@pytest.mark.parametrize("path", CHECKPOINTS, ids=lambda p: p.stem)
def test_checkpoint_matches_its_experiment(path):
    rows = {e.name: e for e in experiments.all_experiments()}
    assert path.stem in rows, f"{path.name} belongs to no registered experiment"
    exp = rows[path.stem]
    record = json.loads(path.with_suffix(".json").read_text())
    assert record["total_steps"] > 0 and "machine" in record and "wall_clock_s" in record
    assert path.stat().st_size < 3_000_000, "pretrained policies stay small"
    env = exp.make_env()
    try:
        policy = load_policy(path, env)  # raises ValueError on a space mismatch
        obs, _ = env.reset(seed=0)
        action = policy.act(obs, deterministic=True)
        assert env.action_space.contains(np.asarray(action, dtype=env.action_space.dtype)
                                         if env.action_space.shape else action)
    finally:
        env.close()
