"""Every pretrained policy under course_lib/checkpoints/ belongs to a registered experiment, loads
with that experiment's env (spaces, wrappers) and acts, and has the record of the run beside it.
Each knows its env: it evaluates on its own env id, and builds its training env."""

import json

import numpy as np
import pytest

from course_lib import experiments
from course_lib.agents import load_policy
from course_lib.envs.wrappers.stack import wrapper_stack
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
        assert env.action_space.contains(
            np.asarray(action, dtype=env.action_space.dtype) if env.action_space.shape else action
        )
    finally:
        env.close()


# ----------------------------------------------------------------------------- a policy knows its env
@pytest.mark.parametrize("path", CHECKPOINTS, ids=lambda p: p.stem)
def test_checkpoint_evaluates_on_its_own_env_id(path):
    import course_lib

    policy = load_policy(path)
    record = json.loads(path.with_suffix(".json").read_text())
    assert policy.wrappers is not None
    assert [w["name"] for w in policy.wrappers] == [w["name"] for w in record["wrappers"]]
    result = course_lib.evaluate(policy, policy.env_id, episodes=1, max_steps=30, progress=False)
    assert result.episodes == 1 and 1 <= result.lengths[0] <= 30 and np.isfinite(result.mean_return)
    rows = {e.name: e for e in experiments.all_experiments()}
    env = policy.make_env()  # the full training stack, as the registered row builds it
    try:
        assert [w["name"] for w in wrapper_stack(env)] == [w["name"] for w in policy.wrappers]
        row_env = rows[path.stem].make_env()
        assert env.observation_space == row_env.observation_space and env.action_space == row_env.action_space
        row_env.close()
    finally:
        env.close()


def test_the_issues_case_mobilenav_ppo_on_its_env_id_and_on_a_bare_env():
    import gymnasium as gym

    import course_lib

    policy = course_lib.load_policy(CHECKPOINT_DIR / "mobilenav_ppo.pt")
    result = course_lib.evaluate(policy, "course_lib/MobileNav-v0", episodes=1, max_steps=20, progress=False)
    assert result.env_id == "course_lib/MobileNav-v0" and result.episodes == 1
    bare = gym.make("course_lib/MobileNav-v0")
    with pytest.raises(
        ValueError,
        match=r"Box\(12,\) float32, but this env .* Box\(10,\) float32: it was trained "
        r"with the wrappers PreviousAction; this env has no wrappers; "
        r"missing: PreviousAction",
    ):
        course_lib.evaluate(policy, bare, episodes=1, progress=False)
    dqn = course_lib.load_policy(CHECKPOINT_DIR / "mobilenav_dqn.pt")
    from course_lib.envs.wrappers import PreviousAction

    with pytest.raises(ValueError, match="missing: DiscretizeAction"):
        course_lib.evaluate(dqn, PreviousAction(bare), episodes=1, progress=False)


def test_shipped_records_and_files_say_the_same_wrappers():
    import torch

    for path in CHECKPOINTS:
        data = torch.load(path, map_location="cpu", weights_only=True)
        record = json.loads(path.with_suffix(".json").read_text())
        assert data["wrappers"] == record["wrappers"] and data["env_id"] == record["env_id"], path.name


def test_every_registered_row_has_a_recordable_wrapper_stack():
    from course_lib.envs.wrappers.stack import build_env, env_settings

    for exp in experiments.all_experiments():
        env = exp.make_env()
        try:
            stack = wrapper_stack(env)
            assert all(w["kwargs"] is not None for w in stack), (exp.name, stack)
            env_id, kwargs = env_settings(env)
            assert env_id == exp.env_id and kwargs is not None, exp.name
            again = build_env(env_id, kwargs, stack)
            assert wrapper_stack(again) == stack and again.observation_space == env.observation_space, exp.name
            again.close()
        finally:
            env.close()
