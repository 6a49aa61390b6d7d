"""The robustness and action-space wrappers, on small gymnasium tasks."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from course_lib.envs.wrappers import (
    ActionDelay,
    ActionLowPass,
    ActionRatePenalty,
    DiscretizeAction,
    DomainRandomization,
    IncrementalAction,
    ObservationNoise,
    PreviousAction,
    RandomPushes,
)


def pendulum():
    return gym.make("Pendulum-v1").unwrapped


def test_discretize_grid_and_axes():
    env = DiscretizeAction(gym.make("MountainCarContinuous-v0").unwrapped, bins=5)
    assert env.action_space.n == 5
    assert np.allclose(env.menu[:, 0], [-1, -0.5, 0, 0.5, 1])
    box = gym.spaces.Box(-1, 1, (6,))

    class Six(gym.Env):
        observation_space = gym.spaces.Box(-1, 1, (2,))
        action_space = box

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            return np.zeros(2, np.float32), {}

        def step(self, a):
            self.last = a
            return np.zeros(2, np.float32), 0.0, False, False, {}

    grid = DiscretizeAction(Six(), bins=3)
    assert grid.action_space.n == 3**6
    axes = DiscretizeAction(Six(), bins=3, mode="axes")
    assert axes.action_space.n == 1 + 6 * 2
    axes.reset(seed=0)
    axes.step(0)
    assert np.allclose(axes.unwrapped.last, 0)  # action 0 is the centre
    with pytest.raises(ValueError, match="max_actions"):
        DiscretizeAction(Six(), bins=5, max_actions=1000)
    with pytest.raises(ValueError, match="integer"):
        grid.step(3**6)
    with pytest.raises(ValueError, match="Box"):
        DiscretizeAction(gym.make("CartPole-v1"))
    check_env(DiscretizeAction(Six(), bins=3, mode="axes"), skip_render_check=True)


def test_low_pass_filters_a_step():
    env = ActionLowPass(pendulum(), alpha=0.5)
    env.reset(seed=0)
    sent = [env.action(np.array([1.0 if t else 0.0]))[0] for t in range(4)]
    assert np.allclose(sent, [0.0, 0.5, 0.75, 0.875])
    with pytest.raises(ValueError, match="alpha"):
        ActionLowPass(pendulum(), alpha=1.0)


def test_rate_penalty_charges_changes_only():
    base, env = pendulum(), ActionRatePenalty(pendulum(), weight=0.5)
    base.reset(seed=0)
    env.reset(seed=0)
    _, r0, *_ = base.step(np.array([1.0]))
    _, r1, *_, info = env.step(np.array([1.0]))
    assert r1 == pytest.approx(r0) and info["action_rate"] == 0
    _, r_base, *_ = base.step(np.array([-1.0]))
    _, r_pen, *_, info = env.step(np.array([-1.0]))
    assert info["action_rate"] == pytest.approx(2.0)
    assert r_pen == pytest.approx(r_base - 0.5 * 4.0)


def test_delay_shifts_commands():
    env = ActionDelay(pendulum(), delay=2)
    _, info = env.reset(seed=0)
    assert info["action_delay"] == 2
    seen = []
    original = env.env.step
    env.env.step = lambda a: (seen.append(float(np.asarray(a).ravel()[0])), original(a))[1]
    for value in (1.0, 2.0, 0.5, -1.0):
        env.step(np.array([value], np.float32))
    assert seen == [0.0, 0.0, 1.0, 2.0]
    random_delay = ActionDelay(pendulum(), delay=(1, 3))
    delays = {random_delay.reset(seed=s)[1]["action_delay"] for s in range(30)}
    assert delays == {1, 2, 3}


def test_noise_is_seeded():
    def first_obs(seed):
        env = ObservationNoise(pendulum(), std=0.1)
        env.reset(seed=seed)
        return env.step(np.zeros(1, np.float32))[0]

    assert np.allclose(first_obs(1), first_obs(1)) and not np.allclose(first_obs(1), first_obs(2))


def test_domain_randomization_and_pushes_on_mujoco():
    env = DomainRandomization(gym.make("InvertedPendulum-v5").unwrapped, mass_range=0.2)
    nominal = env._nominal[0].copy()
    _, info = env.reset(seed=0)
    scale = info["randomization"]["mass_scale"]
    assert np.all((scale >= 0.8) & (scale <= 1.2)) and not np.allclose(scale, 1)
    assert np.allclose(env.unwrapped.model.body_mass, nominal * scale)
    _, info2 = env.reset(seed=0)
    assert np.allclose(info2["randomization"]["mass_scale"], scale)  # same seed, same physics
    with pytest.raises(ValueError, match="MuJoCo"):
        DomainRandomization(pendulum())

    pushed = RandomPushes(gym.make("InvertedPendulum-v5").unwrapped, body="pole", force=5.0, interval=2)
    pushed.reset(seed=0)
    for _ in range(20):
        *_, info = pushed.step(np.zeros(1))
    assert info["pushes"] >= 1
    with pytest.raises(ValueError, match="no body named"):
        RandomPushes(gym.make("InvertedPendulum-v5").unwrapped, body="torso")


# -- the sim-to-real additions: recipe, normalisation, curriculum, safety -----------------
from course_lib.envs.stewart_training import (  # noqa: E402
    CurriculumStage,
    TrajectoryCurriculum,
    stewart_near_limits,
    stewart_safety_layer,
)
from course_lib.envs.wrappers import (  # noqa: E402
    ObservationNormalization,
    RandomizationConfig,
    SafetyLayer,
    domain_randomized,
)


def stewart():
    return gym.make("course_lib/Stewart-v0").unwrapped


def test_domain_randomized_stacks_the_recipe():
    env = domain_randomized(stewart(), RandomizationConfig(push_force=20.0), push_body="platform")
    names, e = [], env
    while isinstance(e, gym.Wrapper):
        names.append(type(e).__name__)
        e = e.env
    assert names == ["ObservationNoise", "ActionDelay", "RandomPushes", "DomainRandomization"]
    _, info = env.reset(seed=3)
    assert 1 <= info["action_delay"] <= 3
    with pytest.raises(ValueError, match="delay_steps"):
        domain_randomized(stewart(), RandomizationConfig(delay_steps=(3, 1)))


def test_observation_normalization_learns_then_freezes():
    env = ObservationNormalization(pendulum())
    env.reset(seed=0)
    obs = [env.step(np.array([2.0], np.float32))[0] for _ in range(300)]
    assert abs(np.mean(obs[-100:], axis=0)).max() < 1.5  # roughly centred by its own statistics
    env.freeze()
    mean = env.rms.mean.copy()
    env.step(np.array([2.0], np.float32))
    assert np.array_equal(env.rms.mean, mean)
    with pytest.raises(ValueError, match="Box"):
        ObservationNormalization(gym.make("FrozenLake-v1"))


def test_curriculum_retimes_the_target():
    env = TrajectoryCurriculum(stewart(), promote_below=None)
    speeds = []
    for stage in range(3):
        env.set_stage(stage)
        _, info = env.reset(seed=0)
        targets = env.unwrapped.targets
        speeds.append(np.linalg.norm(np.diff(targets[:, :3], axis=0), axis=1).mean() / env.unwrapped.config.dt)
        assert info["curriculum_stage"] == ("hold", "slow", "full")[stage]
    assert speeds[0] == 0.0
    assert speeds[1] == pytest.approx(0.01, rel=1e-3)  # the source's slow phase, 0.01 m/s
    assert speeds[2] > speeds[1]
    env.set_curriculum_progress(1.0)
    assert env.stage == 2
    with pytest.raises(ValueError, match="stage"):
        env.set_stage(3)
    with pytest.raises(ValueError, match="target-tracking"):
        TrajectoryCurriculum(pendulum())


def test_curriculum_promotes_a_good_controller():
    from course_lib.controllers.ik_pd import IKPDController

    stages = (CurriculumStage("hold", 0.0), CurriculumStage("full", None))
    env = TrajectoryCurriculum(
        gym.make("course_lib/Stewart-v0", max_episode_steps=50), stages=stages, promote_below=0.05, window=2
    )
    controller = IKPDController(env)
    for episode in range(2):
        obs, _ = env.reset(seed=episode)
        controller.reset()
        done = False
        while not done:
            obs, _, terminated, truncated, _ = env.step(controller.act(obs))
            done = terminated or truncated
    assert env.stage == 1


def test_safety_layer_saves_a_random_policy():
    from course_lib.controllers.ik_pd import IKPDController

    def steps(env):
        rng = np.random.default_rng(0)
        env.reset(seed=0)
        for t in range(1, 301):
            _, _, terminated, truncated, info = env.step(rng.uniform(-1, 1, 6).astype(np.float32))
            if terminated or truncated:
                return t, info
        return 300, info

    unguarded, _ = steps(gym.make("course_lib/Stewart-v0", max_episode_steps=300))
    guarded_env = stewart_safety_layer(gym.make("course_lib/Stewart-v0", max_episode_steps=300), IKPDController)
    guarded, info = steps(guarded_env)
    assert unguarded < 300 and guarded == 300  # the random policy alone falls out of the workspace
    assert guarded_env.overrides > 0 and "safety_override" in info
    with pytest.raises(ValueError, match="both"):
        SafetyLayer(stewart(), monitor=stewart_near_limits())
    with pytest.raises(TypeError, match="IKPDController"):
        stewart_safety_layer(stewart(), None)  # the fallback is passed in: the envs never import controllers
    with pytest.raises(ValueError, match="finite"):
        guarded_env.step(np.full(6, np.nan))


def test_safety_layer_clips_force():
    env = SafetyLayer(stewart(), max_action=0.5)
    env.reset(seed=0)
    *_, info = env.step(np.ones(6, np.float32))
    assert info["safety_clipped"] and np.allclose(env.unwrapped.data.ctrl, 0.5)
    check_env(SafetyLayer(stewart(), max_action=0.5), skip_render_check=True)


def test_fixed_perturbation_changes_the_model():
    from course_lib.envs.wrappers import FixedPerturbation

    nominal = stewart()
    mass, damping = nominal.model.body_mass[nominal.model.body("platform").id], nominal.model.dof_damping.copy()
    env = FixedPerturbation(stewart(), mass_scale={"platform": 2.0}, damping_scale=0.5)
    assert env.unwrapped.model.body_mass[env.unwrapped.model.body("platform").id] == pytest.approx(2 * mass)
    assert np.allclose(env.unwrapped.model.dof_damping, 0.5 * damping)
    with pytest.raises(ValueError, match="no body named"):
        FixedPerturbation(stewart(), mass_scale={"torso": 2.0})


def test_previous_action_is_appended_clipped_and_reset():
    env = PreviousAction(pendulum())
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (4,) and obs[-1] == 0.0
    obs, *_ = env.step(np.array([1.5], np.float32))
    assert obs[-1] == pytest.approx(1.5)
    obs, *_ = env.step(np.array([9.0], np.float32))  # out of bounds: the robot got 2.0, so the memory says 2.0
    assert obs[-1] == pytest.approx(2.0)
    obs, _ = env.reset(seed=1)
    assert obs[-1] == 0.0
    with pytest.raises(ValueError, match="continuous"):
        PreviousAction(gym.make("CartPole-v1"))


def test_gait_clock_adds_the_phase_and_pays_for_lifting_the_swing_foot():
    from course_lib.envs.humanoid_gait import GaitClock

    env = GaitClock(gym.make("course_lib/HumanoidWalk-v0"), period_s=0.8, weight=0.5)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (63,) and obs[-2:] == pytest.approx([0.0, 1.0])  # phase 0 at reset
    w = env.unwrapped.weight
    # First half of the cycle: the left foot swings. Unloaded left, still right: full score.
    assert env.gait_reward((0.0, w), (0.5, 0.0), phase=0.1) == pytest.approx(1.0)
    # Both feet loaded (standing still) scores low on the swinging foot.
    standing = env.gait_reward((w / 2, w / 2), (0.0, 0.0), phase=0.1)
    assert standing == pytest.approx((np.exp(-0.5 / 0.2) + 1.0) / 2)
    # The second half swaps the feet: the same unloaded left foot is now wrong.
    assert env.gait_reward((0.0, w), (0.0, 0.0), phase=0.6) < standing
    obs, reward, *_, info = env.step(np.zeros(18, np.float32))
    assert 0.0 <= info["gait_reward"] <= 1.0 and obs.shape == (63,)
    for _ in range(9):
        obs, *_ = env.step(np.zeros(18, np.float32))
    assert obs[-2:] == pytest.approx([1.0, 0.0], abs=1e-6)  # 10 steps = 0.2 s: a quarter period
    check_env(GaitClock(gym.make("course_lib/HumanoidWalk-v0")), skip_render_check=True)


def test_assist_force_pushes_forward_then_withdraws():
    from course_lib.envs.humanoid_gait import AssistForce

    def distance(progress):
        env = AssistForce(gym.make("course_lib/HumanoidWalk-v0"), force=50.0, fade=0.5)
        env.set_curriculum_progress(progress)
        env.reset(seed=0, options={"command": 0.5})
        pushes = [env.step(np.zeros(18, np.float32))[-1]["assist_force"] for _ in range(25)]
        return env.unwrapped.data.qpos[0], max(pushes)

    x_helped, push = distance(0.0)
    x_alone, none = distance(0.5)  # the hand is gone at progress = fade
    assert push == pytest.approx(50.0) and none == 0.0
    assert x_helped > x_alone + 0.05
    with pytest.raises(ValueError, match="command"):
        AssistForce(gym.make("course_lib/Stewart-v0"), body="world")


def test_gait_reference_plays_a_stepping_gait_under_the_policy():
    from course_lib.envs.humanoid_gait import GaitClock

    env = GaitClock(gym.make("course_lib/HumanoidWalk-v0"), reference=dict(lift=0.3, sweep=0.15))
    base = env.unwrapped
    env.reset(seed=0)
    j = {n: i for i, n in enumerate(base.joint_names)}
    # A quarter into the cycle the left knee is lifted fully and the right leg stands straight.
    quarter = base.stepping_offsets(0.25, lift=0.3, sweep=0.15)
    assert quarter[j["left_knee"]] == pytest.approx(0.3) and quarter[j["right_knee"]] == 0.0
    # Half a cycle later the legs swap roles; the soles stay level (hip + knee + ankle = 0).
    three_quarters = base.stepping_offsets(0.75, lift=0.3, sweep=0.15)
    assert three_quarters[j["right_knee"]] == pytest.approx(0.3)
    for side in ("left", "right"):
        assert sum(quarter[j[f"{side}_{n}"]] for n in ("hip_pitch", "knee", "ankle_pitch")) == pytest.approx(0.0)
    for _ in range(10):
        env.step(np.zeros(18, np.float32))
    # The zero action now commands the gait, not the standing pose.
    assert np.abs(base.action_to_targets(np.zeros(18)) - base.standing_pose).max() > 0.05
    env.reset(seed=0)
    assert np.abs(base.reference_offset - base.stepping_offsets(0.0, lift=0.3, sweep=0.15)).max() < 1e-12
    plain = gym.make("course_lib/HumanoidWalk-v0").unwrapped
    plain.reset(seed=0)
    assert not plain.reference_offset.any()  # without a clock the robot stands as before
    with pytest.raises(ValueError, match="stepping_offsets"):
        GaitClock(gym.make("course_lib/Stewart-v0"), reference=dict(lift=0.3))


def test_every_exported_wrapper_can_be_recorded_in_a_checkpoint():
    # A policy file names its wrappers by class name (course_lib.envs.wrappers, or a robot's own module) with their
    # RecordConstructorArgs; a wrapper that is not recordable would make a policy that cannot rebuild its env.
    from gymnasium.utils import RecordConstructorArgs

    from course_lib.envs import ENV_IDS, wrappers
    from course_lib.envs.wrappers.stack import robot_modules

    places = [wrappers, *(m for env_id in ENV_IDS for m in robot_modules(env_id))]
    classes = {n: c for place in places for n, c in vars(place).items() if n[0] != "_"}
    classes = {n: c for n, c in classes.items() if isinstance(c, type) and issubclass(c, gym.Wrapper)}
    classes = {n: c for n, c in classes.items() if c.__module__.startswith("course_lib.")}
    assert {"PreviousAction", "DiscretizeAction", "ScaleReward", "PrecisionReward", "TrajectoryCurriculum"} <= set(
        classes
    )
    not_recordable = sorted(n for n, c in classes.items() if not issubclass(c, RecordConstructorArgs))
    assert not_recordable == ["ActionRecorder"]  # a measuring tool, never part of a training stack


def test_stack_round_trip_keeps_tuples_and_config_dataclasses():
    from course_lib.envs.stewart import StewartEnv
    from course_lib.envs.stewart_training import STEWART_STAGES
    from course_lib.envs.wrappers.stack import decode, encode

    value = {"stages": STEWART_STAGES, "delay": (1, 3), "noise": np.float32(0.5), "names": ["a"], "none": None}
    plain = encode(value)
    assert plain["delay"] == {"__tuple__": [1, 3]} and plain["noise"] == 0.5
    assert decode(plain, StewartEnv) == {**value, "noise": 0.5}  # CurriculumStage: found beside the Stewart env
    with pytest.raises(TypeError, match="function is not plain data"):
        encode(lambda r: r)


class _Six(gym.Env):
    """Six continuous commands; remembers the last one it received."""

    observation_space = gym.spaces.Box(-2, 2, (2,), np.float32)
    action_space = gym.spaces.Box(-1, 1, (6,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.ones(2, np.float32), {}

    def step(self, a):
        self.last = np.array(a, dtype=np.float64)
        return np.ones(2, np.float32), 0.0, False, False, {}


def test_incremental_action_axes_nudges_one_leg_and_clips():
    env = IncrementalAction(_Six(), steps=(0.5, 0.1), mode="axes", initial=0.2)
    assert env.action_space.n == 1 + 2 * 6 * 2
    obs, _ = env.reset(seed=0)
    assert obs.shape == (8,) and np.allclose(obs, [1, 1, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2])
    assert np.allclose(env.observation_space.low[2:], -1) and np.allclose(env.observation_space.high[:2], 2)
    env.step(0)  # hold
    assert np.allclose(env.unwrapped.last, 0.2)
    for _ in range(3):
        env.step(2)  # leg 0 by +0.5, clipped at 1
    assert np.allclose(env.unwrapped.last, [1.0, 0.2, 0.2, 0.2, 0.2, 0.2])
    env.step(1 + 12 + 2 * 5)  # the second step size (0.1), leg 5 down
    obs, *_ = env.step(0)
    assert np.allclose(env.unwrapped.last, [1.0, 0.2, 0.2, 0.2, 0.2, 0.1]) and np.allclose(obs[2:], env.unwrapped.last)
    env.reset(seed=1)
    assert np.allclose(env.command, 0.2)
    with pytest.raises(ValueError, match="integer in 0..24"):
        env.step(25)


def test_incremental_action_grid_and_its_record():
    from course_lib.envs.wrappers.stack import build_env, wrapper_stack

    grid = IncrementalAction(_Six(), steps=(0.02,))
    assert grid.action_space.n == 3**6
    assert np.allclose(grid.menu[0], 0) and np.allclose(grid.menu[-1], 0.02)  # hold first; every leg moves at once
    with pytest.raises(ValueError, match="max_actions"):
        IncrementalAction(_Six(), steps=(0.02, 0.2))
    with pytest.raises(ValueError, match="positive"):
        IncrementalAction(_Six(), steps=(0.0,))
    env = IncrementalAction(gym.make("course_lib/Stewart-v0"), steps=(0.05, 0.005), mode="axes", initial=0.2)
    stack = wrapper_stack(env)
    assert stack[-1]["name"] == "IncrementalAction" and stack[-1]["interface"] is True
    again = build_env("course_lib/Stewart-v0", {}, stack[-1:])  # rebuilt from its class name and recorded args
    assert again.action_space == env.action_space and again.observation_space == env.observation_space
    assert np.allclose(again.menu, env.menu)
