"""The command line: training never touches the shipped checkpoints; bad names are one-line errors."""

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from course_lib.experiments import CHECKPOINT_DIR

ROOT = Path(__file__).resolve().parents[1]


def cli(*args, cwd=None, timeout=300):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    env.pop("COURSE_RUNS_DIR", None)
    return subprocess.run(
        [sys.executable, "-m", "course_lib", *args], capture_output=True, text=True, timeout=timeout, cwd=cwd, env=env
    )


def hashes(folder: Path) -> dict:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir()) if p.is_file()}


def test_train_leaves_the_shipped_checkpoints_untouched(tmp_path):
    before = hashes(CHECKPOINT_DIR)
    out = cli("train", "--robot", "underwater", "--algo", "ppo", "--steps", "100", "--out", str(tmp_path / "run"))
    assert out.returncode == 0, out.stderr
    assert hashes(CHECKPOINT_DIR) == before
    record = json.loads((tmp_path / "run" / "policy.json").read_text())
    assert record["requested_steps"] == 100 and record["total_steps"] > 100  # PPO finishes its rollouts
    assert f"for {record['total_steps']:,} steps (asked for 100" in out.stdout
    assert str(tmp_path / "run" / "policy.pt") in out.stdout and "promote --robot underwater --algo ppo" in out.stdout


def test_train_defaults_to_runs_under_the_cwd(tmp_path):
    before = hashes(CHECKPOINT_DIR)
    out = cli("train", "--robot", "underwater", "--algo", "dqn", "--steps", "200", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    files = {p.name for p in (tmp_path / "runs" / "underwater_dqn").iterdir()}
    assert files == {"run.pt", "policy.pt", "policy.json", "best.pt", "best.json"}  # best.pt: kept on validation
    assert "kept " in out.stdout and "validation episodes (seeds 5000.." in out.stdout
    assert hashes(CHECKPOINT_DIR) == before
    assert "for 200 steps in" in out.stdout and "asked for" not in out.stdout  # DQN stops at the budget


@pytest.mark.parametrize(
    "args, message",
    [
        (
            ["--robot", "submarine", "--algo", "ppo"],
            "unknown robot 'submarine'; known robots: humanoid, mobilenav, stewart, underwater",
        ),
        (["--robot", "underwater", "--algo", "nope"], "unknown algorithm 'nope'; known: "),
        (
            ["--robot", "humanoid", "--algo", "ppo", "--task", "fly"],
            "unknown task 'fly' for humanoid ppo; known tasks: 'stand'",
        ),
        (["--robot", "underwater", "--algo", "ppo", "--task", "stand"], "known tasks: none (leave out --task)"),
    ],
)
@pytest.mark.parametrize("command", ["train", "evaluate", "promote"])
def test_unknown_names_are_one_line_errors(command, args, message):
    out = cli(command, *args, timeout=60)
    assert out.returncode == 2
    assert message in out.stderr and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "flag, value, message",
    [
        ("--seed", "-1", "out of range"),
        ("--seed", "a", "'a' is not a whole number"),
        ("--seed", str(2**70), "out of range"),
        ("--steps", "0", "0 is not positive"),
        ("--steps", "1.5", "'1.5' is not a whole number"),
    ],
)
def test_bad_numbers_are_usage_errors(flag, value, message):
    out = cli("train", "--robot", "underwater", "--algo", "ppo", flag, value, timeout=60)
    assert out.returncode == 2 and message in out.stderr and "Traceback" not in out.stderr


def test_promote_without_a_run_says_how_to_make_one(tmp_path):
    out = cli("promote", "--robot", "underwater", "--algo", "ppo", "--run-dir", str(tmp_path / "none"), timeout=60)
    assert out.returncode == 1 and "train the run first" in out.stderr and "Traceback" not in out.stderr


def test_evaluate_prints_the_row_s_own_figure_by_its_protocol(tmp_path):
    out = cli("evaluate", "--robot", "stewart", "--algo", "ppo", "--episodes", "1", cwd=tmp_path, timeout=300)
    assert out.returncode == 0, out.stderr
    line = [row for row in out.stdout.splitlines() if row.startswith("stewart_ppo: rms_position_mm")]
    assert line and "full_fraction 1.00" in line[0] and "every episode full length: met" in line[0]
