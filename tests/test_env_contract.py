"""The contract every course env keeps (course_lib.envs.base), checked over every registered id,
and the pieces the envs share: the config helper, wrap_angle, the curriculum protocol, the layers."""

import ast
import dataclasses
import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import course_lib  # registers the ids
from course_lib.envs import ENV_IDS
from course_lib.envs.base import CourseEnv, EpisodeGuard, make_config, wrap_angle

# An episode short enough for a test, through the env's own limit (GridWorld has only the TimeLimit).
OWN_SHORT_EPISODE = {
    "course_lib/GridWorld-v0": None,
    "course_lib/Underwater-v0": dict(max_episode_steps=3),
    "course_lib/UnderwaterContinuous-v0": dict(max_episode_steps=3),
    "course_lib/MobileNav-v0": dict(max_steps=3),
    "course_lib/Stewart-v0": dict(max_episode_steps=3),
    "course_lib/Humanoid-v0": dict(episode_seconds=0.06),
    "course_lib/HumanoidStand-v0": dict(episode_seconds=0.06),
    "course_lib/HumanoidWalk-v0": dict(episode_seconds=0.06),
}


def quiet_action(env_id, space):
    """An action that does not end an episode within a few steps."""
    if isinstance(space, gym.spaces.Discrete):
        return 0  # GridWorld: up from the start bumps the edge; Underwater: free fall
    return np.zeros(space.shape, np.float32)


def ending_action(env_id, space, rng):
    """An action that ends an episode (terminated) within a few hundred steps."""
    if isinstance(space, gym.spaces.Discrete):
        return int(rng.integers(space.n)) if "GridWorld" in env_id else 0  # a random walk / a free fall to the seabed
    if "Underwater" in env_id:
        return np.zeros(space.shape, np.float32)  # free fall
    if "MobileNav" in env_id:
        return np.ones(2, np.float32)  # straight ahead, into an obstacle or the goal
    return rng.choice([-1.0, 1.0], space.shape).astype(np.float32)  # full force: the platform / humanoid falls


def snapshot(base):
    """What a step changes: the state, the step counters, the physics."""
    parts = [getattr(base, name, None) for name in ("state", "steps", "t")]
    if hasattr(base, "data"):
        parts += [base.data.qpos.copy(), float(base.data.time)]
    if getattr(base, "body", None) is not None:
        parts.append(tuple(base.body.position))
    return parts


def assert_unchanged(before, after):
    assert len(before) == len(after)
    for a, b in zip(before, after, strict=True):
        assert np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b


def name_of(env_id):
    return env_id.split("/")[1]


def test_every_registered_env_is_a_course_env():
    for env_id in ENV_IDS:
        env = gym.make(env_id)
        assert isinstance(env.unwrapped, CourseEnv) and env.unwrapped.env_name == name_of(env_id)
        # gym.make's outermost layer is the guard, in OrderEnforcing's place, and the spec rebuilds it
        assert isinstance(env, EpisodeGuard) and isinstance(env, gym.wrappers.OrderEnforcing)
        assert str(gym.make(env.spec)) == str(env)
        env.close()


# -- (a) no step after the end ------------------------------------------------------------
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_step_after_termination_is_refused_before_anything_moves(env_id):
    env = gym.make(env_id, max_episode_steps=5000)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(2000):
        _, _, terminated, truncated, _ = env.step(ending_action(env_id, env.action_space, rng))
        if terminated or truncated:
            break
    assert terminated and not truncated
    before = snapshot(env.unwrapped)
    for layer in (env, env.unwrapped):  # the made env and the bare env both refuse
        with pytest.raises(
            RuntimeError,
            match=rf"{name_of(env_id)}: step\(\) called after the episode ended "
            r"\(terminated\); call reset\(\) first",
        ):
            layer.step(quiet_action(env_id, env.action_space))
    assert_unchanged(before, snapshot(env.unwrapped))
    env.reset(seed=1)  # a reset starts the next episode
    env.step(quiet_action(env_id, env.action_space))


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("limit", ["time_limit", "own"])
def test_step_after_truncation_is_refused(env_id, limit):
    if limit == "own" and OWN_SHORT_EPISODE[env_id] is None:
        pytest.skip("GridWorld's only limit is the TimeLimit of its registration")
    if limit == "time_limit":
        env = gym.make(env_id, max_episode_steps=3)  # gym.make gives max_episode_steps to gymnasium's TimeLimit
    else:  # the bare env, built directly: its own limit, no wrapper around it
        env = type(gym.make(env_id).unwrapped)(**OWN_SHORT_EPISODE[env_id])
    env.reset(seed=0)
    action = quiet_action(env_id, env.action_space)
    ends = [env.step(action)[2:4] for _ in range(3)]
    assert ends == [(False, False), (False, False), (False, True)]
    before = snapshot(env.unwrapped)
    with pytest.raises(RuntimeError, match=rf"{name_of(env_id)}: .*after the episode ended \(truncated\)"):
        env.step(action)
    assert_unchanged(before, snapshot(env.unwrapped))


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_step_before_reset_is_refused(env_id):
    env = gym.make(env_id)
    for layer in (env, env.unwrapped):
        with pytest.raises(RuntimeError, match=rf"{name_of(env_id)}: step\(\) called before reset\(\)"):
            layer.step(quiet_action(env_id, env.action_space))


@pytest.mark.parametrize("mode", [gym.vector.AutoresetMode.NEXT_STEP, gym.vector.AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_vector_envs_never_step_a_finished_copy(env_id, mode):
    # Episodes of 3 steps: over 8 steps every copy ends twice, and the vector env resets it each time.
    envs = gym.vector.SyncVectorEnv([lambda: gym.make(env_id, max_episode_steps=3)] * 2, autoreset_mode=mode)
    envs.reset(seed=0)
    action = np.array([quiet_action(env_id, envs.single_action_space)] * 2)
    ended = 0
    for _ in range(8):
        _, _, terminated, truncated, _ = envs.step(action)
        ended += int(np.sum(terminated | truncated))
    assert ended == 4
    envs.close()


# -- (b) reset options ------------------------------------------------------------------------
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_unknown_reset_options_are_refused_by_name(env_id):
    env = gym.make(env_id)
    accepted = env.unwrapped.reset_options
    with pytest.raises(ValueError, match=rf"{name_of(env_id)}: unknown reset options \['no_such_option'\]") as err:
        env.reset(seed=0, options={"no_such_option": 1})
    for name in accepted:  # the message lists what it accepts
        assert repr(name) in str(err.value)
    if not accepted:
        assert "accepts: none" in str(err.value)
    with pytest.raises(TypeError, match="dict"):
        env.reset(seed=0, options=["trajectory"])
    with pytest.raises(RuntimeError, match="before reset"):  # no episode runs after a refused reset
        env.step(quiet_action(env_id, env.action_space))
    env.reset(seed=0, options={})  # no options is fine, and the refused resets left nothing behind:
    env.step(quiet_action(env_id, env.action_space))  # (gymnasium's env checker used to fail here)
    with pytest.raises(ValueError, match="no_such_option"):  # refused in the middle of an episode:
        env.reset(options={"no_such_option": 1})
    for layer in (env, env.unwrapped):  # the episode is over there too, until a reset succeeds
        with pytest.raises(RuntimeError, match="before reset"):
            layer.step(quiet_action(env_id, env.action_space))


# -- (c) actions ----------------------------------------------------------------------------
def bad_actions(space):
    """(action, words its error must contain) for a space."""
    if isinstance(space, gym.spaces.Discrete):
        top = f"0..{space.n - 1}"
        return [
            ("1", top),
            (True, top),
            (float("nan"), "NaN"),
            (1.5, top),
            (space.n, "out of range"),
            (-1, "out of range"),
            (np.array([1, 2]), "shape"),
            (None, top),
        ]
    n = space.shape[0]
    return [
        ("1", f"shape {space.shape}"),
        (np.zeros(n + 1), f"shape {space.shape}"),
        (np.zeros((2, n)), "shape"),
        (np.full(n, np.nan), "NaN"),
        (np.full(n, np.inf), "finite"),
        (np.full(n, space.high[0] + 1.0), "must lie in"),
        (np.full(n, space.low[0] - 1.0), "must lie in"),
        (["a"] * n, "numbers"),
        (np.ones(n, bool), "numbers"),
    ]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_bad_actions_are_refused_the_same_way(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    good = quiet_action(env_id, env.action_space)
    env.step(good)
    for action, words in bad_actions(env.action_space):
        before = snapshot(env.unwrapped)
        with pytest.raises(ValueError, match=rf"^{name_of(env_id)} action") as err:
            env.step(action)
        assert words in str(err.value), (action, str(err.value))
        assert_unchanged(before, snapshot(env.unwrapped))  # refused before the physics ran
    if isinstance(env.action_space, gym.spaces.Box):  # what was received, and the bounds, are in the message
        with pytest.raises(ValueError, match=r"'1' \(str\)"):
            env.step("1")
        low, high = env.action_space.low[0], env.action_space.high[0]
        with pytest.raises(ValueError, match=rf"\[{low:g}, {high:g}\]"):
            env.step(np.full(env.action_space.shape, high + 1.0))
    env.step(good)  # a refused action does not end or spoil the episode


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_good_actions_in_every_form_are_accepted(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    space = env.action_space
    if isinstance(space, gym.spaces.Discrete):
        forms = [0, np.int64(0), np.array(0), np.array([0]), 0.0]
    else:
        inside = (space.low + space.high) / 2
        forms = [
            inside.astype(np.float32),
            inside.astype(np.float64),
            inside.tolist(),
            np.nextafter(space.high, np.inf).astype(np.float32),
        ]  # round-off past a bound is clipped back
    for action in forms:
        env.step(action)


def test_round_off_past_a_bound_is_clipped_back():
    env = course_lib.envs.base.action_check("X", gym.spaces.Box(-1.0, 1.0, (2,)))
    assert env(np.array([1.0 + 1e-7, -1.0 - 1e-7])).tolist() == [1.0, -1.0]
    with pytest.raises(ValueError, match=r"\[-1, 1\]"):
        env(np.array([1.0 + 1e-5, 0.0]))


# -- the config helper and wrap_angle ---------------------------------------------------------
@dataclasses.dataclass
class _Config:
    speed: float = 1.0
    steps: int = 10

    def validate(self):
        if self.speed <= 0:
            raise ValueError(f"speed must be positive, got {self.speed}")


def test_make_config_builds_validates_and_names_bad_keys():
    assert make_config(_Config, None, {"speed": 2.0}) == _Config(speed=2.0)
    given = _Config(steps=3)
    assert make_config(_Config, given, {}) is given
    with pytest.raises(
        ValueError,
        match=r"unknown _Config field\(s\) 'sped' \(did you mean 'speed'\?\); "
        r"the fields are speed, steps",
    ):
        make_config(_Config, None, {"sped": 2.0})
    with pytest.raises(ValueError, match="not both"):
        make_config(_Config, given, {"speed": 2.0})
    with pytest.raises(TypeError, match="config must be a _Config, got dict"):
        make_config(_Config, {"speed": 2.0})
    with pytest.raises(ValueError, match="speed must be positive"):
        make_config(_Config, None, {"speed": -1.0})


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_env_names_an_unknown_config_key(env_id):
    with pytest.raises(ValueError, match=r"unknown \w+Config field\(s\) 'no_such_key'"):
        gym.make(env_id, no_such_key=1)


def test_wrap_angle():
    assert wrap_angle(0.5) == 0.5 and isinstance(wrap_angle(0.5), float)
    assert wrap_angle(3 * math.pi) == pytest.approx(-math.pi)
    assert wrap_angle(math.pi) == pytest.approx(-math.pi)  # [-pi, pi): pi itself wraps to -pi
    assert wrap_angle(-math.pi) == pytest.approx(-math.pi)
    assert wrap_angle(-3.5 * math.pi) == pytest.approx(0.5 * math.pi)
    assert wrap_angle(7) == pytest.approx(7 - 2 * math.pi)
    angles = np.array([0.5, 3 * math.pi, -3.5 * math.pi, 100.0])
    wrapped = wrap_angle(angles)
    assert isinstance(wrapped, np.ndarray) and wrapped.shape == (4,)
    assert np.allclose(wrapped, [wrap_angle(float(a)) for a in angles])
    assert np.all((wrapped >= -math.pi) & (wrapped < math.pi))


def test_one_wrap_angle():
    from course_lib.controllers import apf
    from course_lib.envs import mobile_nav, stewart

    assert mobile_nav.wrap_angle is wrap_angle and stewart.wrap_angle is wrap_angle and apf.wrap_angle is wrap_angle


# -- the curriculum protocol ------------------------------------------------------------------
def test_curricula_are_found_by_type_through_the_wrapper_chain():
    from course_lib.envs.humanoid_gait import AssistForce
    from course_lib.envs.stewart_training import TrajectoryCurriculum
    from course_lib.envs.wrappers import (
        Curriculum,
        ProgressCurriculum,
        ProgressFollower,
        find_curricula,
        find_progress_follower,
    )

    walk = gym.make("course_lib/HumanoidWalk-v0")
    assert isinstance(walk.unwrapped, ProgressFollower) and find_curricula(walk) == []
    assert find_progress_follower(walk) is walk.unwrapped
    assist = AssistForce(walk)
    outer = ProgressCurriculum(assist, steps=10)
    assert isinstance(outer, Curriculum) and not isinstance(assist, Curriculum)
    assert find_curricula(gym.wrappers.RecordEpisodeStatistics(outer)) == [outer]
    assert find_progress_follower(outer) is assist  # the outermost follower; it passes the progress on
    outer.resume_at(10)
    outer.reset(seed=0)
    assert outer.progress == 1.0 and assist.scale == 0.0
    assert walk.unwrapped.stand_weight == pytest.approx(walk.unwrapped.config.reward.stand_weight_end)
    stages = TrajectoryCurriculum(gym.make("course_lib/Stewart-v0"))
    assert isinstance(stages, ProgressFollower) and not isinstance(stages, Curriculum)
    with pytest.raises(ValueError, match="ProgressFollower"):
        ProgressCurriculum(gym.make("course_lib/Stewart-v0"), steps=10)


# -- the layers and the wrappers' names -------------------------------------------------------
def test_the_envs_import_nothing_above_them():
    envs = Path(course_lib.__file__).parent / "envs"
    above = ("course_lib.agents", "course_lib.controllers", "course_lib.experiments")
    found = []
    for path in sorted(envs.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module or ""]
                if isinstance(node, ast.ImportFrom)
                else []
            )
            found += [f"{path.name}: {n}" for n in names if n.startswith(above)]
    assert found == []


def test_every_wrapper_a_shipped_checkpoint_names_is_found_by_its_name():
    # Records name their wrappers by class name; the wrappers for any robot are found in course_lib.envs.wrappers,
    # a robot's own in the modules beside its env (course_lib/envs/<robot>_*.py), without a hand-kept table.
    from course_lib.envs.wrappers.stack import wrapper_class

    checkpoints = Path(course_lib.__file__).parent / "checkpoints"
    named = set()
    for record in checkpoints.glob("*.json"):
        meta = json.loads(record.read_text())
        named |= {(w["name"], meta["env_id"]) for w in meta.get("wrappers") or [] if w.get("kwargs") is not None}
    assert {n for n, _ in named} >= {"PrecisionReward", "TrajectoryCurriculum", "ScaleReward"}, named
    for name, env_id in sorted(named):
        assert wrapper_class(name, env_id) is not None, f"{name} of {env_id}"
    assert wrapper_class("GaitClock", "course_lib/HumanoidWalk-v0").__module__ == "course_lib.envs.humanoid_gait"
    assert wrapper_class("GaitClock", "course_lib/Stewart-v0") is None  # another robot's wrapper is not its
    assert wrapper_class("NoSuchWrapper", "course_lib/Stewart-v0") is None
