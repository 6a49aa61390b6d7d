"""The two registries (algorithms, robots) checked against each other, the rows and the shipped files."""

from __future__ import annotations

import dataclasses
import importlib
import re
from pathlib import Path

import gymnasium as gym
import pytest

from course_lib import experiments
from course_lib.agents import registry
from course_lib.envs import ENV_IDS, ROBOTS

EXPERIMENTS_DIR = Path(experiments.__file__).parent
# Shipped checkpoints that are not a row of the matrix (none today): name -> why it ships.
EXTRA_CHECKPOINTS: dict[str, str] = {}


def test_every_algorithm_entry_loads_and_matches_its_checkpoint_name():
    for name, entry in registry.ALGORITHMS.items():
        agent, config = registry.agent_class(name), registry.config_class(name)
        assert agent.algo == entry.checkpoint_name, name  # what load_policy looks up
        assert agent.Config is config, name
        assert registry.agent_for_checkpoint(agent.algo) is agent
    known = ", ".join(registry.names())
    with pytest.raises(ValueError, match=f"unknown algorithm 'nope'; known: {known}"):
        registry.get("nope")
    with pytest.raises(ValueError, match="unknown algorithm 'NOPE' in checkpoint"):
        registry.agent_for_checkpoint("NOPE")


def test_every_row_uses_a_registered_algorithm_and_robot():
    rows = experiments.all_experiments()
    assert {e.robot for e in rows} == set(ROBOTS)  # every robot has rows, every row's robot is registered
    for exp in rows:
        assert exp.algo in registry.ALGORITHMS, exp.name
        assert isinstance(exp.config, registry.config_class(exp.algo)), exp.name
        assert exp.agent_class() is registry.agent_class(exp.algo)
        assert (getattr(exp.config, "sil", None) is not None) == (exp.algo == "ppo_sil"), exp.name
        assert exp.env_id in ROBOTS[exp.robot], f"{exp.name}: {exp.env_id} is not a {exp.robot} env"


def test_every_robot_has_its_module_and_registered_envs():
    for robot, env_ids in ROBOTS.items():
        assert (EXPERIMENTS_DIR / f"{robot}.py").exists(), robot
        assert env_ids and all(i in ENV_IDS and i in gym.registry for i in env_ids), robot
    # experiments/ holds the rows: one module per robot, beside the row's evaluation protocol and the
    # kept-policy rule of train (protocol.py, best.py)
    modules = {p.stem for p in EXPERIMENTS_DIR.glob("*.py")} - {"__init__", "protocol", "best"}
    assert modules == set(ROBOTS)


def test_every_shipped_checkpoint_is_a_registered_row_or_a_listed_extra():
    rows = {e.name for e in experiments.all_experiments()}
    shipped = {p.stem for p in experiments.CHECKPOINT_DIR.glob("*.pt")}
    assert shipped, "no shipped checkpoints found"
    assert shipped - rows <= set(EXTRA_CHECKPOINTS), f"checkpoints without a row: {sorted(shipped - rows)}"


def test_a_robot_without_its_module_is_an_error(monkeypatch):
    monkeypatch.setattr(experiments, "ROBOTS", {**ROBOTS, "submarine": ("course_lib/Underwater-v0",)})
    monkeypatch.setattr(experiments, "_loaded", False)
    with pytest.raises(
        ModuleNotFoundError,
        match="robot 'submarine' .* has no experiment rows: write course_lib/experiments/submarine.py",
    ):
        experiments.all_experiments()


def test_a_course_robot_row_must_use_that_robots_env():
    with pytest.raises(ValueError, match="env 'course_lib/Stewart-v0' is not one of robot 'underwater'"):
        experiments.register(
            experiments.Experiment(
                "underwater", "ppo", "course_lib/Stewart-v0", registry.config_class("ppo")(), 10, task="wrong_env"
            )
        )
    assert "underwater_ppo_wrong_env" not in {e.name for e in experiments.all_experiments()}


def test_the_command_line_help_lists_the_registries(capsys):
    cli = importlib.import_module("course_lib.cli")
    with pytest.raises(SystemExit):
        cli.main(["train", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "one of: " + ", ".join(ROBOTS) in text and "one of: " + ", ".join(registry.ALGORITHMS) in text
    assert cli.main(["list"]) == 0
    listed = capsys.readouterr().out
    assert all(f"  {name:10s} {entry.description}" in listed for name, entry in registry.ALGORITHMS.items())
    assert all(f"  {robot:10s} {', '.join(ids)}" in listed for robot, ids in ROBOTS.items())


def test_rows_of_a_robot_come_in_the_order_registered():
    assert [e.algo for e in experiments.rows("stewart")] == ["sac", "td3", "ppo", "ppo_sil", "dqn"]
    assert [e.algo for e in experiments.rows("humanoid", "walk")] == ["ppo", "ppo_sil", "sac", "td3"]
    assert experiments.rows("submarine") == []
    labels = [entry.label for entry in registry.ALGORITHMS.values()]
    assert len(set(labels)) == len(labels) and registry.get("ppo_sil").label == "PPO+SIL"


NOTES_LIMIT = 200  # characters: two lines of a printed row
RESULT_FILE = re.compile(r"[\w./-]+\.json")


def test_every_rows_notes_are_short_and_name_existing_result_files():
    """A row holds settings: its notes say in at most two lines what they are for and name the result
    file that holds the record (benchmarks/results/<file>.json); the history is in docs/history.md."""
    results = Path(__file__).resolve().parents[1] / "benchmarks" / "results"
    for exp in experiments.all_experiments():
        assert exp.notes and len(exp.notes) <= NOTES_LIMIT and "\n" not in exp.notes, (exp.name, len(exp.notes))
        named = RESULT_FILE.findall(exp.notes)
        assert any(n.startswith("benchmarks/results/") for n in named), f"{exp.name}: no result file named"
        for name in named:
            assert (results / Path(name).name).is_file(), f"{exp.name}: {name} does not exist"


def test_the_notes_rule_catches_a_long_note_and_a_missing_file(monkeypatch):
    row = experiments.get("stewart", "ppo")
    long = dataclasses.replace(row, notes="x" * (NOTES_LIMIT + 1) + " benchmarks/results/matrix.json")
    missing = dataclasses.replace(row, notes="Settings. Record: benchmarks/results/no_such_file.json")
    for bad in (long, missing):
        monkeypatch.setattr(experiments, "all_experiments", lambda bad=bad: [bad])
        with pytest.raises(AssertionError):
            test_every_rows_notes_are_short_and_name_existing_result_files()
