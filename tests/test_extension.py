"""The two extensions of docs/architecture.md, done exactly as the doc says, in a scratch copy of the package.

A new algorithm is its file plus one line in ``ALGORITHMS``; a new robot is its env module (with its reward
shaping in ``<robot>_rewards.py``), its experiment module and one line in ``_ENVS``. Each is written into a
temporary copy of ``course_lib`` (the course's own files are never touched), then used from a fresh Python
as a student would: ``list`` shows it, ``train`` trains it for a few thousand steps, ``sweep`` runs it over
two seeds, and the policy it saved rebuilds its own env (the reward wrapper included) from the checkpoint.
If a step needs a file the doc does not name, this test fails.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import course_lib

PACKAGE = Path(course_lib.__file__).resolve().parent

# 1. a new algorithm: its file ...
ALGORITHM_FILE = '''
"""A2C with a longer rollout: the smallest algorithm that is not one of the course's (the extension test's)."""

import dataclasses

from course_lib.agents.a2c import A2C, A2CConfig


@dataclasses.dataclass
class LongA2CConfig(A2CConfig):
    n_steps: int = 32


class LongA2C(A2C):
    Config = LongA2CConfig
    algo = "LongA2C"
'''
# ... and one line in the registry
REGISTRY_LINE = (
    '    "long_a2c": Algorithm("course_lib.agents.long_a2c:LongA2C", '
    '"course_lib.agents.long_a2c:LongA2CConfig", "A2C-32", "A2C with 32-step rollouts"),\n'
)

# 2. a new robot: its env module ...
ENV_FILE = '''
"""A point on a line that must reach the origin: the extension test's robot."""

import numpy as np
from gymnasium import spaces

from course_lib.envs.base import CourseEnv


class PointReachEnv(CourseEnv):
    env_name = "PointReach-v0"

    def __init__(self, horizon: int = 50):
        self.horizon = horizon
        self.observation_space = spaces.Box(-2.0, 2.0, shape=(1,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)

    def _reset(self, options):
        self.x, self.t = float(self.np_random.uniform(-1.0, 1.0)), 0
        return np.array([self.x], dtype=np.float32), {}

    def _step(self, action):
        self.x = float(np.clip(self.x + 0.1 * float(action[0]), -2.0, 2.0))
        self.t += 1
        reached = abs(self.x) < 0.05
        reward = -abs(self.x) + (10.0 if reached else 0.0)
        return np.array([self.x], dtype=np.float32), reward, reached, self.t >= self.horizon, {}
'''
# ... its reward shaping for training, beside it ...
REWARDS_FILE = '''
"""The point's training reward: a bonus per step near the origin (the extension test's reward wrapper)."""

import gymnasium as gym


class NearBonus(gym.RewardWrapper, gym.utils.RecordConstructorArgs):
    def __init__(self, env, bonus: float = 0.1):
        gym.utils.RecordConstructorArgs.__init__(self, bonus=bonus)
        super().__init__(env)
        self.bonus = bonus

    def reward(self, reward):
        return reward + (self.bonus if abs(self.unwrapped.x) < 0.2 else 0.0)
'''
# ... its experiment rows ...
EXPERIMENTS_FILE = '''
"""The point's rows."""

import functools

from course_lib.agents import PPOConfig
from course_lib.envs.pointreach_rewards import NearBonus
from course_lib.experiments import Experiment, register

register(
    Experiment(
        robot="pointreach",
        algo="ppo",
        env_id="course_lib/PointReach-v0",
        config=PPOConfig(seed=0, n_steps=256, num_envs=2, torch_threads=1),
        total_steps=4000,
        wrappers=(functools.partial(NearBonus, bonus=0.2),),
        notes="the extension test's row",
    )
)
'''
# ... and one line in _ENVS
ENVS_LINE = '    "course_lib/PointReach-v0": ("course_lib.envs.pointreach:PointReachEnv", None, "pointreach"),\n'


def insert_after(path: Path, anchor: str, line: str) -> None:
    text = path.read_text()
    assert anchor in text, (
        f"{path.name}: the doc's anchor {anchor!r} is gone; update docs/architecture.md and this test"
    )
    path.write_text(text.replace(anchor, anchor + line, 1))


@pytest.fixture(scope="module")
def scratch(tmp_path_factory) -> Path:
    """A copy of course_lib with the new algorithm and the new robot, as the doc says (and nothing else)."""
    root = tmp_path_factory.mktemp("extended")
    pkg = root / "course_lib"
    shutil.copytree(PACKAGE, pkg, ignore=shutil.ignore_patterns("__pycache__", "checkpoints"))
    (pkg / "checkpoints").mkdir()
    (pkg / "agents" / "long_a2c.py").write_text(ALGORITHM_FILE)
    insert_after(pkg / "agents" / "registry.py", "ALGORITHMS: dict[str, Algorithm] = {\n", REGISTRY_LINE)
    (pkg / "envs" / "pointreach.py").write_text(ENV_FILE)
    (pkg / "envs" / "pointreach_rewards.py").write_text(REWARDS_FILE)
    (pkg / "experiments" / "pointreach.py").write_text(EXPERIMENTS_FILE)
    insert_after(pkg / "envs" / "__init__.py", "_ENVS = {\n", ENVS_LINE)
    return root


def run(scratch: Path, *args: str, code: str | None = None) -> str:
    """``python -m course_lib ARGS`` (or ``python -c CODE``) on the scratch copy, in the scratch folder."""
    env = {**os.environ, "PYTHONPATH": str(scratch), "COURSE_RUNS_DIR": str(scratch / "runs"), "OMP_NUM_THREADS": "1"}
    command = [sys.executable, "-c", code] if code else [sys.executable, "-m", "course_lib", *args]
    done = subprocess.run(command, cwd=scratch, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, f"{' '.join(command[:4])} failed:\n{done.stdout[-2000:]}\n{done.stderr[-4000:]}"
    return done.stdout


def test_the_scratch_copy_is_the_one_imported(scratch):
    where = run(scratch, code="import course_lib; print(course_lib.__file__)")
    assert Path(where.strip()).is_relative_to(scratch)


def test_list_shows_the_new_algorithm_and_robot(scratch):
    out = run(scratch, "list")
    assert re.search(r"^  long_a2c +A2C with 32-step rollouts$", out, re.M), out
    assert re.search(r"^  pointreach +course_lib/PointReach-v0$", out, re.M), out
    assert re.search(r"^  pointreach +ppo +course_lib/PointReach-v0 +4,000 steps", out, re.M), out


def test_the_new_robot_trains_and_its_policy_rebuilds_its_env(scratch):
    run(scratch, "train", "--robot", "pointreach", "--algo", "ppo", "--steps", "3000", "--out", "runs/point_ppo")
    record = json.loads((scratch / "runs" / "point_ppo" / "policy.json").read_text())
    assert record["experiment"] == "pointreach_ppo" and record["total_steps"] >= 3000, record
    # the policy rebuilds its env from the checkpoint alone, the robot's reward wrapper included
    code = textwrap.dedent(
        """
        from course_lib import load_policy
        policy = load_policy("runs/point_ppo/policy.pt")
        env = policy.make_env()
        chain, e = [], env
        while hasattr(e, "env"):
            chain.append(type(e).__name__)
            e = e.env
        print(type(e).__name__, *chain)
        obs, _ = env.reset(seed=3)
        print(env.step(policy.act(obs))[1])
        """
    )
    out = run(scratch, code=code).splitlines()[0]
    assert out.startswith("PointReachEnv") and "NearBonus" in out


def test_the_new_algorithm_trains_on_a_new_and_an_old_robot(scratch):
    for robot in ("pointreach", "underwater"):
        run(scratch, "train", "--robot", robot, "--algo", "long_a2c", "--steps", "2000", "--out", f"runs/{robot}_la2c")
        assert (scratch / "runs" / f"{robot}_la2c" / "policy.pt").exists()


def test_sweep_takes_the_new_algorithm_on_the_new_robot(scratch):
    out = run(
        scratch, "sweep", "--robot", "pointreach", "--algo", "long_a2c", "--seeds", "0-1", "--steps", "1500", "--no-ray"
    )
    for seed in (0, 1):
        trials = list((scratch / "runs").rglob(f"seed{seed}/policy.pt"))
        assert trials, f"no trained policy for seed {seed} under {scratch / 'runs'}:\n{out[-1500:]}"
