"""benchmarks/training_curves.py: a run's training episodes binned by step, from its checkpoint."""

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from training_curves import binned  # noqa: E402


def test_episodes_fall_into_the_bin_of_the_step_they_ended_at():
    log = {"episodes": {"step": [10, 20, 120, 250], "return": [1.0, 3.0, 5.0, 7.0], "length": [10, 10, 100, 130],
                        "success": [False, True, None, True]}}  # fmt: skip
    bins = binned(log, 100, 300)
    assert [b["steps"] for b in bins] == [[0, 100], [100, 200], [200, 300]]
    assert [b["episodes"] for b in bins] == [2, 1, 1]
    assert bins[0]["mean_return"] == 2.0 and bins[0]["success_rate"] == 0.5
    assert bins[1]["success_rate"] is None  # the env said nothing of success
    empty = binned({"episodes": {"step": [], "return": [], "length": [], "success": []}}, 100, 100)
    assert empty == [{"steps": [0, 100], "episodes": 0, "mean_return": None, "mean_length": None, "success_rate": None}]


def test_a_run_is_read_from_its_checkpoint_into_a_result_file(tmp_path):
    from course_lib import experiments

    exp = experiments.get("underwater", "dqn")
    experiments.train(exp, total_steps=2000, run_dir=tmp_path / "run", progress=False)
    env = {**os.environ, "COURSE_RESULTS_DIR": str(tmp_path / "results")}
    args = ["--run", f"DQN={tmp_path / 'run' / 'run.pt'}", "--bin", "1000", "--out", "curves"]
    done = subprocess.run(
        [sys.executable, "benchmarks/training_curves.py", *args], cwd=ROOT, env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr[-2000:]
    run = json.loads((tmp_path / "results" / "curves.json").read_text())["runs"]["DQN"]
    assert run["algo"] == "DQN" and run["steps_trained"] == 2000 and len(run["bins"]) == 2
    assert sum(b["episodes"] for b in run["bins"]) > 0 and (tmp_path / "results" / "curves.png").exists()
    bad = subprocess.run(
        [sys.executable, "benchmarks/training_curves.py", "--run", "nowhere", "--out", "x"],
        cwd=ROOT, env=env, capture_output=True, text=True,
    )  # fmt: skip
    assert bad.returncode == 2 and "LABEL=PATH" in bad.stderr
