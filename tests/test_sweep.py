"""Sweeps: seeds x settings as trials on Ray (or one after another), resumable, with statistics."""

import sys

import pytest
import torch

from course_lib import cli, experiments, sweep
from course_lib.agents import PPOConfig
from course_lib.agents.checkpoint import read_checkpoint

STEPS = 1024  # CartPole PPO, 8 rollouts of 128 steps: a few seconds a trial


@pytest.fixture
def tiny():
    exp = experiments.Experiment(
        robot="cartpole",
        algo="ppo",
        task="sweep",
        env_id="CartPole-v1",
        total_steps=STEPS,
        config=PPOConfig(seed=0, n_steps=128, num_minibatches=2, num_epochs=2),
    )
    experiments.register(exp)
    yield exp
    experiments._REGISTRY.pop(exp.name, None)


@pytest.fixture(scope="module")
def ray_2cpus():
    """One local Ray instance of 2 CPUs for the module's tests (its start costs seconds)."""
    ray = pytest.importorskip("ray", reason="Ray is the optional extra: pip install -e '.[cluster]'")
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import this file
    ray.init(
        address="local", num_cpus=2, include_dashboard=False, log_to_driver=False, _node_ip_address="127.0.0.1"
    )  # not a stale `ray start`
    yield ray
    ray.shutdown()


# The tests on Ray run on one pytest-xdist worker (make test: --dist loadgroup), one after another:
# one Ray start for all of them, not one per worker.
on_ray = pytest.mark.xdist_group("ray")


def test_grid_names_and_typed_settings():
    config = PPOConfig(sil=None)
    settings = sweep.parse_settings(
        config,
        [
            "learning_rate=1e-4,3e-4",
            "num_epochs=1e1",
            "actor_hidden=32x32",
            "anneal_clip=true",
            "critic_learning_rate=none,1e-3",
        ],
    )
    assert settings == {
        "learning_rate": [1e-4, 3e-4],
        "num_epochs": [10],
        "actor_hidden": [(32, 32)],
        "anneal_clip": [True],
        "critic_learning_rate": [None, 1e-3],
    }
    grid = sweep.trials([0, 1], {"learning_rate": [1e-4, 3e-4]})
    assert [t["name"] for t in grid] == [
        "learning_rate=0.0001-seed0",
        "learning_rate=0.0001-seed1",
        "learning_rate=0.0003-seed0",
        "learning_rate=0.0003-seed1",
    ]
    assert [t["name"] for t in sweep.trials([3])] == ["seed3"]
    assert sweep.parse_seeds("0-2,7") == [0, 1, 2, 7]


def test_nested_settings_reach_the_sil_config():
    from course_lib.agents import SILConfig

    config = PPOConfig(sil=SILConfig())
    settings = sweep.parse_settings(config, ["sil.updates_per_rollout=20"])
    changed = sweep.with_settings(config, {"sil.updates_per_rollout": 20, "learning_rate": 1e-3})
    assert settings == {"sil.updates_per_rollout": [20]}
    assert changed.sil.updates_per_rollout == 20 and changed.learning_rate == 1e-3
    assert config.sil.updates_per_rollout == 10  # the experiment's own config is left alone


def test_env_settings_are_typed_by_the_env_config_and_applied_to_a_copy():
    exp = experiments.get("mobilenav", "ppo")
    settings = sweep.parse_settings(
        exp, ["env.tau=0.05,0.3", "env.map_index=none,2", "env.maps.n_circles=3x5", "learning_rate=1e-3"]
    )
    assert settings == {
        "env.tau": [0.05, 0.3],
        "env.map_index": [None, 2],
        "env.maps.n_circles": [(3, 5)],
        "learning_rate": [1e-3],
    }
    trial = sweep.apply(exp, {"env.tau": 0.3, "env.maps.n_circles": (3, 5), "learning_rate": 1e-3})
    assert trial.env_kwargs["tau"] == 0.3 and trial.env_kwargs["maps"].n_circles == (3, 5)
    assert trial.env_kwargs["map_set"] == "random" and trial.config.learning_rate == 1e-3
    assert "tau" not in exp.env_kwargs and "maps" not in exp.env_kwargs  # the registered row is left alone
    assert exp.config.learning_rate == 3e-4
    with pytest.raises(sweep.SweepError, match="env settings need the experiment"):
        sweep.parse_settings(exp.config, ["env.tau=0.1"])


class EnvProbe:
    """Hooks that report the tau of the env the trial really trained in."""

    def metrics(self, agent, trial, run_dir):
        return {"trained_tau": agent.envs.envs[0].unwrapped.config.tau}


def test_a_sweep_over_an_env_setting_trains_and_records_each_value(tmp_path):
    row = experiments.get("mobilenav", "ppo")
    exp = experiments.Experiment(
        **{
            **vars(row),
            "config": PPOConfig(seed=0, num_envs=1, n_steps=64, num_minibatches=1, num_epochs=1, torch_threads=1),
        }
    )
    result = sweep.run(
        exp,
        [0],
        sweep.parse_settings(exp, ["env.tau=0.05,0.3"]),
        steps=64,
        root=tmp_path,
        use_ray=False,
        hooks=EnvProbe(),
        progress=False,
    )
    low, high = result["trials"]
    assert [low["name"], high["name"]] == ["env.tau=0.05-seed0", "env.tau=0.3-seed0"]
    assert low["record"]["trained_tau"] == 0.05 and high["record"]["trained_tau"] == 0.3
    assert low["record"]["env_kwargs"] == {**row.env_kwargs, "tau": 0.05}  # what train recorded
    assert set(result["groups"]) == {"env.tau=0.05", "env.tau=0.3"}
    assert result["groups"]["env.tau=0.3"]["settings"] == {"env.tau": 0.3}
    assert "tau" not in row.env_kwargs


def test_statistics_are_the_t_interval_over_seeds():
    trials = [
        {"group": "g", "seed": s, "settings": {}, "status": "finished", "record": {"ret": r, "seed": s}}
        for s, r in [(0, 1.0), (1, 3.0)]
    ]
    m = sweep.summarise(trials)["g"]["metrics"]
    assert "seed" not in m
    assert m["ret"]["mean"] == 2.0 and m["ret"]["std"] == pytest.approx(2**0.5)
    assert m["ret"]["ci95"] == pytest.approx([2.0 - 12.706, 2.0 + 12.706])  # t(0.975, 1) * std / sqrt(2) = 12.706


@on_ray
def test_two_trials_run_in_parallel_on_ray_and_a_rerun_skips_them(tiny, ray_2cpus, tmp_path):
    result = sweep.run(tiny, [0, 1], steps=STEPS, root=tmp_path, progress=False)
    assert result["scheduler"].startswith("ray")
    a, b = result["trials"]
    assert a["status"] == b["status"] == "finished" and a["pid"] != b["pid"]
    assert a["started"] < b["ended"] and b["started"] < a["ended"]  # the two trials overlapped
    assert a["record"]["total_steps"] == STEPS and a["record"]["seed"] == 0 and b["record"]["seed"] == 1
    stats = result["groups"]["default"]["metrics"]["final_recent_return"]
    assert stats["n"] == 2 and stats["ci95"][0] <= stats["mean"] <= stats["ci95"][1]
    assert sweep.load(tmp_path / tiny.name) == result
    run_file = tmp_path / tiny.name / "seed0" / "run.pt"
    before = run_file.stat().st_mtime_ns
    again = sweep.run(tiny, [0, 1], steps=STEPS, root=tmp_path, progress=False)
    assert run_file.stat().st_mtime_ns == before  # skipped, not retrained
    assert [t["record"] for t in again["trials"]] == [a["record"], b["record"]]


class Interrupt:
    """A trial killed midway: raises once training passed its first periodic checkpoint."""

    def __call__(self, agent):
        if agent.step >= 512:
            raise RuntimeError("killed midway")


@on_ray
def test_a_killed_trial_resumes_on_the_next_run(tiny, ray_2cpus, tmp_path):
    first = sweep.run(tiny, [0], steps=STEPS, root=tmp_path, checkpoint_every=256, callback=Interrupt(), progress=False)
    trial = first["trials"][0]
    assert trial["status"] == "failed" and trial["error"] == "RuntimeError: killed midway"
    saved = read_checkpoint(tmp_path / tiny.name / "seed0" / "run.pt")["step"]
    assert 256 <= saved < STEPS
    second = sweep.run(tiny, [0], steps=STEPS, root=tmp_path, checkpoint_every=256, progress=False)
    trial = second["trials"][0]
    assert trial["status"] == "finished" and trial["resumed"]
    assert trial["record"]["total_steps"] == STEPS
    assert read_checkpoint(tmp_path / tiny.name / "seed0" / "run.pt")["step"] == STEPS


@on_ray
def test_a_trial_gives_the_same_record_and_weights_as_train(tiny, ray_2cpus, tmp_path):
    result = sweep.run(tiny, [3], steps=STEPS, root=tmp_path, progress=False)
    # The trial trained on its one CPU's thread; float sums differ with the thread count, so `train` gets one too.
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        _, record = experiments.train(tiny, total_steps=STEPS, seed=3, run_dir=tmp_path / "train", progress=False)
    finally:
        torch.set_num_threads(threads)
    trial = result["trials"][0]["record"]
    for key in ("total_steps", "seed", "episodes", "final_recent_return", "experiment"):
        assert trial[key] == record[key], key
    mine = read_checkpoint(tmp_path / tiny.name / "seed3" / "policy.pt")["actor"]
    theirs = read_checkpoint(tmp_path / "train" / "policy.pt")["actor"]
    assert all(torch.equal(mine[k], theirs[k]) for k in theirs)


@pytest.mark.parametrize(
    "args, expected",
    [
        (["--set", "learnin_rate=1e-4"], "PPOConfig has no field 'learnin_rate'; valid keys: "),
        (["--set", "num_epochs=ten"], "--set num_epochs=ten: expected int"),
        (["--set", "learning_rate=-1"], "learning_rate = -1.0 is invalid"),
        (["--set", "env.tu=0.1"], "MobileNavConfig has no field 'tu'; valid keys: env.axle_length, "),
        (["--set", "env.tau=abc"], "--set env.tau=abc: expected float"),
        (["--set", "env.tau=0.1,2"], "trial env.tau=2-seed0: MobileNavConfig.tau must be in (0, 1], got 2.0"),
        (["--seeds", "0-x"], "bad --seeds '0-x'"),
        (["--robot", "nowhere"], "unknown robot 'nowhere'"),
    ],
)
def test_a_bad_setting_is_one_line_before_any_trial_starts(args, expected, tmp_path, capsys):
    code = cli.main(["sweep", "--robot", "mobilenav", "--algo", "ppo", "--root", str(tmp_path), *args])
    err = capsys.readouterr().err.strip()
    assert code == 2 and expected in err and "\n" not in err
    assert not any(tmp_path.iterdir())  # nothing was trained, nothing written


class ThreadProbe:
    """Hooks that record the torch threads a trial trains with, and add a metric to its record."""

    def callback(self, agent, trial, run_dir):
        self.threads = torch.get_num_threads()

    def metrics(self, agent, trial, run_dir):
        return {"threads_seen": self.threads}


def test_without_ray_the_trials_run_one_after_another_and_say_so(tiny, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sweep, "_import_ray", lambda: None)
    exp = experiments.Experiment(
        **{**vars(tiny), "config": PPOConfig(seed=0, n_steps=128, num_minibatches=2, num_epochs=1, torch_threads=None)}
    )
    threads = torch.get_num_threads()
    result = sweep.run(exp, [0, 1], steps=256, root=tmp_path, cpus_per_trial=2, hooks=ThreadProbe(), progress=False)
    assert "Ray is not installed" in capsys.readouterr().err
    a, b = result["trials"]
    assert result["scheduler"].startswith("sequential") and a["ended"] <= b["started"]
    assert a["record"]["threads_seen"] == 2 and torch.get_num_threads() == threads  # pinned, then restored
    assert result["groups"]["default"]["metrics"]["threads_seen"]["mean"] == 2
    with pytest.raises(sweep.SweepError, match="--address auto needs Ray"):
        sweep.run(exp, [0], steps=256, root=tmp_path, address="auto", progress=False)
    span = result["trials_span_s"]
    assert span == pytest.approx(b["ended"] - a["started"], abs=0.01) and span <= result["wall_clock_s"] + 0.01
    again = sweep.run(exp, [0, 1], steps=256, root=tmp_path, cpus_per_trial=2, hooks=ThreadProbe(), progress=False)
    assert again["wall_clock_s"] < span and again["trials_span_s"] == span  # a re-gather keeps the trials' span


def test_a_rerun_after_the_experiment_changed_refuses_to_skip_its_old_trials(tiny, tmp_path):
    sweep.run(tiny, [0], steps=256, root=tmp_path, use_ray=False, progress=False)
    again = sweep.run(tiny, [0], steps=256, root=tmp_path, use_ray=False, progress=False)  # the same row: skipped
    assert again["trials"][0]["status"] == "finished"
    changed = experiments.Experiment(**{**vars(tiny), "env_kwargs": {"max_episode_steps": 100}})
    assert sweep.definition(changed) != sweep.definition(tiny)
    with pytest.raises(sweep.SweepError, match="env, wrappers or config changed"):
        sweep.run(changed, [0], steps=256, root=tmp_path, use_ray=False, progress=False)
