"""benchmarks/matrix_train.py: a cell's seeds trained and evaluated, here without Ray (--no-ray)."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_a_cell_trains_over_seeds_without_ray_into_its_own_result_file(tmp_path):
    shipped = ROOT / "benchmarks" / "results" / "matrix_train.json"
    before = shipped.read_bytes() if shipped.exists() else None
    env = {**os.environ, "COURSE_RESULTS_DIR": str(tmp_path / "results"), "COURSE_RUNS_DIR": str(tmp_path / "runs")}
    args = ["--cells", "underwater:ppo", "--seeds", "0,1", "--steps", "4096", "--episodes", "2", "--no-ray"]
    args += ["--checkpoint-every", "4096"]
    done = subprocess.run(
        [sys.executable, "benchmarks/matrix_train.py", *args], cwd=ROOT, env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr[-2000:]
    cell = json.loads((tmp_path / "results" / "matrix_train.json").read_text())["cells"]["underwater_ppo"]
    assert cell["seeds"] == [0, 1] and cell["episodes"] == 2 and "ray" not in cell["scheduler"]
    assert cell["held_out"]["success_rate"]["n"] == 2 and len(cell["per_seed"]) == 2
    sweep_dir = tmp_path / "runs" / "sweeps" / "matrix" / "underwater_ppo-4096"
    assert cell["checkpoint_every"] == 4096
    assert sorted(p.name for p in sweep_dir.glob("*/snapshots/*.pt")) == ["step4096.pt"] * 2  # one per seed
    assert (shipped.read_bytes() if shipped.exists() else None) == before  # the course's file is untouched


def test_a_checkpoint_interval_below_one_step_is_refused_by_name():
    args = ["--cells", "underwater:ppo", "--checkpoint-every", "0", "--no-ray"]
    done = subprocess.run(
        [sys.executable, "benchmarks/matrix_train.py", *args], cwd=ROOT, capture_output=True, text=True
    )
    assert done.returncode == 2 and "--checkpoint-every must be positive, got 0" in done.stderr


def test_a_standing_seed_is_also_judged_under_the_evaluation_pushes(tmp_path):
    import shutil

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from course_lib import experiments
    from course_lib.analysis.every_robot import measure_cell
    from matrix_train import HELD_OUT, HeldOut

    exp = experiments.get("humanoid", "ppo", "stand")
    shutil.copy(exp.checkpoint, tmp_path / experiments.POLICY_FILE)  # a finished trial's folder
    figures = HeldOut(exp, episodes=1).metrics(None, {"settings": {}}, tmp_path)
    assert figures["held_out_survived"] == measure_cell("humanoid_stand", exp, 1)["figure"]
    assert set(figures) == {f"held_out_{k}" for k in HELD_OUT}
    assert math.isnan(figures["held_out_mean_speed"])  # a walking row's figure, not a standing one's
    assert math.isnan(figures["held_out_rms_position_mm"]) and math.isnan(
        figures["held_out_full_fraction"]
    )  # Stewart's


def test_the_kept_seed_is_chosen_on_validation_episodes_not_the_held_out_ones(tmp_path):
    import shutil

    import pytest

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from course_lib import experiments
    from course_lib.analysis.every_robot import EVAL_SEED
    from promote_on_validation import VALIDATION_SEED, choose

    exp = experiments.get("underwater", "ppo")
    for k in (3, 1):  # two finished trials holding the same policy: a tie, which the lower seed wins
        (tmp_path / f"seed{k}").mkdir()
        shutil.copy(exp.checkpoint, tmp_path / f"seed{k}" / experiments.POLICY_FILE)
    (tmp_path / "seed7").mkdir()  # a trial that never finished is not a candidate
    result = choose(exp, tmp_path, episodes=2)
    assert list(result["figures"]) == [1, 3] and result["figures"][1] == result["figures"][3]
    assert result["kept_seed"] == 1 and result["column"] == "underwater"
    # the matrix scores 100 held-out episodes from EVAL_SEED: the validation episodes start past them
    assert result["validation_seed"] == VALIDATION_SEED and VALIDATION_SEED >= EVAL_SEED + 100
    with pytest.raises(FileNotFoundError, match="train the cell first"):
        choose(exp, tmp_path / "seed7", episodes=2)


def test_the_mobile_robot_is_validated_on_validation_maps_not_the_held_out_ones(tmp_path):
    import dataclasses
    import shutil

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from course_lib import experiments
    from course_lib.experiments.mobilenav import test_map_options
    from promote_on_validation import choose, validation_row

    exp = experiments.get("mobilenav", "ppo")
    row = validation_row(exp)
    validation_maps = {row.eval_options(i)["map_index"] for i in range(100)}
    assert row.eval_options(0)["map_set"] == "random" and exp.eval_options is test_map_options
    assert len(validation_maps) == 100 and validation_maps.isdisjoint(range(100))  # 100 maps, none a test map's index
    (tmp_path / "seed0").mkdir()
    shutil.copy(exp.checkpoint, tmp_path / "seed0" / experiments.POLICY_FILE)
    result = choose(exp, tmp_path, episodes=3)
    assert "validation_map_options" in result["validation_maps"]
    on_validation = experiments.evaluate_checkpoint(row, episodes=3, seed=result["validation_seed"], progress=False)
    assert result["figures"][0] == on_validation.success_rate
    assert validation_row(experiments.get("underwater", "ppo")) == experiments.get("underwater", "ppo")
    assert dataclasses.replace(row, protocol=exp.protocol) == exp  # nothing else changed


def test_training_keeps_the_policy_of_every_periodic_checkpoint(tmp_path):
    import torch

    from course_lib import experiments
    from course_lib.agents import load_policy

    exp = experiments.get("underwater", "dqn")
    agent, _ = experiments.train(
        exp, total_steps=9000, run_dir=tmp_path, checkpoint_every=3000, progress=False, keep_snapshots=True
    )
    kept = sorted(p.name for p in (tmp_path / experiments.SNAPSHOT_DIR).iterdir())
    assert kept == ["step3000.pt", "step6000.pt", "step9000.pt"]  # the row learns from step 5000 on
    first, last = (load_policy(tmp_path / experiments.SNAPSHOT_DIR / f"step{n}.pt") for n in (3000, 9000))
    assert first.metadata["step"] == 3000 and last.metadata["step"] == 9000
    final = load_policy(tmp_path / experiments.POLICY_FILE)
    # the last snapshot is the final policy
    for p, q in zip(last.actor.parameters(), final.actor.parameters(), strict=True):
        torch.testing.assert_close(p, q)
    assert any(not torch.equal(p, q) for p, q in zip(first.actor.parameters(), final.actor.parameters(), strict=True))


def test_along_training_the_best_validation_policy_is_kept_not_the_last(tmp_path):
    import shutil

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from course_lib import experiments
    from promote_on_validation import choose, keep

    exp = experiments.get("underwater", "ppo")
    parks = experiments.get("underwater", "dqn", "source").checkpoint  # the source's DQN: parks, 0% landings
    trial = tmp_path / "seed0"
    (trial / experiments.SNAPSHOT_DIR).mkdir(parents=True)
    shutil.copy(parks, trial / experiments.POLICY_FILE)  # the final policy: the poor one
    shutil.copy(parks.with_suffix(".json"), trial / "policy.json")
    shutil.copy(exp.checkpoint, trial / experiments.SNAPSHOT_DIR / "step500.pt")  # earlier: one that lands
    result = choose(exp, tmp_path, episodes=2, along=True)
    assert result["kept_seed"] == 0 and result["kept_step"] == 500
    assert result["along"]["0"]["500"] > result["along"]["0"]["final"] == result["figures"][0]
    folder = keep(tmp_path, result)
    record = json.loads((folder / "policy.json").read_text())
    assert folder == trial / "kept" and record["kept_at_step"] == 500 and record["total_steps"] == 500
    assert (folder / experiments.POLICY_FILE).read_bytes() == exp.checkpoint.read_bytes()
    assert choose(exp, tmp_path, episodes=2)["kept_seed"] == 0  # without --along only final policies count


def test_a_saved_choice_is_promoted_without_measuring_again_only_if_it_matches(tmp_path, monkeypatch):
    import shutil

    import pytest

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from course_lib import experiments
    from course_lib.records import result_header, write_result
    from promote_on_validation import choose, saved_choice

    monkeypatch.setenv("COURSE_RESULTS_DIR", str(tmp_path / "results"))
    exp = experiments.get("underwater", "ppo")
    sweep = tmp_path / "sweep"
    (sweep / "seed2").mkdir(parents=True)
    shutil.copy(exp.checkpoint, sweep / "seed2" / experiments.POLICY_FILE)
    with pytest.raises(FileNotFoundError, match="measure first"):
        saved_choice(exp, sweep, episodes=2)
    measured = choose(exp, sweep, episodes=2)
    write_result(f"validation_{exp.name}", {**result_header("promote_on_validation"), **measured})
    # the file round-trips to what choose() returned (its seeds ints again), without its header
    assert saved_choice(exp, sweep, episodes=2) == measured
    with pytest.raises(ValueError, match="episodes = 2, not 5"):
        saved_choice(exp, sweep, episodes=5)
    with pytest.raises(ValueError, match="along = False, not True"):
        saved_choice(exp, sweep, episodes=2, along=True)
    with pytest.raises(ValueError, match="sweep_dir"):
        saved_choice(exp, tmp_path / "another", episodes=2)


def test_each_seed_s_kept_policy_is_chosen_on_validation_and_measured_held_out(tmp_path, monkeypatch, capsys):
    import shutil

    import pytest

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from course_lib import experiments
    from course_lib.analysis.every_robot import EVAL_SEED, measure_cell
    from course_lib.records import result_header, write_result
    from kept_per_seed import best_per_seed, main
    from promote_on_validation import choose

    monkeypatch.setenv("COURSE_RESULTS_DIR", str(tmp_path / "results"))
    exp = experiments.get("underwater", "ppo")
    parks = experiments.get("underwater", "dqn", "source").checkpoint  # the source's DQN: parks, 0% landings
    sweep = tmp_path / "sweep"
    for k, final in ((0, parks), (1, exp.checkpoint)):
        (sweep / f"seed{k}" / experiments.SNAPSHOT_DIR).mkdir(parents=True)
        shutil.copy(final, sweep / f"seed{k}" / experiments.POLICY_FILE)
    shutil.copy(exp.checkpoint, sweep / "seed0" / experiments.SNAPSHOT_DIR / "step500.pt")  # seed 0 landed earlier
    shutil.copy(parks, sweep / "seed1" / experiments.SNAPSHOT_DIR / "step500.pt")
    validation = choose(exp, sweep, episodes=2, along=True)
    write_result(f"validation_{exp.name}", {**result_header("promote_on_validation"), **validation})
    saved = json.loads((tmp_path / "results" / f"validation_{exp.name}.json").read_text())
    picked = best_per_seed(saved)
    assert {k: v["step"] for k, v in picked.items()} == {0: 500, 1: "final"}  # per seed, on validation

    assert main(["--cell", "underwater:ppo", "--sweep", str(sweep), "--episodes", "2"]) == 0
    result = json.loads((tmp_path / "results" / f"kept_per_seed_{exp.name}.json").read_text())
    held_out = measure_cell("underwater", exp, 2, seed=EVAL_SEED)["figure"]  # both kept policies are the shipped one
    assert [v["held_out_figure"] for v in result["seeds_kept"].values()] == [held_out, held_out]
    assert result["mean"] == held_out and result["final_held_out"] == {}  # no matrix_train file for this sweep
    assert (tmp_path / "results" / f"kept_per_seed_{exp.name}.png").exists()

    # where episodes must run full length, the share that did outranks a better figure
    stewart = {"lower_is_better": True, "along": {"0": {"100": 0.5, "200": 0.9, "final": 0.7}}}
    stewart["along_full_fractions"] = {"0": {"100": 0.5, "200": 1.0, "final": 1.0}}
    assert best_per_seed(stewart)[0]["step"] == "final"  # 0.7 mm beats 0.9; 0.5 mm ran short
    with pytest.raises(ValueError, match="--along"):
        best_per_seed({"lower_is_better": False, "figures": {"0": 1.0}})
    (sweep / "seed0" / experiments.SNAPSHOT_DIR / "step500.pt").unlink()
    with pytest.raises(SystemExit):
        main(["--cell", "underwater:ppo", "--sweep", str(sweep), "--episodes", "2"])
    assert "step500.pt is missing" in capsys.readouterr().err
