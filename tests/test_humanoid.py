"""Tests of the humanoid: its model, reward terms, environment and PD-stand baseline."""

import functools
import math
import os

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering, before MuJoCo makes a context

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import course_lib  # noqa: F401  (registers the environments)
from course_lib.controllers.pd_stand import PDStandController
from course_lib.envs import humanoid_rewards as rw
from course_lib.envs.humanoid import HumanoidConfig, HumanoidEnv, HumanoidStandEnv, HumanoidWalkEnv

N = 18


def run_pd_stand(env, seed, steps=None):
    """Run the PD stand for one episode; return the last info and whether it fell."""
    controller = PDStandController(env)
    obs, _ = env.reset(seed=seed)
    for _ in range(steps or 10_000):
        obs, _, terminated, truncated, info = env.step(controller.act(obs))
        if terminated or truncated:
            break
    return info, terminated


# -- the model ----------------------------------------------------------------------------
def test_model_is_a_compact_pd_driven_humanoid():
    env = HumanoidEnv()
    m = env.model
    assert m.nu == N and env.n_joints == N
    assert env.dt == pytest.approx(0.02)  # 50 Hz control
    assert m.opt.timestep == pytest.approx(0.005)
    # Position actuators: gain kp > 0 and bias -kp*q - kv*qdot (a PD loop), torque-limited.
    assert np.all(m.actuator_gainprm[:, 0] > 0)
    assert np.allclose(m.actuator_biasprm[:, 1], -m.actuator_gainprm[:, 0])
    assert np.all(m.actuator_biasprm[:, 2] < 0)
    assert np.all(m.actuator_forcelimited) and np.all(m.actuator_forcerange[:, 1] > 0)
    assert np.all(m.actuator_forcerange[:, 1] <= 150)  # N m: a motor, not a magic force
    # The standing keyframe lies inside the joint ranges, and ctrl ranges equal them.
    lo, hi = m.jnt_range[1:, 0], m.jnt_range[1:, 1]
    assert np.all(env.standing_pose > lo) and np.all(env.standing_pose < hi)
    assert np.allclose(m.actuator_ctrlrange, m.jnt_range[1:])
    # Only geoms the meshcat viewer can draw, each with a colour.
    allowed = {
        mujoco.mjtGeom.mjGEOM_PLANE,
        mujoco.mjtGeom.mjGEOM_SPHERE,
        mujoco.mjtGeom.mjGEOM_CAPSULE,
        mujoco.mjtGeom.mjGEOM_BOX,
        mujoco.mjtGeom.mjGEOM_CYLINDER,
        mujoco.mjtGeom.mjGEOM_ELLIPSOID,
    }
    assert set(m.geom_type.tolist()) <= {int(g) for g in allowed}
    assert m.nmesh == 0


# -- the reward terms ---------------------------------------------------------------------
def test_pose_reward_is_one_at_the_standing_pose_and_falls_with_deviation():
    q0 = np.linspace(-0.5, 0.5, N)
    assert rw.pose_reward(q0, q0, 0.25) == pytest.approx(1.0)
    near, far = rw.pose_reward(q0 + 0.05, q0, 0.25), rw.pose_reward(q0 + 0.3, q0, 0.25)
    assert 1.0 > near > far > 0.0
    assert rw.pose_reward(q0 + 0.25, q0, 0.25) == pytest.approx(math.exp(-1.0))


def test_upright_reward_measures_tilt():
    assert rw.upright_reward((0.0, 0.0, -1.0), 0.3) == pytest.approx(1.0)
    tilt = 0.3
    g = (math.sin(tilt), 0.0, -math.cos(tilt))
    assert rw.upright_reward(g, 0.3) == pytest.approx(math.exp(-1.0))
    assert rw.upright_reward((0.0, 0.0, 1.0), 0.3) < 1e-6  # upside down


def test_alive_reward():
    assert rw.alive_reward(False) == 1.0 and rw.alive_reward(True) == 0.0


def test_forward_velocity_reward_tracks_the_command():
    assert rw.forward_velocity_reward(0.5, 0.5, 0.5) == pytest.approx(1.0)
    assert rw.forward_velocity_reward(0.0, 0.5, 0.5) == pytest.approx(math.exp(-1.0))
    assert rw.forward_velocity_reward(0.4, 0.5, 0.5) > rw.forward_velocity_reward(1.2, 0.5, 0.5)


def test_linear_velocity_kernel_pays_the_same_for_every_step_toward_the_command():
    lin = functools.partial(rw.forward_velocity_reward, command=0.5, sigma=1.0, kernel="linear")
    assert lin(0.5) == pytest.approx(1.0) and lin(0.0) == pytest.approx(0.5) and lin(-2.0) == 0.0
    assert lin(0.2) - lin(0.1) == pytest.approx(lin(0.4) - lin(0.3))  # constant slope below the command
    assert lin(0.7) == pytest.approx(lin(0.3))  # overshooting costs as much as falling short
    with pytest.raises(ValueError, match="velocity_kernel"):
        rw.RewardConfig(velocity_kernel="cubic").validate()


def test_feet_clearance_rewards_lifted_swinging_feet():
    # Feet at rest cost nothing, wherever they are.
    assert rw.feet_clearance_reward([0.0, 0.0], [0.0, 0.0], 0.08, 0.01) == pytest.approx(1.0)
    dragging = rw.feet_clearance_reward([0.0, 0.0], [1.0, 0.0], 0.08, 0.01)
    lifted = rw.feet_clearance_reward([0.08, 0.0], [1.0, 0.0], 0.08, 0.01)
    assert lifted == pytest.approx(1.0) and dragging == pytest.approx(math.exp(-(0.08**2) / 0.01))


def test_contact_forces_reward_penalises_only_excess_force():
    assert rw.contact_forces_reward([0.5, 0.5], 1.2, 0.5) == pytest.approx(1.0)
    assert rw.contact_forces_reward([1.7, 0.0], 1.2, 0.5) == pytest.approx(math.exp(-1.0))
    assert rw.contact_forces_reward([3.0, 2.0], 1.2, 0.5) < rw.contact_forces_reward([1.7, 0.0], 1.2, 0.5)


def test_action_smoothness_reward():
    a = np.full(N, 0.3)
    assert rw.action_smoothness_reward(a, a, 0.5) == pytest.approx(1.0)
    assert rw.action_smoothness_reward(a + 0.5, a, 0.5) == pytest.approx(math.exp(-1.0))


def test_standing_terms_carry_80_percent_at_the_start_of_walking():
    cfg = rw.RewardConfig()
    w0 = rw.curriculum_stand_weight(0.0, cfg)
    assert w0 == pytest.approx(0.8)
    weights = rw.term_weights(cfg, w0)
    assert sum(weights.values()) == pytest.approx(1.0)
    assert sum(weights[n] for n in rw.STANDING_TERMS) == pytest.approx(0.8)
    # With every term perfect the reward is 1, and the standing terms alone give 0.8 of it.
    perfect = dict.fromkeys(rw.TERMS, 1.0)
    assert rw.total_reward(perfect, weights) == pytest.approx(1.0)
    only_standing = {n: (1.0 if n in rw.STANDING_TERMS else 0.0) for n in rw.TERMS}
    assert rw.total_reward(only_standing, weights) == pytest.approx(0.8)
    # The curriculum shifts the weight toward walking.
    w1 = rw.curriculum_stand_weight(1.0, cfg)
    assert w1 == pytest.approx(cfg.stand_weight_end) and w1 < w0
    assert rw.curriculum_stand_weight(0.5, cfg) == pytest.approx((w0 + w1) / 2)
    # The configuration scales weigh terms within their group.
    heavy = rw.term_weights(rw.RewardConfig(pose=2.0, upright=1.0, alive=1.0), 1.0)
    assert heavy["pose"] == pytest.approx(0.5) and heavy["forward_velocity"] == 0.0


@pytest.mark.parametrize(
    "bad", [dict(pose=-1.0), dict(pose=0.0, upright=0.0, alive=0.0), dict(stand_weight_start=1.5), dict(pose_sigma=0.0)]
)
def test_reward_config_rejects_bad_values(bad):
    with pytest.raises(ValueError):
        rw.RewardConfig(**bad).validate()
    with pytest.raises(ValueError, match="progress"):
        rw.curriculum_stand_weight(1.5, rw.RewardConfig())


# -- the environment ----------------------------------------------------------------------
@pytest.mark.filterwarnings("ignore:.*infinity")  # velocities have no natural bound
@pytest.mark.parametrize(
    "env_id", ["course_lib/Humanoid-v0", "course_lib/HumanoidStand-v0", "course_lib/HumanoidWalk-v0"]
)
def test_env_checkers_pass(env_id):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=False)


def test_registered_ids_pick_the_task():
    assert gym.make("course_lib/Humanoid-v0").unwrapped.config.task == "stand"
    assert gym.make("course_lib/HumanoidStand-v0").unwrapped.config.task == "stand"
    walk = gym.make("course_lib/HumanoidWalk-v0").unwrapped
    assert walk.config.task == "walk" and walk.stand_weight == pytest.approx(0.8)
    with pytest.raises(ValueError, match="task"):
        HumanoidStandEnv(HumanoidConfig(task="walk"))


def test_observation_layout_at_the_standing_pose():
    env = HumanoidEnv(reset_joint_noise=0.0)
    obs, info = env.reset(seed=0)
    assert obs.shape == (61,) and obs.dtype == np.float32
    s = env.obs_slices
    assert np.allclose(obs[s["joint_pos"]], 0.0, atol=1e-6)
    lean = 0.05  # the keyframe's torso leans 0.05 rad forward (see the model's notes)
    assert np.allclose(obs[s["gravity"]], (math.sin(lean), 0.0, -math.cos(lean)), atol=1e-4)
    assert np.allclose(obs[s["prev_action"]], 0.0) and obs[s["command"]][0] == 0.0
    action = np.full(N, 0.5, dtype=np.float32)
    obs, *_ = env.step(action)
    assert np.allclose(obs[s["prev_action"]], action)


def test_action_maps_to_targets_around_the_standing_pose_within_ranges():
    env = HumanoidEnv()
    env.reset(seed=0)
    env.step(np.zeros(N))
    assert np.allclose(env.data.ctrl, env.standing_pose)
    for a in (np.ones(N), -np.ones(N)):
        targets = env.action_to_targets(a)
        assert np.all(targets >= env.joint_low) and np.all(targets <= env.joint_high)
        env.step(a)
        assert np.allclose(env.data.ctrl, targets)
    a = np.linspace(-0.5, 0.5, N)
    assert np.allclose(env.targets_to_action(env.action_to_targets(a)), a, atol=1e-6)


@pytest.mark.parametrize(
    "bad, match",
    [
        (np.full(N, np.nan), "NaN"),
        (np.zeros(N - 1), "shape"),
        (np.full(N, 1.5), r"\[-1, 1\]"),
        (np.zeros((2, N)), "shape"),
        ("left", "action"),
    ],
)
def test_bad_actions_raise_clear_errors(bad, match):
    env = HumanoidEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.step(bad)


@pytest.mark.parametrize(
    "bad",
    [
        dict(task="run"),
        dict(frame_skip=0),
        dict(action_scale=-1.0),
        dict(command_range=(1.0, 0.0)),
        dict(push_force=-5.0),
        dict(max_tilt=4.0),
        dict(stand_weight=2.0),
        dict(colour="red"),
    ],
)
def test_bad_config_raises(bad):
    with pytest.raises(ValueError):
        HumanoidEnv(**bad)


def test_bad_reset_options_raise():
    env = HumanoidEnv()
    with pytest.raises(ValueError, match="reset options"):
        env.reset(seed=0, options={"speed": 1.0})
    with pytest.raises(ValueError, match="command"):
        env.reset(seed=0, options={"command": float("nan")})


def rollout(env, seed, steps=60):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out = [obs]
    for _ in range(steps):
        obs, r, terminated, truncated, _ = env.step(rng.uniform(-0.3, 0.3, N))
        out.append(np.append(obs, r))
        if terminated or truncated:
            break
    return np.concatenate(out)


def test_same_seed_same_trajectory():
    env = HumanoidWalkEnv(push_interval_s=0.2, push_force=50.0)
    a, b = rollout(env, 3), rollout(env, 3)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, rollout(env, 4))


def test_observations_stay_finite_over_10000_random_steps():
    env = HumanoidEnv(push_interval_s=1.0, push_force=100.0)
    env.action_space.seed(0)
    env.reset(seed=0)
    episodes = 0
    for _ in range(10_000):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        assert np.all(np.isfinite(obs)) and math.isfinite(reward)
        if terminated or truncated:
            episodes += 1
            env.reset()
    assert episodes >= 10  # random actions topple it: the termination works


def test_falling_terminates_with_the_fallen_flag():
    env = HumanoidEnv(push_interval_s=0.1, push_force=600.0)
    env.reset(seed=0)
    for _ in range(500):
        _, reward, terminated, truncated, info = env.step(np.zeros(N))
        if terminated:
            break
    assert terminated and not truncated and info["fallen"]
    assert info["reward_terms"]["alive"] == 0.0
    assert info["torso_height"] < env.config.min_torso_height or info["tilt"] > env.config.max_tilt


def test_info_and_reward_follow_the_task():
    stand, walk = HumanoidStandEnv(), HumanoidWalkEnv()
    stand.reset(seed=1)
    walk.reset(seed=1)
    a = np.full(N, 0.1)
    _, r_stand, *_, info_s = stand.step(a)
    _, r_walk, *_, info_w = walk.step(a)
    for info in (info_s, info_w):
        assert set(info["reward_terms"]) == set(rw.TERMS)
        assert {"forward_velocity", "torso_height", "fallen", "foot_forces", "command"} <= set(info)
    cfg = stand.config.reward
    standing = rw.total_reward(info_s["reward_terms"], rw.term_weights(cfg, 1.0))
    assert r_stand == pytest.approx(standing)
    t = info_w["reward_terms"]
    assert r_walk == pytest.approx(rw.total_reward(t, rw.term_weights(cfg, 0.8)))
    lo, hi = walk.config.command_range
    assert lo <= info_w["command"] <= hi and info_s["command"] == 0.0
    # Standing still on two feet: each foot carries about half the weight.
    assert sum(info_s["foot_forces"]) == pytest.approx(stand.weight, rel=0.3)


def test_curriculum_weight_and_command_through_reset_options():
    env = HumanoidWalkEnv()
    obs, info = env.reset(seed=0, options={"command": 0.6, "stand_weight": 0.5})
    assert info["stand_weight"] == 0.5 and obs[env.obs_slices["command"]][0] == pytest.approx(0.6)
    env.set_stand_weight(0.3)
    assert sum(env.term_weights[n] for n in rw.STANDING_TERMS) == pytest.approx(0.3)
    with pytest.raises(ValueError):
        env.set_stand_weight(-0.1)
    env.set_curriculum_progress(0.0)
    assert env.stand_weight == pytest.approx(0.8)
    env.set_curriculum_progress(1.0)
    assert env.stand_weight == pytest.approx(env.config.reward.stand_weight_end)


def test_pushes_act_on_the_torso_at_the_set_interval():
    env = HumanoidEnv(push_interval_s=0.5, push_force=80.0, push_duration_s=0.1)
    env.reset(seed=0)
    torso = env._torso
    pushed = []
    for _ in range(60):
        env.step(np.zeros(N))
        pushed.append(np.linalg.norm(env.data.xfrc_applied[torso, :3]))
    pushed = np.array(pushed)
    # A push starts every 0.5 s (25 steps at 50 Hz) and lasts 0.1 s (5 steps).
    assert np.allclose(pushed[25:30], 80.0) and np.allclose(pushed[50:55], 80.0)
    assert np.allclose(pushed[:25], 0.0) and np.allclose(pushed[30:50], 0.0)
    quiet = HumanoidEnv()  # pushes are off by default
    quiet.reset(seed=0)
    for _ in range(60):
        quiet.step(np.zeros(N))
    assert np.allclose(quiet.data.xfrc_applied, 0.0)
    quiet.config.push_interval_s, quiet.config.push_force = 0.2, 40.0  # applies from the next episode
    quiet.reset(seed=0)
    for _ in range(11):
        quiet.step(np.zeros(N))
    assert np.linalg.norm(quiet.data.xfrc_applied[torso, :3]) == pytest.approx(40.0)


def test_rgb_array_render():
    env = gym.make("course_lib/HumanoidStand-v0", render_mode="rgb_array", render_width=160, render_height=120)
    env.reset(seed=0)
    try:
        img = env.render()
    except Exception as err:  # no OpenGL on this machine
        pytest.skip(f"MuJoCo cannot render here: {err}")
    assert img.shape == (120, 160, 3) and img.dtype == np.uint8
    assert img.std() > 10  # a picture, not a blank frame
    env.close()


# -- the PD-stand baseline ----------------------------------------------------------------
def test_pd_stand_holds_the_standing_pose_for_a_full_episode():
    env = gym.make("course_lib/HumanoidStand-v0")
    for seed in (0, 1):
        info, fell = run_pd_stand(env, seed)
        assert not fell and info["time"] == pytest.approx(10.0)
        assert info["torso_height"] > 0.7 and info["tilt"] < 0.15


def test_pd_stand_falls_under_strong_pushes():
    env = gym.make("course_lib/HumanoidStand-v0", push_interval_s=1.0, push_force=300.0)
    info, fell = run_pd_stand(env, seed=0)
    assert fell and info["time"] < 10.0


def test_pd_stand_controller_interface():
    env = gym.make("course_lib/HumanoidStand-v0")
    controller = PDStandController(env)
    obs, _ = env.reset(seed=0)
    action = controller.act(obs)
    assert action.shape == (N,) and env.action_space.contains(action)
    assert np.allclose(env.unwrapped.action_to_targets(action), env.unwrapped.standing_pose)
    assert controller.act(np.stack([obs, obs])).shape == (2, N)
    with pytest.raises(ValueError, match="observation"):
        controller.act(np.zeros(5))
    with pytest.raises(ValueError, match="humanoid"):
        PDStandController(gym.make("course_lib/GridWorld-v0"))
