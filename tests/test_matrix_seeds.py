"""The five-seed matrix: the median seed's kept policy is shipped, chosen on validation figures alone."""

import json
import shutil
import sys
from pathlib import Path

import pytest

from course_lib import experiments
from course_lib.agents import PPOConfig
from course_lib.experiments.protocol import Protocol

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def fake_cell(tmp_path, monkeypatch):
    """A trained CartPole run copied to five seed folders whose best.json validation figures differ."""
    config = PPOConfig(seed=0, num_envs=1, n_steps=256, num_epochs=1, num_minibatches=1, normalize_obs=False)
    exp = experiments.Experiment(
        robot="cartpole",
        algo="ppo",
        env_id="CartPole-v1",
        config=config,
        total_steps=512,
        protocol=Protocol(validations=2, validation_episodes=2),
    )
    experiments.train(exp, run_dir=tmp_path / "run", progress=False)
    validation = {0: 20.0, 1: 90.0, 2: 50.0, 3: 70.0, 4: 10.0}  # the median: seed 2
    for seed, figure in validation.items():
        folder = tmp_path / "sweep" / f"seed{seed}"
        shutil.copytree(tmp_path / "run", folder)
        record = json.loads((folder / "best.json").read_text())
        record["validation"]["figure"] = figure
        record["seed"] = seed
        (folder / "best.json").write_text(json.dumps(record))
    monkeypatch.setattr(experiments, "CHECKPOINT_DIR", tmp_path / "shipped")  # never the course's own
    cell = {"seeds": list(validation), "sweep_dir": str(tmp_path / "sweep"), "result_file": "matrix_seeds_x.json"}
    return exp, cell


def test_the_median_seed_on_validation_is_shipped(fake_cell):
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from matrix_train import promote_median

    exp, cell = fake_cell
    selection = promote_median(exp, cell)
    assert selection["seed"] == 2 and selection["validation_figure"] == 50.0
    shipped = json.loads(exp.checkpoint.with_suffix(".json").read_text())
    assert (
        shipped["selection"]["seed"] == 2
        and shipped["seed"] == 2
        and shipped["kept_at_step"] == selection["kept_at_step"]
    )
    assert exp.checkpoint.read_bytes() == (Path(cell["sweep_dir"]) / "seed2" / "best.pt").read_bytes()
    assert str(experiments.CHECKPOINT_DIR) in str(exp.checkpoint)


def test_promote_takes_the_final_or_the_kept_policy_and_nothing_else(fake_cell):
    exp, cell = fake_cell
    folder = Path(cell["sweep_dir"]) / "seed0"
    experiments.promote(exp, folder, policy="best.pt")
    assert exp.checkpoint.read_bytes() == (folder / "best.pt").read_bytes()
    experiments.promote(exp, folder)
    assert exp.checkpoint.read_bytes() == (folder / "policy.pt").read_bytes()
    with pytest.raises(ValueError, match="policy must be"):
        experiments.promote(exp, folder, policy="run.pt")


def test_a_matrix_cell_reads_its_five_seeds_and_the_summary_counts_both_aims(tmp_path, monkeypatch):
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import matrix

    kept = {"values": [0.9, 1.0, 0.96, 0.97, 0.99], "mean": 0.964, "met_on_mean": True, "met_every_seed": True}
    entry = {
        "kept": kept,
        "final": {"values": [0.9] * 5, "mean": 0.9},
        "seeds": [0, 1, 2, 3, 4],
        "steps": 1000,
        "kept_at_step": [1000] * 5,
        "train_wall_clock_s": [1.0] * 5,
        "episodes": 100,
    }
    (tmp_path / "matrix_seeds_underwater_ppo.json").write_text(json.dumps({"cells": {"underwater_ppo": entry}}))
    monkeypatch.setenv("COURSE_RESULTS_DIR", str(tmp_path))
    seeds5 = matrix.five_seeds("underwater", "ppo")
    assert seeds5["kept"] == kept and seeds5["source"] == "matrix_seeds_underwater_ppo.json"
    cells = {
        "underwater/ppo": {"column": "underwater", "met": True, "seeds5": seeds5},
        "underwater/sac": {"column": "underwater", "met": True},
        "humanoid_walk/ppo": {"column": "humanoid_walk", "met": True},
    }
    counts = matrix.summary(cells)["five_seeds"]
    assert counts["with_5_seeds"] == 1 and counts["met_both"] == 1 and counts["walking"]["with_5_seeds"] == 0
