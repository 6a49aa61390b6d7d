"""The underwater thruster robot: API contract, physics, reward, baselines, manual control."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import course_lib
from course_lib.controllers.manual import ManualController, ManualPanel
from course_lib.controllers.underwater_scripted import UnderwaterScriptedController
from course_lib.envs.underwater import UnderwaterConfig, UnderwaterEnv

IDS = ["course_lib/Underwater-v0", "course_lib/UnderwaterContinuous-v0"]


def rollout(env, policy, seed):
    obs, info = env.reset(seed=seed)
    total, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total += reward
        steps += 1
        if terminated or truncated:
            return total, steps, info, terminated, truncated


# -- the gymnasium contract ----------------------------------------------------------
@pytest.mark.parametrize("env_id", IDS)
def test_passes_both_env_checkers(env_id):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # SB3 recommends [-1, 1] actions; the source's throttles are [0, 1]
        check_env(gym.make(env_id, render_mode="rgb_array").unwrapped)
        sb3_check_env(gym.make(env_id).unwrapped, warn=False)


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_episode(env_id):
    def trace(seed):
        env = gym.make(env_id)
        env.action_space.seed(123)
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for _ in range(300):
            obs, r, term, trunc, _ = env.step(env.action_space.sample())
            out.append(np.append(obs, r))
            if term or trunc:
                obs, _ = env.reset()
        return np.concatenate(out)

    np.testing.assert_array_equal(trace(7), trace(7))
    assert not np.array_equal(trace(7), trace(8))


@pytest.mark.parametrize("env_id", IDS)
def test_ten_thousand_random_steps_give_finite_float32_observations(env_id):
    env = gym.make(env_id)
    env.action_space.seed(0)
    obs, _ = env.reset(seed=0)
    episodes = 0
    for _ in range(10_000):
        obs, reward, term, trunc, info = env.step(env.action_space.sample())
        assert obs.dtype == np.float32 and obs.shape == (6,)
        assert np.all(np.isfinite(obs)) and math.isfinite(reward)
        assert env.observation_space.contains(obs)
        if term or trunc:
            episodes += 1
            obs, _ = env.reset()
    assert episodes >= 5


@pytest.mark.parametrize(
    "bad, words",
    [
        (4, "0..3"),
        (-1, "0..3"),
        (float("nan"), "NaN"),
        (1.5, "integer"),
        (np.array([1, 2]), "shape"),
        ("up", "integer"),
    ],
)
def test_discrete_env_rejects_bad_actions(bad, words):
    env = gym.make("course_lib/Underwater-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match=words):
        env.step(bad)


def test_discrete_env_accepts_numpy_integers():
    env = UnderwaterEnv()
    env.reset(seed=0)
    for a in (np.int64(2), np.array(2), np.array([3]), 1.0):
        env.step(a)


@pytest.mark.parametrize(
    "bad, words",
    [
        (np.array([0.5, np.nan, 0.0]), "NaN"),
        (np.array([0.5, 0.5]), "shape"),
        (np.ones((1, 3)), "shape"),
        (np.array([1.5, 0.0, 0.0]), r"\[0, 1\]"),
        (np.array([0.0, -0.2, 0.0]), r"\[0, 1\]"),
    ],
)
def test_continuous_env_rejects_bad_actions(bad, words):
    env = gym.make("course_lib/UnderwaterContinuous-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match=words):
        env.step(bad)


@pytest.mark.parametrize(
    "overrides, words",
    [
        ({"buoyancy_ratio": 1.2}, "buoyancy_ratio"),
        ({"dt": 0.0}, "dt"),
        ({"mass": float("nan")}, "mass"),
        ({"start_height": 50.0}, "start_height"),
        ({"no_such_field": 1}, "no_such_field"),
        ({"current_none_prob": 2.0}, "current_none_prob"),
    ],
)
def test_invalid_config_is_rejected(overrides, words):
    with pytest.raises(ValueError, match=words):
        UnderwaterEnv(**overrides)


def test_step_before_reset_is_an_error():
    with pytest.raises(RuntimeError, match="reset"):
        UnderwaterEnv().step(0)


# -- physics ---------------------------------------------------------------------------
def still_water(**overrides):
    return UnderwaterEnv(UnderwaterConfig(current_none_prob=1.0, **overrides))


def test_free_fall_sinks_slowly_but_too_fast_to_land_softly():
    env = still_water()
    env.reset(seed=0)
    for _ in range(100):
        obs, *_ = env.step(0)
    sink = -obs[3] * env.config.obs_velocity_scale
    assert (
        0.5 * env.config.max_landing_speed < env.config.max_landing_speed < sink < 3.0
    )  # terminal speed, not free fall in air
    _, _, info, terminated, _ = rollout(env, lambda o: 0, seed=0)
    assert terminated and info["landed"] and info["crashed"] and not info["success"]
    # Without buoyancy the same robot sinks much faster.
    heavy = still_water(buoyancy_ratio=0.0)
    for e in (env, heavy):
        e.reset(seed=0)
        for _ in range(30):  # 1.5 s, before either reaches the seabed
            e.step(0)
    assert -heavy.body.velocity[1] > 2 * -env.body.velocity[1]


def test_each_thruster_pushes_where_it_should():
    env = still_water()
    moves = {}
    for action in range(4):
        env.reset(seed=0)
        x0, y0 = env.body.position
        for _ in range(30):
            env.step(action)
        x, y = env.body.position
        moves[action] = (x - x0, y - y0, env.body.angle)
    assert moves[2][1] > 0 > moves[0][1]  # the bottom thruster lifts, free fall sinks
    assert abs(moves[2][0]) < 1e-6 and abs(moves[2][2]) < 1e-6  # straight up, no tilt
    assert moves[1][0] < 0 and moves[1][2] > 0  # right-side thruster: to the left, tilting left (counter-clockwise)
    assert moves[3][0] > 0 and moves[3][2] < 0  # left-side thruster: the mirror image
    assert moves[1][1] > moves[0][1]  # the 45-degree side thrusters also lift


def test_righting_moment_brings_a_tilted_robot_back():
    env = still_water()
    env.reset(seed=0)
    env.body.angle = 0.6
    for _ in range(100):
        env.step(0)
    assert abs(env.body.angle) < 0.1


def test_current_carries_the_robot():
    env = UnderwaterEnv()
    env.reset(seed=0)
    env.current = (0.3, 0.0)
    for _ in range(300):  # 15 s, three time constants of the linear drag (m / b1 = 5 s)
        obs, *_ = env.step(2 if env.body.velocity[1] < 0 else 0)  # hover, roughly
    assert obs[2] * env.config.obs_velocity_scale == pytest.approx(0.3, abs=0.03)


def test_current_is_drawn_per_episode_and_sometimes_still():
    env = UnderwaterEnv()
    currents = [env.reset(seed=s) and env.current for s in range(200)]
    still = sum(c == (0.0, 0.0) for c in currents)
    assert 0.1 < still / 200 < 0.4  # current_none_prob = 0.25
    strengths = [math.hypot(*c) for c in currents]
    assert max(strengths) <= env.config.current_max_speed and len(set(currents)) > 100


def test_flag_and_waypoints_are_random_and_between_start_and_flag():
    env = UnderwaterEnv()
    flags = set()
    for seed in range(20):
        env.reset(seed=seed)
        c = env.config
        flags.add(round(env.target[0], 6))
        assert c.target_margin <= env.target[0] <= c.world_width - c.target_margin
        ys = env.waypoints[:, 1]
        assert len(ys) == c.n_waypoints and np.all(np.diff(ys) < 0) and np.all((ys > 0) & (ys < c.start_height))
    assert len(flags) == 20


def test_leaving_the_world_ends_the_episode_with_a_penalty():
    env = still_water()
    total, steps, info, terminated, _ = rollout(env, lambda o: 1, seed=0)  # right-side thruster forever
    assert terminated and info["out_of_bounds"] and not info["landed"] and steps < 1000
    assert total < -env.config.out_of_bounds_penalty / 2


def test_truncated_at_max_episode_steps():
    env = UnderwaterEnv(max_episode_steps=50)
    env.reset(seed=0)
    for t in range(50):
        _, _, terminated, truncated, _ = env.step(2 if t % 2 else 0)
        assert not terminated
    assert truncated


# -- reward ----------------------------------------------------------------------------
def test_dense_reward_is_the_source_formula():
    env = still_water()
    c = env.config
    env.reset(seed=3)
    d0, v0, a0 = env._measure()
    for action in (2, 1, 0, 3, 0, 0):
        _, reward, *_ = env.step(action)
        d1, v1, a1 = env._measure()
        energy = {0: 0.0, 1: c.energy_side, 2: c.energy_bottom, 3: c.energy_side}[action]
        expected = -(c.k_distance * (d1 - d0) + c.k_velocity * (v1 - v0) + c.k_tilt * (a1 - a0)) - energy
        assert reward == pytest.approx(expected, abs=1e-9)
        d0, v0, a0 = d1, v1, a1


def test_waypoints_pay_once_and_a_crash_costs_the_penalty():
    # Free fall: the return is the potential difference, minus the crash penalty, plus the waypoints passed.
    env = still_water()
    c = env.config
    env.reset(seed=0)
    start = env._potential
    total, _, info, _, _ = rollout(env, lambda o: 0, seed=0)
    end = -(c.k_distance * info["distance"] + c.k_velocity * info["landing_speed"] + c.k_tilt * 0.0)
    assert info["crashed"]
    assert total == pytest.approx(
        end - start - c.crash_penalty + c.waypoint_reward * info["waypoints_passed"], abs=1e-6
    )


def test_scripted_controller_lands_softly_on_the_flag_and_passes_the_sources_return_test():
    for env_id in IDS:
        result = course_lib.evaluate(
            UnderwaterScriptedController(gym.make(env_id)), env_id, episodes=20, seed=0, progress=False
        )
        assert result.success_rate >= 0.8, (env_id, result.success_rate)
        assert result.collision_rate == 0.0 and result.extra["landing_speed"] < 1.0
        assert np.mean(np.array(result.returns) > UnderwaterConfig().success_return) >= 0.8


def test_doing_nothing_never_succeeds():
    result = course_lib.evaluate(lambda obs: 0, "course_lib/Underwater-v0", episodes=10, seed=0, progress=False)
    assert result.success_rate == 0.0 and result.collision_rate == 1.0


def test_scripted_controller_rejects_a_bad_observation():
    with pytest.raises(ValueError, match="6 finite"):
        UnderwaterScriptedController().act(np.zeros(5))


# -- pictures ----------------------------------------------------------------------------
def test_rgb_frames_show_the_thruster_flames():
    env = gym.make("course_lib/Underwater-v0", render_mode="rgb_array")
    env.reset(seed=0)
    env.step(0)
    off = env.render()
    env.unwrapped.throttles = (0.0, 1.0, 0.0)
    on = env.render()
    assert off.dtype == np.uint8 and off.ndim == 3 and off.shape[2] == 3
    flame = np.all(on == (255, 140, 0), axis=-1) & ~np.all(off == (255, 140, 0), axis=-1)
    assert flame.sum() > 20


# -- manual control ----------------------------------------------------------------------
def test_manual_controller_follows_key_events():
    m = ManualController()
    assert m.act(None) == 0
    m.handle_event({"type": "keydown", "key": "ArrowUp"})
    assert m.act(None) == 2
    m.press("ArrowLeft")  # the latest key wins: go left = the right-side thruster
    assert m.act(None) == 1
    m.release("ArrowLeft")
    assert m.act(None) == 2
    m.release("ArrowUp")
    m.press("x")  # not a control key
    assert m.act(None) == 0
    m.pulse("d", steps=2)
    assert [m.act(None) for _ in range(3)] == [3, 3, 0]
    with pytest.raises(ValueError, match="keyup"):
        m.handle_event({"type": "keypress", "key": "a"})


def test_manual_controller_continuous_fires_every_held_thruster():
    m = ManualController(gym.make("course_lib/UnderwaterContinuous-v0"))
    m.press("w")
    m.press("a")
    np.testing.assert_array_equal(m.act(None), [1.0, 1.0, 0.0])  # [right, bottom, left]


def test_manual_panel_runs_without_a_browser():
    env = gym.make("course_lib/Underwater-v0", render_mode="rgb_array")
    panel = ManualPanel(env, seed=0, show=False)
    y0 = env.unwrapped.body.position[1]
    panel.buttons["up"].click()  # fires the bottom thruster for pulse_steps steps
    panel.tick()
    assert env.unwrapped.throttles == (0.0, 1.0, 0.0)
    panel.keybox.value = "a"  # typing a key pulses its thruster
    panel.tick()
    assert env.unwrapped.throttles == (1.0, 0.0, 0.0)
    assert panel.image.value[:4] == b"\x89PNG" and "return" in panel.status.value
    while not panel.done:
        panel.tick()
    assert env.unwrapped.body.position[1] < y0  # mostly free fall: it sank to the seabed
    assert panel.info["crashed"] and "crashed" in panel.status.value
    panel.new_episode()
    assert not panel.done and panel.total == 0.0


def test_reset_options_set_up_a_chosen_scenario():
    env = UnderwaterEnv()
    obs, _ = env.reset(seed=5, options={"target_x": 4.0, "current": (0.3, -0.1)})
    assert env.target[0] == 4.0 and env.current == (0.3, -0.1)
    assert obs[0] == pytest.approx((4.0 - 10.0) / 10.0)
    assert np.all(env.waypoints[:, 0] < 10.0)  # the waypoints follow the flag to the left
    with pytest.raises(ValueError, match="target_x"):
        env.reset(seed=5, options={"target_x": 0.5})
    with pytest.raises(ValueError, match="current"):
        env.reset(seed=5, options={"current": (np.nan, 0.0)})
    with pytest.raises(ValueError, match="unknown"):
        env.reset(seed=5, options={"wind": 1})
