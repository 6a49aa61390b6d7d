"""The experiment matrix: train, checkpoint with its record, resume, evaluate."""
import json

import pytest

from course_lib import experiments
from course_lib.agents import PPOConfig


@pytest.fixture
def tiny(tmp_path):
    exp = experiments.Experiment(robot="cartpole", algo="ppo", env_id="CartPole-v1",
                                 config=PPOConfig(seed=3, n_steps=256, num_minibatches=4, num_epochs=2),
                                 total_steps=1024, notes="test row")
    experiments.register(exp)
    yield exp, tmp_path / "cartpole_ppo.pt"
    experiments._REGISTRY.pop(exp.name, None)


def test_train_writes_checkpoint_and_record_then_evaluates(tiny):
    exp, path = tiny
    agent, record = experiments.train(exp, checkpoint=path, progress=False)
    assert path.exists() and agent.step >= 1024
    saved = json.loads(path.with_suffix(".json").read_text())
    assert saved["total_steps"] == 1024 and saved["seed"] == 3 and saved["machine"]["cpu_count"]
    result = experiments.evaluate_checkpoint(exp, path, episodes=3, progress=False)
    assert result.episodes == 3 and result.mean_return > 0


def test_resume_continues_the_step_count(tiny):
    exp, path = tiny
    experiments.train(exp, total_steps=512, checkpoint=path, progress=False)
    agent, _ = experiments.train(exp, total_steps=1024, checkpoint=path, resume=True, progress=False)
    assert agent.step == 1024


def test_unknown_experiment_is_named():
    with pytest.raises(ValueError, match="no experiment 'nowhere_ppo'"):
        experiments.get("nowhere", "ppo")
    with pytest.raises(ValueError, match="unknown algorithm"):
        experiments.register(experiments.Experiment("x", "a2c", "CartPole-v1", PPOConfig(), 10))


def test_missing_checkpoint_says_how_to_make_it(tiny, tmp_path):
    exp, _ = tiny
    with pytest.raises(FileNotFoundError, match="python -m course_lib train --robot cartpole --algo ppo"):
        experiments.evaluate_checkpoint(exp, tmp_path / "none.pt")


def test_exported_policy_is_small_and_loads(tiny):
    from course_lib.agents import load_policy

    exp, path = tiny
    experiments.train(exp, total_steps=256, checkpoint=path, progress=False)
    full = path.with_name(path.stem + ".run.pt")
    assert full.exists() and path.stat().st_size < full.stat().st_size
    policy = load_policy(path, exp.make_env())
    assert policy.act(exp.make_env().reset(seed=0)[0]) in (0, 1)


def test_record_holds_config_dataclasses_in_env_kwargs(tmp_path):
    # The walking row passes a RewardConfig to its env: the run's record must still be written.
    from course_lib.envs.humanoid_rewards import RewardConfig

    out = experiments.write_record(tmp_path / "walk.pt", {"env_kwargs": {"reward": RewardConfig(velocity_sigma=0.3)}})
    saved = json.loads(out.read_text())["env_kwargs"]["reward"]
    assert saved["type"] == "RewardConfig" and saved["velocity_sigma"] == 0.3


def test_walking_measure_reports_a_standing_robot_as_not_walking():
    import numpy as np

    from course_lib.experiments.humanoid import measure_walking, walk_row

    env = walk_row(total_steps=1000, assist={}).make_env()  # the walking test: no helping hand
    result = measure_walking(lambda obs: np.zeros(18, np.float32), env, episodes=1)
    env.close()
    ep = result["episodes"][0]
    assert ep["seconds"] == pytest.approx(10.0) and abs(ep["distance_m"]) < 0.1  # the PD stand stays put
    assert result["walked"] == 0.0 and result["command"] == 0.5


def test_resume_continues_a_step_counted_curriculum(tmp_path):
    import functools

    import gymnasium as gym

    from course_lib.envs.wrappers import ProgressCurriculum, find_curricula

    class Curriculum(gym.Wrapper):
        def set_curriculum_progress(self, progress):
            self.progress_seen = progress

    exp = experiments.Experiment(robot="cartpole", algo="ppo", task="curriculum", env_id="CartPole-v1",
                                 config=PPOConfig(seed=3, n_steps=256, num_minibatches=4, num_epochs=1),
                                 wrappers=(Curriculum, functools.partial(ProgressCurriculum, steps=1024)),
                                 total_steps=1024)
    path = tmp_path / "curriculum.pt"
    experiments.train(exp, total_steps=512, checkpoint=path, progress=False)
    agent, _ = experiments.train(exp, total_steps=768, checkpoint=path, resume=True, progress=False)
    (curriculum,) = find_curricula(agent.envs.envs[0])
    assert curriculum.played == 768  # 512 before the interruption + 256 after, not 256 from a restart
