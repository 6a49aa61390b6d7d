"""The experiment matrix: train, checkpoint with its record, resume, evaluate."""

import dataclasses
import json
from pathlib import Path

import pytest

from course_lib import experiments
from course_lib.agents import PPOConfig


@pytest.fixture
def tiny(tmp_path):
    exp = experiments.Experiment(
        robot="cartpole",
        algo="ppo",
        env_id="CartPole-v1",
        config=PPOConfig(seed=3, n_steps=256, num_minibatches=4, num_epochs=2),
        total_steps=1024,
        notes="test row",
    )
    experiments.register(exp)
    yield exp, tmp_path / "cartpole_ppo"
    experiments._REGISTRY.pop(exp.name, None)


def test_train_writes_its_run_folder_then_evaluates(tiny):
    exp, run_dir = tiny
    agent, record = experiments.train(exp, run_dir=run_dir, progress=False)
    assert {p.name for p in run_dir.iterdir()} == {"run.pt", "policy.pt", "policy.json", "best.pt", "best.json"}
    saved = json.loads((run_dir / "policy.json").read_text())
    assert saved == json.loads(json.dumps(record))
    assert saved["total_steps"] == agent.step == 1024 and saved["requested_steps"] == 1024
    assert saved["seed"] == 3 and saved["machine"]["cpu_count"]
    result = experiments.evaluate_checkpoint(exp, run_dir / "policy.pt", episodes=3, progress=False)
    assert result.episodes == 3 and result.mean_return > 0


def test_record_counts_the_steps_trained_not_the_steps_asked(tiny):
    exp, run_dir = tiny
    agent, record = experiments.train(exp, total_steps=100, run_dir=run_dir, progress=False)
    assert agent.step == 256  # PPO finishes its rollout of n_steps=256
    assert record["total_steps"] == 256 and record["requested_steps"] == 100


def test_default_run_dir_is_runs_under_the_cwd_or_the_env_variable(tiny, tmp_path, monkeypatch):
    exp, _ = tiny
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("COURSE_RUNS_DIR", raising=False)
    assert exp.run_dir == experiments.RUNS_DIR / "cartpole_ppo"
    experiments.train(exp, total_steps=256, progress=False)
    assert (tmp_path / "runs" / "cartpole_ppo" / "policy.pt").exists()
    monkeypatch.setenv("COURSE_RUNS_DIR", str(tmp_path / "elsewhere"))
    assert exp.run_checkpoint == tmp_path / "elsewhere" / "cartpole_ppo" / "run.pt"


def test_training_refuses_to_write_into_the_course_checkpoints(tiny):
    exp, _ = tiny
    with pytest.raises(ValueError, match="inside the course's checkpoints.*experiments.promote"):
        experiments.train(exp, total_steps=256, run_dir=experiments.CHECKPOINT_DIR / "mine", progress=False)
    assert not (experiments.CHECKPOINT_DIR / "mine").exists()


def test_promote_copies_the_run_and_replaces_the_old_record(tiny, tmp_path, monkeypatch, capsys):
    exp, run_dir = tiny
    monkeypatch.setattr(experiments, "CHECKPOINT_DIR", tmp_path / "shipped")
    with pytest.raises(FileNotFoundError, match="no policy.pt in .*train the run first"):
        experiments.promote(exp, run_dir)
    experiments.train(exp, total_steps=256, run_dir=run_dir, progress=False)
    exp.checkpoint.parent.mkdir()
    exp.checkpoint.with_suffix(".json").write_text(json.dumps({"total_steps": 600000, "seed": 0, "old_only": 1}))
    target = experiments.promote(exp, run_dir)
    assert target == exp.checkpoint and target.read_bytes() == (run_dir / "policy.pt").read_bytes()
    record = json.loads(target.with_suffix(".json").read_text())
    assert "old_only" not in record and record["total_steps"] == 256 and record["promoted_from"] == str(run_dir)
    assert "replacing cartpole_ppo.pt (600000 steps, seed 0" in capsys.readouterr().out
    assert target.stat().st_mode & 0o777 == 0o644


def test_promote_refuses_a_run_of_another_experiment(tiny, tmp_path, monkeypatch):
    exp, run_dir = tiny
    monkeypatch.setattr(experiments, "CHECKPOINT_DIR", tmp_path / "shipped")
    experiments.train(exp, total_steps=256, run_dir=run_dir, progress=False)
    other = experiments.Experiment(
        robot="cartpole", algo="ppo", task="other", env_id="CartPole-v1", config=exp.config, total_steps=256
    )
    with pytest.raises(ValueError, match="holds a run of 'cartpole_ppo'.*not of 'cartpole_ppo_other'"):
        experiments.promote(other, run_dir)
    assert not other.checkpoint.exists()


def test_resume_continues_the_step_count(tiny):
    exp, run_dir = tiny
    experiments.train(exp, total_steps=512, run_dir=run_dir, progress=False)
    agent, record = experiments.train(exp, total_steps=1024, run_dir=run_dir, resume=True, progress=False)
    assert agent.step == 1024 and record["total_steps"] == 1024


def test_a_resumed_run_records_the_wall_clock_of_the_whole_run(tiny):
    exp, run_dir = tiny
    _, first = experiments.train(exp, total_steps=512, run_dir=run_dir, progress=False)
    _, record = experiments.train(exp, total_steps=1024, run_dir=run_dir, resume=True, progress=False)
    assert record["resumed_from"]["steps"] == 512 and record["resumed_from"]["wall_clock_s"] == first["wall_clock_s"]
    assert record["wall_clock_s"] > first["wall_clock_s"]
    (run_dir / experiments.POLICY_FILE).with_suffix(".json").unlink()  # the earlier part's record is gone
    _, again = experiments.train(exp, total_steps=1536, run_dir=run_dir, resume=True, progress=False)
    assert "resumed part only" in again["resumed_from"]
    _, fresh = experiments.train(exp, total_steps=256, run_dir=run_dir / "new", progress=False)
    assert "resumed_from" not in fresh


def test_a_training_record_names_the_code_that_trained_it(tiny, monkeypatch):
    exp, run_dir = tiny
    monkeypatch.setattr(experiments, "code_version", lambda: {"commit": "abc123", "dirty": True})
    _, record = experiments.train(exp, total_steps=256, run_dir=run_dir, progress=False)
    assert record["code_version"] == {"commit": "abc123", "dirty": True}
    saved = json.loads((run_dir / experiments.POLICY_FILE).with_suffix(".json").read_text())
    assert saved["code_version"] == record["code_version"]
    # resumed under other code: the record names both, the earlier part's in resumed_from
    monkeypatch.setattr(experiments, "code_version", lambda: {"commit": "def456", "dirty": False})
    _, resumed = experiments.train(exp, total_steps=512, run_dir=run_dir, resume=True, progress=False)
    assert resumed["code_version"]["commit"] == "def456"
    assert resumed["resumed_from"]["code_version"] == {"commit": "abc123", "dirty": True}


def test_resume_without_a_run_says_it_starts_from_scratch(tiny, tmp_path):
    exp, _ = tiny
    with pytest.warns(UserWarning, match="run.pt does not exist: training cartpole_ppo from scratch"):
        agent, _ = experiments.train(exp, total_steps=256, run_dir=tmp_path / "typo", resume=True, progress=False)
    assert agent.step == 256


def test_unknown_experiment_is_named():
    with pytest.raises(ValueError, match="no experiment 'nowhere_ppo'"):
        experiments.get("nowhere", "ppo")
    with pytest.raises(ValueError, match="unknown algorithm"):
        experiments.register(experiments.Experiment("x", "nope", "CartPole-v1", PPOConfig(), 10))


def test_missing_checkpoint_says_how_to_make_it(tiny, tmp_path):
    exp, _ = tiny
    with pytest.raises(FileNotFoundError, match="python -m course_lib train --robot cartpole --algo ppo"):
        experiments.evaluate_checkpoint(exp, tmp_path / "none.pt")


def test_exported_policy_is_small_and_loads(tiny):
    from course_lib.agents import load_policy

    exp, run_dir = tiny
    experiments.train(exp, total_steps=256, run_dir=run_dir, progress=False)
    path, full = run_dir / "policy.pt", run_dir / "run.pt"
    assert full.exists() and path.stat().st_size < full.stat().st_size
    policy = load_policy(path, exp.make_env())
    assert policy.act(exp.make_env().reset(seed=0)[0]) in (0, 1)


def test_record_holds_config_dataclasses_in_env_kwargs(tmp_path):
    # The walking row passes a RewardConfig to its env: the run's record must still be written.
    from course_lib.envs.humanoid_rewards import RewardConfig
    from course_lib.records import write_record

    out = write_record(tmp_path / "walk.pt", {"env_kwargs": {"reward": RewardConfig(velocity_sigma=0.3)}})
    saved = json.loads(out.read_text())["env_kwargs"]["reward"]
    assert saved["type"] == "RewardConfig" and saved["velocity_sigma"] == 0.3


def test_walking_measure_reports_a_standing_robot_as_not_walking():
    import numpy as np

    from course_lib.analysis import measure_walking
    from course_lib.experiments.humanoid import walk_row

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

    exp = experiments.Experiment(
        robot="cartpole",
        algo="ppo",
        task="curriculum",
        env_id="CartPole-v1",
        config=PPOConfig(seed=3, n_steps=256, num_minibatches=4, num_epochs=1),
        wrappers=(Curriculum, functools.partial(ProgressCurriculum, steps=1024)),
        total_steps=1024,
    )
    path = tmp_path / "curriculum"
    experiments.train(exp, total_steps=512, run_dir=path, progress=False)
    agent, _ = experiments.train(exp, total_steps=768, run_dir=path, resume=True, progress=False)
    (curriculum,) = find_curricula(agent.envs.envs[0])
    assert curriculum.played == 768  # 512 before the interruption + 256 after, not 256 from a restart


def test_the_rows_carry_their_sources_settings():
    """The robots' sources' presets live with their rows (experiments/<robot>.py), not in the agent configs."""
    for exp in (e for e in experiments.all_experiments() if e.robot == "humanoid" and e.algo.startswith("ppo")):
        c = exp.config
        assert (
            c.learning_rate,
            c.lr_schedule,
            c.entropy_coef,
            c.gamma,
            c.gae_lambda,
            c.num_epochs,
            c.num_minibatches,
            c.actor_hidden,
            c.critic_hidden,
            c.activation,
        ) == (1e-5, "adaptive", 0.001, 0.994, 0.9, 2, 4, (512, 256, 128), (768, 256, 128), "elu"), exp.name
    for algo in ("ppo", "ppo_sil"):
        c = experiments.get("underwater", algo).config
        assert (c.learning_rate, c.critic_learning_rate, c.gamma, c.clip_coef) == (3e-4, 1e-3, 0.99, 0.2)
    source = experiments.get("underwater", "dqn", "source").config
    assert (source.learning_rate, source.gamma, source.epsilon_start) == (0.002, 0.9, 0.9)
    fixed = experiments.get("underwater", "dqn", "source_gamma").config
    assert dataclasses.replace(fixed, gamma=0.9) == source  # only gamma differs


def test_a_rows_checkpoint_interval_sets_trains_checkpoints_and_validation_rounds(tiny):
    exp, run_dir = tiny
    exp = dataclasses.replace(
        exp, checkpoint_every=256, protocol=experiments.Protocol(validations=4, validation_episodes=1)
    )
    _, record = experiments.train(exp, run_dir=run_dir, progress=False)
    rounds = json.loads((run_dir / "best.json").read_text())["validation_rounds"]
    assert [r["step"] for r in rounds] == [256, 512, 768, 1024]
    assert record["best"]["kept_at_step"] in (256, 512, 768, 1024)


def test_the_walking_row_holds_what_its_script_passed_to_train(monkeypatch):
    """`python -m course_lib train --robot humanoid --algo ppo --task walk` trains the shipped walking row: its
    recipe is benchmarks/humanoid_walk.py's assist50_fade05 at 3M steps, its policy judged every 100k steps."""
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "humanoid_walk.py"
    monkeypatch.syspath_prepend(str(path.parent))  # the script imports its neighbour promote_on_validation
    spec = importlib.util.spec_from_file_location("humanoid_walk_benchmark", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    row = experiments.get("humanoid", "ppo", "walk")
    reward, assist, clock, _ = bench.VARIANTS["assist50_fade05"]
    recipe = bench.walk_row(reward, row.total_steps, assist=assist, clock=clock)
    assert row.env_kwargs == recipe.env_kwargs and row.config == recipe.config
    assert [repr(w) for w in row.wrappers] == [repr(w) for w in recipe.wrappers]
    assert row.total_steps == 3_000_000 and row.checkpoint_every == 100_000
    assert row.evaluation.validations * row.checkpoint_every == row.total_steps  # a round at every checkpoint
    shipped = json.loads(row.checkpoint.with_suffix(".json").read_text())
    assert shipped["total_steps"] == row.total_steps and shipped["seed"] == row.config.seed == 0
