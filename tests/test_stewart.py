"""Stewart platform ([sources: parallel robots], sections 3 and 5): model, MDP, trajectories, IK+PD baseline."""

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import course_lib  # noqa: F401  (registers the ids)
from course_lib.controllers.ik_pd import IKPDController
from course_lib.envs.stewart import StewartConfig, StewartEnv, leg_vectors, quat_to_rpy, rotation_matrix, rpy_to_quat
from course_lib.envs.trajectories import TRAJECTORIES, TrajectoryConfig, make_trajectory


@pytest.fixture
def env():
    e = StewartEnv()
    yield e
    e.close()


def run_episode(env, policy, seed=0, trajectory=None):
    options = {"trajectory": trajectory} if trajectory else None
    obs, info = env.reset(seed=seed, options=options)
    if hasattr(policy, "reset"):
        policy.reset()
    total, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy.act(obs))
        total += reward
        steps += 1
        if terminated or truncated:
            return total, steps, terminated, info


# -- the env contract ------------------------------------------------------------------------
def test_gymnasium_and_sb3_env_checkers(env):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    check_env(env, skip_render_check=True)
    sb3_check_env(StewartEnv(), warn=True)


def test_registered_id_and_overrides():
    env = gym.make("course_lib/Stewart-v0", trajectory="figure_eight")
    obs, info = env.reset(seed=1)
    assert obs.shape == (24,) and obs.dtype == np.float32
    assert info["trajectory"] == "figure_eight"
    assert env.unwrapped.config.dt == pytest.approx(0.01)  # 100 Hz (source, section 5.1)
    env.close()


def test_spaces_and_action_scaling(env):
    assert env.action_space.shape == (6,) and env.action_space.low.min() == -1 and env.action_space.high.max() == 1
    assert env.observation_space.shape == (24,)
    env.reset(seed=0)
    a = np.array([0.5, -0.25, 1.0, -1.0, 0.0, 0.1])
    env.step(a)
    # leg force = a * F_max (source Fig. 2, "Δρ × Fmax")
    dofs = [env.model.jnt_dofadr[env.model.joint(f"slide{i}").id] for i in range(6)]
    np.testing.assert_allclose(env.data.qfrc_actuator[dofs], a * env.config.f_max, rtol=1e-6)


@pytest.mark.parametrize(
    "bad, word",
    [
        (np.array([np.nan, 0, 0, 0, 0, 0]), "NaN"),
        (np.zeros(5), "shape"),
        (np.zeros((2, 6)), "shape"),
        (np.array([1.5, 0, 0, 0, 0, 0]), "[-1, 1]"),
    ],
)
def test_bad_actions_raise(env, bad, word):
    env.reset(seed=0)
    with pytest.raises(ValueError, match=word.replace("[", r"\[").replace("]", r"\]")):
        env.step(bad)


@pytest.mark.parametrize(
    "field, value",
    [
        ("base_radius", -0.1),
        ("f_max", float("nan")),
        ("frame_skip", 0),
        ("trajectory", "spiral"),
        ("leg_stroke", 0.0),
        ("alpha", -1.0),
    ],
)
def test_invalid_config_raises(field, value):
    with pytest.raises(ValueError, match=field if field != "trajectory" else "spiral"):
        StewartEnv(**{field: value})


def test_bad_reset_options_raise(env):
    with pytest.raises(ValueError, match="spiral"):
        env.reset(seed=0, options={"trajectory": "spiral"})
    with pytest.raises(ValueError, match="speed"):
        env.reset(seed=0, options={"speed": 2})


def test_same_seed_same_episode():
    def roll(seed):
        env = StewartEnv()
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        out = [obs]
        for _ in range(50):
            obs, r, term, trunc, _ = env.step(env.action_space.sample() * 0.2)
            out.append(np.append(obs, r))
            if term or trunc:
                break
        return out

    a, b, c = roll(3), roll(3), roll(4)
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0], c[0])


def test_observations_finite_through_10000_random_steps(env):
    env.reset(seed=0)
    env.action_space.seed(0)
    resets = 0
    for _ in range(10_000):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        assert np.all(np.isfinite(obs)) and np.isfinite(reward)
        if terminated or truncated:
            env.reset()
            resets += 1
    assert resets > 0  # random forces drive a leg to its stroke end: early termination works


# -- the mechanism -------------------------------------------------------------------------------
def test_loop_closure_and_inverse_kinematics(env):
    """The six connect constraints keep each leg tip on its platform point, so the slide
    joints' lengths agree with closed-form inverse kinematics of the platform pose."""
    obs, _ = env.reset(seed=2)
    ctrl = IKPDController(env)
    for _ in range(200):
        obs, *_ = env.step(ctrl.act(obs))
    m, d = env.model, env.data
    for i in range(6):
        gap = d.site_xpos[m.site(f"tip{i}").id] - d.site_xpos[m.site(f"attach{i}").id]
        assert np.linalg.norm(gap) < 2e-4, f"leg {i} separated from the platform by {np.linalg.norm(gap)} m"
    pos, rpy = env.platform_pose()
    _, lengths, _, _ = leg_vectors(env.home + pos, rpy, env.base_points, env.platform_points)
    np.testing.assert_allclose(lengths, env.leg_lengths(), atol=3e-4)


def test_rotation_helpers_agree():
    rpy = (0.1, -0.2, 0.3)
    q = rpy_to_quat(rpy)
    np.testing.assert_allclose(quat_to_rpy(q), rpy, atol=1e-12)
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, q)
    np.testing.assert_allclose(R.reshape(3, 3), rotation_matrix(rpy), atol=1e-12)


def test_gravity_pulls_an_unpowered_platform_down_and_ends_the_episode(env):
    obs, _ = env.reset(seed=0)
    z0 = env.data.qpos[2]
    for _ in range(300):
        obs, reward, terminated, truncated, info = env.step(np.zeros(6))
        if terminated:
            break
    assert terminated, "without leg forces the platform must sink to a stroke end"
    assert env.data.qpos[2] < z0 - 0.05
    assert reward < env.config.termination_reward / 2  # the large negative terminal reward
    assert "rms_position_error" in info


def test_reward_matches_section_3_3(env):
    cfg = env.config
    obs, _ = env.reset(seed=0)
    a = np.full(6, 0.2)
    obs, reward, *_, info = env.step(a)
    e2 = info["position_error"] ** 2 + info["orientation_error"] ** 2
    expected = (
        -cfg.alpha * info["position_error"] ** 2
        - cfg.beta * info["orientation_error"] ** 2
        - cfg.lam * a @ a
        + (cfg.bonus if e2 < cfg.bonus_tol**2 else 0.0)
    )
    assert reward == pytest.approx(expected)
    assert (cfg.alpha, cfg.lam, cfg.bonus, cfg.bonus_tol) == (10.0, 0.1, 5.0, 0.01)  # source defaults


def test_observation_layout_and_scaling(env):
    obs, info = env.reset(seed=5)
    x = env.unscale_obs(obs)
    pos, rpy = env.platform_pose()
    np.testing.assert_allclose(x["position"], pos, atol=1e-6)
    np.testing.assert_allclose(x["rpy"], rpy, atol=1e-6)
    np.testing.assert_allclose(x["error_position"], x["target_position"] - x["position"], atol=1e-6)
    assert np.linalg.norm(x["error_position"]) == pytest.approx(info["position_error"], abs=1e-6)
    assert np.max(np.abs(obs)) < 5  # normalised: of order one near home
    raw = StewartEnv(normalize_obs=False)
    obs_raw, _ = raw.reset(seed=5)
    np.testing.assert_allclose(obs_raw, obs * env.obs_scale, rtol=1e-5, atol=1e-7)


# -- trajectories -------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", TRAJECTORIES)
def test_trajectories_start_at_home_and_vary_with_the_seed(name):
    t = np.arange(1001) * 0.01
    a = make_trajectory(name, t, np.random.default_rng(0))
    b = make_trajectory(name, t, np.random.default_rng(1))
    assert a.shape == (1001, 6)
    np.testing.assert_allclose(a[0], 0.0, atol=1e-12)
    assert not np.allclose(a, b)
    assert np.linalg.norm(a[:, :3], axis=1).max() < 0.8 * StewartConfig().workspace_radius  # well inside
    assert np.abs(np.diff(a, axis=0)).max() < 0.005  # smooth: under 5 mm or 5 mrad per step


def test_circle_is_horizontal_one_lap_and_default():
    t = np.arange(1001) * 0.01
    c = make_trajectory("circle", t, np.random.default_rng(0), TrajectoryConfig())
    assert np.allclose(c[:, 2:], 0.0)  # constant height and orientation
    centre = c[:, :2].mean(axis=0)
    r = np.linalg.norm(c[:, :2] - centre, axis=1)
    assert r.std() < 1e-3 * r.mean() and 0.02 <= r.mean() <= 0.04
    np.testing.assert_allclose(c[-1], c[0], atol=1e-9)  # one full circle in 10 s
    assert StewartConfig().trajectory == "circle"


def test_unknown_trajectory_raises():
    with pytest.raises(ValueError, match="spiral"):
        make_trajectory("spiral", np.zeros(3), np.random.default_rng(0))


# -- the baseline ------------------------------------------------------------------------------------
@pytest.mark.parametrize("trajectory", ["circle", "figure_eight"])
def test_ik_pd_tracks_within_millimetres(env, trajectory):
    ret, steps, terminated, info = run_episode(env, IKPDController(env), seed=0, trajectory=trajectory)
    assert not terminated and steps == env.config.max_episode_steps
    assert info["rms_position_error"] < 0.003, info
    assert info["rms_orientation_error"] < 0.01, info
    assert ret > 0.9 * env.config.bonus * steps  # inside the 1 cm tolerance nearly all the time
    assert info["success"]


def test_ik_pd_rejects_a_wrong_observation(env):
    with pytest.raises(ValueError, match="24"):
        IKPDController(env).act(np.zeros(23))


def test_course_evaluate_protocol_runs_the_baseline():
    result = course_lib.evaluate(IKPDController(StewartEnv()), "course_lib/Stewart-v0", episodes=2, progress=False)
    assert result.success_rate == 1.0 and result.mean_steps == 1000
    assert result.extra["rms_position_error"] < 0.003


def test_ik_pd_needs_its_gravity_model(env):
    """Classical control relies on the model (source, section 1): an unmodelled extra
    payload makes the same controller sag."""
    good = run_episode(env, IKPDController(env), seed=0)[3]["rms_position_error"]
    heavy = StewartEnv(payload_mass=15.0)
    ctrl = IKPDController(heavy)
    ctrl.mass = IKPDController(env).mass  # the controller still believes the payload is 2 kg
    bad = run_episode(heavy, ctrl, seed=0)[3]["rms_position_error"]
    assert bad > 2 * good


def test_rgb_array_render():
    env = StewartEnv(render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    try:
        img = env.render()
    except Exception as exc:  # noqa: BLE001
        pytest.skip(f"no offscreen OpenGL here (MUJOCO_GL=egl needs libEGL): {exc}")
    assert img.shape == (120, 160, 3) and img.dtype == np.uint8
    assert img.std() > 10  # a picture, not a blank frame
    env.close()


def test_counterbalance_springs_hold_the_platform_at_home():
    """With the option on, each leg's spring carries its share of the weight at home, so a
    zero action hovers there instead of sinking; IK+PD accounts for the springs."""
    env = StewartEnv(counterbalance=True)
    assert 'springref="' in env.mjcf and 'springref="' not in StewartEnv().mjcf
    env.reset(seed=0)
    for _ in range(env.config.max_episode_steps):
        _, _, terminated, truncated, info = env.step(np.zeros(6))
        assert not terminated
    pos, rpy = env.platform_pose()
    assert np.linalg.norm(pos) < 0.002 and np.abs(rpy).max() < 0.01
    ret, steps, terminated, info = run_episode(env, IKPDController(env), seed=0)
    assert not terminated and info["rms_position_error"] < 0.003
