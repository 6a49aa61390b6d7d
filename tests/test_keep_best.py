"""train keeps each run's best policy on validation episodes (best.pt), by the row's own protocol."""

import dataclasses
import json

import numpy as np
import pytest
import torch

from course_lib import experiments, seed_stats
from course_lib.agents import PPOConfig, load_policy
from course_lib.experiments.best import BEST_FILE
from course_lib.experiments.protocol import Protocol, measure


@pytest.fixture
def tiny():
    """A CartPole row, 3 validation rounds of 4 episodes: seconds to train."""
    config = PPOConfig(seed=3, num_envs=1, n_steps=256, num_epochs=2, num_minibatches=2, normalize_obs=False)
    protocol = Protocol(validations=3, validation_episodes=4)
    return experiments.Experiment(
        robot="cartpole", algo="ppo", env_id="CartPole-v1", config=config, total_steps=1536, protocol=protocol
    )


def params(agent):
    return {k: v.clone() for k, v in agent.actor.state_dict().items()}


def test_best_pt_is_the_best_round_on_validation_episodes_and_its_figure_reproduces(tmp_path, tiny):
    agent, record = experiments.train(tiny, run_dir=tmp_path, progress=False)
    best = json.loads((tmp_path / "best.json").read_text())
    rounds = best["validation_rounds"]
    assert [r["step"] for r in rounds] == [512, 1024, 1536]  # every tenth of the run here a third, and the final
    assert all(r["seeds"] == "5000..5003" and r["split"] == "validation" for r in rounds)  # never the test seeds
    top = max(rounds, key=lambda r: (r["figure"], -r["step"]))  # the best; ties: the earlier
    assert best["kept_at_step"] == top["step"] == record["best"]["kept_at_step"]
    again = measure(tiny, tmp_path / BEST_FILE, 4, split="validation")
    assert again["figure"] == top["figure"]  # best.pt is the policy that scored it
    assert best["final_steps"] == record["total_steps"] == agent.step


def test_keeping_the_best_does_not_change_training(tmp_path, tiny):
    with_best, _ = experiments.train(tiny, run_dir=tmp_path / "a", progress=False)
    without, _ = experiments.train(tiny, run_dir=tmp_path / "b", progress=False, keep_best=False)
    assert not (tmp_path / "b" / BEST_FILE).exists()
    a, b = params(with_best), params(without)
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_a_resumed_run_keeps_its_earlier_rounds(tmp_path, tiny):
    experiments.train(tiny, total_steps=1024, run_dir=tmp_path, progress=False, checkpoint_every=512)
    experiments.train(tiny, total_steps=1536, run_dir=tmp_path, progress=False, checkpoint_every=512, resume=True)
    steps = [r["step"] for r in json.loads((tmp_path / "best.json").read_text())["validation_rounds"]]
    assert steps == [512, 1024, 1536]


def test_a_row_s_protocol_decides_the_env_and_episodes():
    stand = experiments.get("humanoid", "ppo", "stand")
    env = stand.evaluation.make_env(stand)
    try:
        assert env.unwrapped.config.push_force == 100.0  # judged under the evaluation pushes; trained under 120 N
    finally:
        env.close()
    assert stand.env_kwargs["push_force"] == 120.0
    walk = experiments.get("humanoid", "ppo", "walk")
    env = walk.evaluation.make_env(walk)
    try:
        assert "AssistForce" not in str(env)  # no helping hand when judged
    finally:
        env.close()
    mobile = experiments.get("mobilenav", "ppo")
    assert mobile.evaluation.test_options(3) == {"map_set": "test", "map_index": 3}
    assert mobile.evaluation.validation_options(3)["map_set"] == "random"
    assert experiments.get("stewart", "ppo").evaluation.full_length == 1000


def test_a_protocol_ranks_full_length_and_upright_episodes_first_and_checks_both_aims():
    stewart = experiments.get("stewart", "sac").evaluation
    short_but_precise = {"figure": 0.5, "full_fraction": 0.9}
    full_and_worse = {"figure": 2.0, "full_fraction": 1.0}
    assert stewart.rank(full_and_worse) > stewart.rank(short_but_precise)
    assert stewart.met(full_and_worse) and not stewart.met(short_but_precise)
    assert stewart.met({"figure": 7.0, "full_fraction": 1.0}, over="seed") and not stewart.met(
        {"figure": 7.0, "full_fraction": 1.0}
    )
    walk = experiments.get("humanoid", "sac", "walk").evaluation
    assert not walk.met({"figure": 0.31, "upright": 0.4})  # fast on average, but falls: not met
    assert walk.met({"figure": 0.31, "upright": 0.95})


def test_bad_protocols_and_splits_are_refused_by_name():
    with pytest.raises(ValueError, match="figure 'speed'"):
        Protocol(figure="speed")
    with pytest.raises(ValueError, match="validation_episodes"):
        Protocol(validation_episodes=0)
    with pytest.raises(ValueError, match="split"):
        measure(experiments.get("underwater", "ppo"), experiments.get("underwater", "ppo").checkpoint, 1, split="train")


def test_figures_over_seeds():
    assert seed_stats.iqm([1, 2, 3, 4]) == 2.5  # the middle two
    assert seed_stats.iqm([0, 10, 10, 10, 100]) == 10.0  # one odd seed at each end weighs nothing
    out = seed_stats.over_seeds([0.97, 0.91, 0.96, 1.0, 0.88])
    assert out["worst"] == 0.88 and out["ci95"][0] <= out["mean"] <= out["ci95"][1]
    assert seed_stats.over_seeds([1.0, 3.0], higher_is_better=False)["worst"] == 3.0
    assert seed_stats.bootstrap_ci([2.0, 2.0, 2.0]) == [2.0, 2.0]
    assert np.isclose(seed_stats.over_seeds([1.0, 2.0])["mean"], 1.5)
    with pytest.raises(ValueError, match="finite"):
        seed_stats.over_seeds([1.0, float("nan")])


def test_the_default_protocol_judges_the_mean_return(tmp_path, tiny):
    row = dataclasses.replace(tiny, protocol=None)
    assert row.evaluation.figure == "mean_return"
    experiments.train(row, total_steps=256, run_dir=tmp_path, progress=False, keep_best=False)
    out = measure(row, load_policy(tmp_path / "policy.pt"), 2)
    assert out["figure"] == out["mean_return"] == measure(row, tmp_path / "policy.pt", 2)["mean_return"]


def test_a_run_interrupted_mid_way_resumes_with_its_rounds_and_best_pt(tmp_path, tiny):
    class Interrupt(Exception):
        pass

    def crash(agent):
        if agent.step >= 1024:
            raise Interrupt  # after the round at 1024 was judged, before the run could finish

    with pytest.raises(Interrupt):
        experiments.train(tiny, run_dir=tmp_path, progress=False, callback=crash)
    assert not (tmp_path / "policy.pt").exists() and (tmp_path / BEST_FILE).exists()
    experiments.train(tiny, run_dir=tmp_path, progress=False, resume=True)
    rounds = json.loads((tmp_path / "best.json").read_text())["validation_rounds"]
    assert [r["step"] for r in rounds] == [512, 1024, 1536]
