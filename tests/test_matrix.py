"""The robot x algorithm matrix: its benchmark's aims, its result file, and the pictures drawn from it."""

import importlib.util
import json
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import course_lib  # noqa: F401  (registers the environments)
from course_lib.viz.animation import episode_frames
from course_lib.viz.matrix import ALGOS, figure_text, matrix_rows, plot_matrix, score_grid, steps_text

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "benchmarks" / "results" / "matrix.json"


def _benchmark():
    spec = importlib.util.spec_from_file_location("matrix_benchmark", ROOT / "benchmarks" / "matrix.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def test_aims_met_and_scored_both_ways():
    aims = _benchmark().AIMS
    assert aims["underwater"].met(0.95) and not aims["underwater"].met(0.94)
    assert aims["stewart"].met(4.9, full_fraction=1.0) and not aims["stewart"].met(4.9, full_fraction=0.95)
    assert not aims["stewart"].met(5.1, full_fraction=1.0)
    assert aims["stewart"].score(2.5, full_fraction=1.0) == pytest.approx(2.0)
    assert aims["stewart"].score(10.0, full_fraction=0.0) == 0.0  # drops the platform: no credit for its RMS
    assert aims["humanoid_walk"].score(0.15) == pytest.approx(0.5)
    assert aims["mobilenav"].met(None) is None and aims["mobilenav"].score(float("nan")) is None


def test_cells_from_the_result_files_without_measuring():
    bench = _benchmark()
    cell = bench.cell("stewart", "dqn", episodes=None)  # the branching row: its seeds from matrix_train.json
    assert cell["reported"]["file"] == "stewart_agents.json" and cell["training_seeds"] == 3
    runs = cell["seed_runs"]
    assert len(runs["full_fractions"]) == 3 and runs["file"] == "matrix_train.json"
    # a seed whose policy dropped the platform in some episode fails the aim over seeds, whatever its RMS
    assert runs["mean"] <= cell["aim"] and min(runs["full_fractions"]) < 1.0 and cell["met_over_seeds"] is False
    walk = bench.cell("humanoid_walk", "ppo", episodes=None)
    assert walk["training_seeds"] == 3 and len(walk["seed_runs"]["figures"]) == 3
    assert bench.cell("humanoid_walk", "dqn", episodes=None)["not_asked"]
    walk_sil = bench.cell("humanoid_walk", "ppo_sil", episodes=None)  # its seeds come from matrix_train.json
    assert walk_sil["training_seeds"] == 3 and walk_sil["seed_runs"]["file"] == "matrix_train.json"


def test_each_seed_s_kept_policy_is_judged_apart_from_the_final_policies():
    bench = _benchmark()
    walk = bench.cell("humanoid_walk", "sac", episodes=None)
    kept = json.loads((ROOT / "benchmarks" / "results" / "kept_per_seed_humanoid_sac_walk.json").read_text())
    runs = walk["kept_seed_runs"]
    assert runs["seeds"] == [0, 1, 2] and runs["figures"] == [v["held_out_figure"] for v in kept["seeds_kept"].values()]
    assert runs["mean"] >= walk["aim"] and walk["met_over_kept_seeds"] is True  # each seed's kept policy walks
    assert walk["met_over_seeds"] is False  # their final policies do not, on the mean
    # the kept seed's figure in the file is the shipped checkpoint's, measured the matrix's way
    shipped = json.loads(SHIPPED.read_text())["cells"]["humanoid_walk/sac"]
    assert runs["figures"][shipped["training_seed"]] == pytest.approx(shipped["figure"])
    close = {"aim": 0.95, "higher_is_better": True, "kept_seed_runs": {"mean": 0.947}}
    assert not bench._mean_meets(close, "kept_seed_runs")  # 0.947 rounds to 0.95 but does not meet it
    dropped = {"aim": 5.0, "higher_is_better": False, "kept_seed_runs": {"mean": 1.0, "full_fractions": [1.0, 0.9]}}
    assert not bench._mean_meets(dropped, "kept_seed_runs")  # a kept Stewart policy that dropped the platform
    assert "kept_seed_runs" not in bench.cell("stewart", "ppo", episodes=None)  # measured only where a file says


def test_shipped_matrix_is_complete_and_drawn():
    result = json.loads(SHIPPED.read_text())
    assert result["budget"]["measured"] and result["budget"]["episodes"] >= 20
    assert set(result["cells"]) == {f"{c}/{a}" for c in result["aims"] for a in ALGOS}
    for key, cell in result["cells"].items():
        if "missing" not in cell:
            assert cell["episodes"] == result["budget"]["episodes"], key
            assert cell["met"] == (cell["score"] >= 1.0 and (cell["full_fraction"] in (None, 1.0))), key
    grid = score_grid(result)
    assert grid.shape == (5, 5) and np.isnan(grid).sum() == sum("missing" in c for c in result["cells"].values())
    rows = matrix_rows(result)
    assert len(rows) == 25 and {r["met"] for r in rows} <= {"yes", "no", "-"}
    import matplotlib

    matplotlib.use("Agg")
    fig = plot_matrix(result)
    assert len(fig.axes[0].texts) == 25


def test_a_policy_kept_along_training_shows_the_run_its_wall_clock_covers():
    kept = {"training_steps": 60_000, "run_steps": 300_000}
    assert steps_text(kept, 1e3, "k") == "60k of 300k" and steps_text(kept) == "60,000 of 300,000"
    assert steps_text({"training_steps": 50_000}, 1e3, "k") == "50k"


def test_a_walking_square_says_how_long_the_robot_stayed_up_when_it_fell():
    cell = {"figure": 0.31, "measured": {"mean_seconds": 4.0}}
    assert figure_text(cell, " m/s") == "0.31 m/s, up 4.0 s"  # the speed figure alone would hide the falls
    assert figure_text({"figure": 0.65, "measured": {"mean_seconds": 10.0}}, " m/s") == "0.65 m/s"
    assert figure_text({"figure": 0.97}, "") == "97%"


def test_episode_frames_takes_reset_options_and_a_step_limit():
    env = gym.make("course_lib/MobileNav-v0", render_mode="rgb_array")
    frames, info = episode_frames(
        lambda obs: np.zeros(2, np.float32),
        env,
        seed=3,
        options={"map_set": "test", "map_index": 7},
        every=1,
        max_steps=5,
    )
    assert len(frames) == 6  # the first frame, then one per step until the limit
    env.reset(seed=3, options={"map_set": "test", "map_index": 7})
    assert np.array_equal(frames[0], env.render())
    env.reset(seed=3)
    assert not np.array_equal(frames[0], env.render())  # a training map, not the held-out one


def test_cells_option_rebuilds_only_the_named_cells(tmp_path, monkeypatch):
    bench = _benchmark()
    with pytest.raises(SystemExit):
        bench.main(["--cells", "underwater/a2c"])
    monkeypatch.setenv("COURSE_RESULTS_DIR", str(tmp_path))
    assert bench.main(["--cells", "stewart/dqn"]) == 0  # from the result files: no measuring
    shipped, rebuilt = json.loads(SHIPPED.read_text())["cells"], json.loads((tmp_path / "matrix.json").read_text())
    assert set(rebuilt["cells"]) == set(shipped)
    assert all(rebuilt["cells"][k] == shipped[k] for k in shipped if k != "stewart/dqn")
    assert rebuilt["cells"]["stewart/dqn"]["figure_from"] == "reported in stewart_agents.json"
