"""The humanoid rows, the pretrained standing policy, and the sim-to-real tools on both 3-D robots."""

import functools

import gymnasium as gym
import numpy as np
import pytest

import course_lib  # noqa: F401
from course_lib import experiments
from course_lib.agents import load_policy
from course_lib.controllers.ik_pd import IKPDController
from course_lib.envs.wrappers import (
    ActionLowPass,
    ActionRecorder,
    FixedPerturbation,
    ObservationNoise,
    RandomizationConfig,
    domain_randomized,
)
from course_lib.experiments.humanoid import EVAL_PUSHES


def test_humanoid_rows_make_working_envs():
    rows = [e for e in experiments.all_experiments() if e.robot == "humanoid"]
    assert {e.name for e in rows} >= {
        "humanoid_ppo_stand",
        "humanoid_ppo_walk",
        "humanoid_sac_stand",
        "humanoid_td3_stand",
        "humanoid_dqn_stand",
        "humanoid_ppo_stand_dr",
    }
    for exp in rows:
        env = exp.make_env()
        env.reset(seed=0)
        env.step(env.action_space.sample())
        env.close()
    dqn = experiments.get("humanoid", "dqn", "stand").make_env()
    assert dqn.action_space.n == 1 + 18 * 2  # one joint at a time, +-1


def test_pretrained_ppo_stands_under_pushes():
    exp = experiments.get("humanoid", "ppo", "stand")
    policy = load_policy(exp.checkpoint, exp.env_id)
    env = gym.make(exp.env_id, **EVAL_PUSHES)
    for seed in (1000, 1001):
        obs, _ = env.reset(seed=seed)
        while True:
            obs, _, terminated, truncated, info = env.step(policy.act(obs, deterministic=True))
            if terminated or truncated:
                break
        assert truncated and not info["fallen"], f"fell at {info['time']} s on seed {seed}"


def test_domain_randomized_humanoid_is_seeded():
    def first(seed):
        env = domain_randomized(gym.make("course_lib/HumanoidStand-v0"), RandomizationConfig(), push_body="torso")
        obs, info = env.reset(seed=seed)
        obs, *_ = env.step(np.zeros(18, np.float32))
        return obs, info["randomization"]["mass_scale"]

    (a, ma), (b, mb), (_, mc) = first(0), first(0), first(1)
    assert np.array_equal(a, b) and np.array_equal(ma, mb)
    assert not np.allclose(ma, mc)


def test_low_pass_calms_a_noisy_controller():
    def change(filtered):
        recorder = ActionRecorder(gym.make("course_lib/Stewart-v0"))
        env = ObservationNoise(recorder, std=0.05)
        env = ActionLowPass(env, alpha=0.5) if filtered else env
        controller = IKPDController(env)
        obs, _ = env.reset(seed=0)
        for _ in range(100):
            obs, *_ = env.step(controller.act(obs))
        return recorder.mean_action_change()

    assert change(True) < 0.7 * change(False)


def test_heavier_payload_costs_ikpd_accuracy():
    def rms(wrappers):
        env = gym.make("course_lib/Stewart-v0")
        for wrap in wrappers:
            env = wrap(env)
        controller = IKPDController(gym.make("course_lib/Stewart-v0"))  # its model: the nominal payload
        obs, _ = env.reset(seed=0)
        errors = []
        for _ in range(300):
            obs, _, terminated, _, info = env.step(controller.act(obs))
            errors.append(info["position_error"])
            assert not terminated
        return np.sqrt(np.mean(np.square(errors)))

    heavy = functools.partial(FixedPerturbation, mass_scale={"platform": 2.0})
    assert rms([heavy]) > 1.2 * rms([])


def test_progress_curriculum_lowers_the_standing_share():
    from course_lib.envs.wrappers import ProgressCurriculum

    env = ProgressCurriculum(gym.make("course_lib/HumanoidWalk-v0"), steps=10)
    _, info = env.reset(seed=0)
    assert info["stand_weight"] == pytest.approx(0.8)  # the source's 80% at the start
    for _ in range(10):
        env.step(np.zeros(18, np.float32))
    _, info = env.reset(seed=1)
    assert info["curriculum_progress"] == 1.0 and info["stand_weight"] < 0.8
    with pytest.raises(ValueError, match="set_curriculum_progress"):
        ProgressCurriculum(gym.make("Pendulum-v1"), steps=10)
