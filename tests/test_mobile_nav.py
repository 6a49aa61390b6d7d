"""Tests of the mobile robot env (course_lib/MobileNav-v0) and its obstacle maps."""

from __future__ import annotations

import math
import time

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import course_lib  # noqa: F401  (registers the env)
from course_lib.envs.mobile_nav import EPUCK_IR_TABLE, MobileNavEnv, wrap_angle
from course_lib.envs.nav_maps import MapConfig, generate_map, get_map, map_seed, occupancy

OPEN = MapConfig(n_circles=(0, 0), n_walls=(0, 0), require_blocked=False)  # an empty walled arena
WHEEL_SPEED = 6.28 * 0.0205  # m/s at full wheel speed


def open_env(**kw):
    return MobileNavEnv(maps=OPEN, start_pos_noise=0.0, start_yaw_noise=0.0, **kw)


def table_raw(distance):
    d, raw = zip(*EPUCK_IR_TABLE, strict=True)
    return float(np.interp(distance, d, raw))


def test_env_checkers_and_registration():
    check_env(gym.make("course_lib/MobileNav-v0").unwrapped)  # through make: also checks rgb_array
    sb3_check_env(MobileNavEnv())
    env = gym.make("course_lib/MobileNav-v0", map_set="test")
    obs, info = env.reset(seed=0)
    assert obs.shape == (10,) and obs.dtype == np.float32
    assert info["map_set"] == "test"


def test_same_seed_same_episode():
    def run(seed):
        env = MobileNavEnv()
        obs, info = env.reset(seed=seed)
        rng = np.random.default_rng(0)
        out = [obs]
        for _ in range(60):
            obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
            out.append(np.append(obs, r))
            if term or trunc:
                break
        return np.concatenate(out), info.get("map_index")

    a, _ = run(5)
    b, _ = run(5)
    c, _ = run(6)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_bad_actions_and_config_raise():
    env = MobileNavEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0], np.float32))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3, np.float32))
    with pytest.raises(ValueError, match=r"\[-1, 1\]"):
        env.step(np.array([1.5, 0.0], np.float32))
    with pytest.raises(ValueError, match="unknown MobileNavConfig"):
        MobileNavEnv(wheel_radiuss=0.02)
    with pytest.raises(ValueError, match="map_set"):
        MobileNavEnv(map_set="validation")
    with pytest.raises(ValueError, match="map_index"):
        MobileNavEnv(map_set="train", map_index=5)
    with pytest.raises(ValueError, match="wheel_radius"):
        MobileNavEnv(wheel_radius=0.0)
    with pytest.raises(ValueError, match="reverse_penalty"):
        MobileNavEnv(reverse_penalty=-1.0)
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"map": 3})
    with pytest.raises(ValueError, match="map_index"):
        env.reset(options={"map_set": "test", "map_index": 100})


def test_random_steps_stay_finite_and_in_space():
    env = MobileNavEnv()
    env.action_space.seed(0)
    obs, _ = env.reset(seed=0)
    for t in range(10_000):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        assert np.all(np.isfinite(obs)) and math.isfinite(r)
        assert env.observation_space.contains(obs), obs
        if term or trunc:
            obs, _ = env.reset(seed=t)


def test_kinematics_straight_spin_and_encoders():
    env = open_env()
    env.reset(seed=0)
    for _ in range(10):
        obs, r, *_, info = env.step(np.array([1.0, 1.0], np.float32))
    x, y, yaw = info["pose"]
    assert x == pytest.approx(10 * 0.064 * WHEEL_SPEED, rel=1e-6) and abs(y) < 1e-9 and abs(yaw) < 1e-9
    assert info["path_length"] == pytest.approx(x, rel=1e-6)
    assert np.allclose(info["encoders"], 10 * 0.064 * 6.28)

    env.reset(seed=0)
    obs, *_, info = env.step(np.array([-1.0, 1.0], np.float32))  # spin on the spot, counter-clockwise
    assert info["pose"][2] == pytest.approx(2 * WHEEL_SPEED / 0.052 * 0.064, rel=1e-6)
    assert np.hypot(*info["pose"][:2]) < 1e-9
    assert np.allclose(info["encoders"], [-6.28 * 0.064, 6.28 * 0.064])

    env.reset(seed=0)
    obs, *_, info = env.step(np.array([0.5, 1.0], np.float32))
    assert np.allclose(info["encoders"], [3.14 * 0.064, 6.28 * 0.064])


def test_observation_distance_and_bearing():
    env = open_env()
    obs, info = env.reset(seed=0)
    assert obs[8] == pytest.approx(1.5) and obs[9] == pytest.approx(0.0, abs=1e-7)
    obs = env.place_robot(1.5, -0.5, 0.0)  # goal straight "up": bearing +90 degrees
    assert obs[8] == pytest.approx(0.5) and obs[9] == pytest.approx(math.pi / 2)
    obs = env.place_robot(1.5, -0.5, math.pi)
    assert obs[9] == pytest.approx(-math.pi / 2)
    assert wrap_angle(3 * math.pi) == pytest.approx(-math.pi)


def test_ir_rays_read_the_webots_table_and_grow_when_near():
    env = open_env()
    env.reset(seed=0)
    assert np.all(env.place_robot(0.5, 0.0, 0.0)[:8] == 0.0)  # open space: the rays skip the robot itself
    x_wall = 1.8 - 0.01  # inner face of the right-hand arena wall
    readings = []
    for gap in (0.06, 0.03, 0.01):  # body edge to wall
        obs = env.place_robot(x_wall - 0.037 - gap, 0.0, 0.0)
        raw = env.unwrapped._raw
        # the +-15 degree sensors sit on the body's edge and see the wall along slanted rays
        c15 = math.cos(math.radians(15))
        assert raw[0] == pytest.approx(table_raw((gap + 0.037 * (1 - c15)) / c15), rel=1e-3)
        assert raw[0] == pytest.approx(raw[7])
        assert np.all(raw[3:5] == 0.0)  # the rear sensors see nothing
        assert obs[0] == pytest.approx(raw[0] / 4095)
        readings.append(raw[0])
    assert readings[0] < readings[1] < readings[2]


def test_reward_terms():
    env = open_env()
    env.reset(seed=0)
    _, r, term, trunc, info = env.step(np.array([1.0, 1.0], np.float32))
    assert r == pytest.approx((1.5 - info["distance"]) - 0.01)
    assert not (term or trunc or info["near_obstacle"])

    weighted = open_env(progress_weight=10.0)
    weighted.reset(seed=0)
    _, r, *_, info = weighted.step(np.array([1.0, 1.0], np.float32))
    assert r == pytest.approx(10 * (1.5 - info["distance"]) - 0.01)

    # reverse_penalty charges backward speed only, in proportion (half speed back: half the penalty)
    for action, share in (([-0.5, -0.5], 0.5), ([-1.0, 1.0], 0.0), ([1.0, 1.0], 0.0)):
        rewards = []
        for env_ in (open_env(), open_env(reverse_penalty=2.0)):
            env_.reset(seed=0)
            rewards.append(env_.step(np.array(action, np.float32))[1])
        assert rewards[1] == pytest.approx(rewards[0] - 2.0 * share)

    env.place_robot(0.5, 0.6 - 0.01 - 0.037 - 0.005, math.pi / 2)  # 5 mm from the top wall, facing it
    _, r, term, _, info = env.step(np.zeros(2, np.float32))
    assert info["near_obstacle"] and not term
    assert r == pytest.approx(-0.01 - 10.0)

    env.place_robot(1.5 - 0.105, 0.0, 0.0)  # just outside the 0.10 m goal zone
    _, r, term, _, info = env.step(np.array([1.0, 1.0], np.float32))
    assert term and info["success"]
    assert r == pytest.approx(0.105 - info["distance"] - 0.01 + 100.0)


def test_collision_ends_episode_and_truncation():
    env = open_env()
    env.reset(seed=0)
    env.place_robot(1.8 - 0.01 - 0.037 - 0.02, 0.3, 0.0)  # 2 cm from the wall, facing it
    for t in range(20):
        _, r, term, trunc, info = env.step(np.array([1.0, 1.0], np.float32))
        if term:
            steps_to_wall = t + 1
            break
    assert term and info["collision"] and not info["success"]
    assert 2 <= steps_to_wall <= 5  # 2 cm at 8.2 mm per step

    env = open_env(max_steps=5)
    env.reset(seed=0)
    for _ in range(5):
        *_, term, trunc, _ = env.step(np.zeros(2, np.float32))
    assert trunc and not term


def test_map_sets_are_disjoint_solvable_and_selectable():
    cfg = MapConfig()
    train = {map_seed("train", i) for i in range(5)}
    test = {map_seed("test", i) for i in range(100)}
    assert len(train) == 5 and len(test) == 100 and not train & test
    assert generate_map(map_seed("test", 3)) == get_map(map_seed("test", 3))  # a seed is one map
    assert get_map(map_seed("test", 3)) != get_map(map_seed("test", 4))
    for seed in sorted(train | test):
        m = get_map(seed)
        assert math.isfinite(m.path_length) and m.path_length >= 1.5
        assert len(m.circles) + len(m.boxes) >= 3
        # start and goal are clear of every obstacle by more than the robot's body
        occ = occupancy(m.circles, m.boxes, cfg, inflate=cfg.robot_radius)
        for px, py in (m.start, m.goal):
            row, col = int((py + 0.6) / 0.01), int((px + 0.3) / 0.01)
            assert not occ[row, col]

    env = MobileNavEnv(map_set="test", map_index=42)
    _, info = env.reset(seed=0)
    assert info["map_seed"] == map_seed("test", 42)
    _, info = env.reset(seed=0, options={"map_set": "train", "map_index": 2})
    assert info["map_seed"] == map_seed("train", 2)
    seen = {MobileNavEnv().reset(seed=s)[1]["map_index"] for s in range(30)}
    assert seen == set(range(5))  # without an index, resets spread over the five training maps


def test_render_rgb_array_is_fast():
    env = MobileNavEnv(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape == (240, 420, 3)
    assert (frame == (40, 80, 200)).all(axis=2).sum() > 50  # the robot's blue body is drawn
    t = time.perf_counter()
    for _ in range(100):
        env.step(np.array([0.5, 0.4], np.float32))
        env.render()
    assert time.perf_counter() - t < 2.0
