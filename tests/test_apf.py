"""Tests of the artificial potential field controller (source section 3.4) on MobileNav."""

from __future__ import annotations

import math

import numpy as np
import pytest

import course_lib
from course_lib.controllers.apf import APFConfig, APFController
from course_lib.envs.mobile_nav import MobileNavEnv
from course_lib.envs.nav_maps import MapConfig

OPEN = MapConfig(n_circles=(0, 0), n_walls=(0, 0), require_blocked=False)


def obs_of(raw=None, d=1.5, phi=0.0):
    raw = np.zeros(8) if raw is None else np.asarray(raw, dtype=float)
    return np.concatenate([raw / 4095.0, [d, phi]]).astype(np.float32)


def start_info(x=0.0, y=0.0, yaw=0.0):
    return {"encoders": np.zeros(2), "pose": np.array([x, y, yaw]), "goal": np.array([1.5, 0.0])}


def test_defaults_are_the_sources_parameters():
    c = APFConfig()
    assert (c.zeta, c.eta, c.q_star, c.d_max, c.k_v, c.k_w, c.v_max) == (0.5, 1.0, 0.2, 0.2, 1.5, 2.0, 0.12)
    assert (c.omega_max, c.wheel_radius, c.axle_length, c.timestep) == (6.28, 0.0205, 0.052, 0.064)
    assert (c.goal_tolerance, c.sensor_denominator, c.q_floor) == (0.05, 4000.0, 1e-6)
    assert c.ir_angles_deg == (15, 45, 90, 150, -150, -90, -45, -15)


def test_free_space_drives_at_the_wheel_limit_and_turns_towards_the_goal():
    apf = APFController()
    # goal straight ahead: v = 1.5 * 0.12 = 0.18 m/s asks 8.8 rad/s per wheel, clipped to 6.28
    assert np.allclose(apf.act(obs_of(), info=start_info()), [1.0, 1.0])
    apf.reset()
    a = apf.act(obs_of(), info=start_info(yaw=-math.pi / 4))  # goal 45 degrees to the left
    theta_err = math.pi / 4
    v = 1.5 * 0.12 * math.cos(theta_err)
    omega = 2.0 * theta_err
    expected = np.clip(np.array([v - 0.026 * omega, v + 0.026 * omega]) / 0.0205, -6.28, 6.28) / 6.28
    assert np.allclose(a, expected, atol=1e-6)
    assert a[1] > a[0]


def test_repulsion_matches_the_formula():
    apf = APFController()
    raw = np.zeros(8)
    raw[2] = 2000.0  # the sensor at +90 degrees (robot's left)
    F = apf.field(np.array([1.5, 0.0]), 0.0, raw)
    q = 0.2 * (1 - 2000.0 / 4000.0)
    magnitude = 1.0 * (1 / q - 1 / 0.2) / q**2
    assert np.allclose(F, [0.5 * 1.5, -magnitude])  # pushed to the right, away from the obstacle
    # the same reading with the robot turned by 90 degrees pushes along -x in the world
    F = apf.field(np.array([1.5, 0.0]), math.pi / 2, raw)
    assert np.allclose(F, [0.75 + magnitude, 0.0])
    # a faint reading (q just under Q*) barely pushes; no reading does not push at all
    assert np.allclose(apf.field(np.zeros(2), 0.0, np.zeros(8)), 0.0)


def test_obstacle_ahead_makes_it_back_off():
    apf = APFController()
    raw = np.zeros(8)
    raw[[0, 7]] = 1500.0  # both front sensors see something close
    a = apf.act(obs_of(raw), info=start_info())
    assert a.sum() < 0  # net backwards


def test_odometry_tracks_the_true_pose():
    env = MobileNavEnv(maps=OPEN)
    apf = APFController()
    obs, info = env.reset(seed=3)
    for _ in range(80):
        obs, r, term, trunc, info = env.step(apf.act(obs, info=info))
        if term or trunc:
            break
    assert np.linalg.norm(apf.pose[:2] - info["pose"][:2]) < 0.01
    assert abs(apf.pose[2] - info["pose"][2]) < 0.02


def test_reaches_the_goal_in_an_open_arena():
    result = course_lib.evaluate(APFController(), MobileNavEnv(maps=OPEN), episodes=3, progress=False)
    assert result.success_rate == 1.0 and result.collisions == 0.0
    # 1.4 m at 0.129 m/s is about 170 control steps
    assert 150 < result.mean_steps < 220


def test_through_evaluate_on_training_maps_is_reproducible():
    a = course_lib.evaluate(
        APFController(),
        "course_lib/MobileNav-v0",
        episodes=5,
        seed=0,
        progress=False,
        reset_options=lambda i: {"map_set": "train", "map_index": i},
    )
    b = course_lib.evaluate(
        APFController(),
        "course_lib/MobileNav-v0",
        episodes=5,
        seed=0,
        progress=False,
        reset_options=lambda i: {"map_set": "train", "map_index": i},
    )
    assert a.returns == b.returns
    assert a.success_rate > 0  # the field reaches the goal on some training maps
    obs_mode = course_lib.evaluate(
        APFController(state_source="observation"),
        "course_lib/MobileNav-v0",
        episodes=5,
        seed=0,
        progress=False,
        reset_options=lambda i: {"map_set": "train", "map_index": i},
    )
    assert obs_mode.success_rate > 0


def test_bad_input_raises():
    apf = APFController()
    with pytest.raises(ValueError, match="encoders"):
        apf.act(obs_of())  # odometry needs the info channel
    with pytest.raises(ValueError, match="shape"):
        apf.act(np.zeros(5), info=start_info())
    with pytest.raises(ValueError, match="eta"):
        APFController(eta=-1.0)
    with pytest.raises(ValueError, match="state_source"):
        APFController(state_source="lidar")
    a = APFController(state_source="observation").act(obs_of(phi=0.5))  # no info needed
    assert a.shape == (2,) and a.dtype == np.float32 and np.all(np.abs(a) <= 1)
