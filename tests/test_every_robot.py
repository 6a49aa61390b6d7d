"""course_lib.analysis.every_robot: the chapters' "this algorithm on every robot" sections."""

import matplotlib

matplotlib.use("Agg")

import pytest  # noqa: E402

from course_lib import experiments  # noqa: E402
from course_lib.analysis import every_robot as er  # noqa: E402

AIMS = {
    "underwater": {"robot": "underwater", "task": None, "label": "underwater\n(soft landings)", "unit": "",
                   "aim": 0.95, "higher_is_better": True},
    "humanoid_walk": {"robot": "humanoid", "task": "walk", "label": "humanoid walk", "unit": " m/s", "aim": 0.3,
                      "higher_is_better": True},
}  # fmt: skip
RESULT = {
    "aims": AIMS,
    "cells": {
        "underwater/dqn": {"figure": 0.42, "episodes": 100, "met": False, "training_steps": 5000},
        "humanoid_walk/dqn": {"missing": "not asked", "met": None},
    },
}


def test_cells_of_keeps_the_columns_with_a_checkpoint_in_the_files_order():
    cells = er.cells_of("dqn", RESULT)
    assert [(column, exp.name) for column, exp, _ in cells] == [("underwater", "underwater_dqn")]
    with pytest.raises(ValueError, match="no cells of algorithm 'sac'"):
        er.cells_of("sac", RESULT)


def test_measure_cell_is_the_matrix_protocol_on_the_held_out_seeds():
    exp = experiments.get("underwater", "dqn")
    out = er.measure_cell("underwater", exp, episodes=2)
    direct = experiments.evaluate_checkpoint(exp, episodes=2, seed=1000, progress=False)
    assert out["figure"] == direct.success_rate and out["mean_return"] == direct.mean_return
    assert out["seeds"] == "1000..1001" and out["episodes"] == 2
    other = experiments.get("underwater", "ppo_sil").checkpoint  # a policy of the same env: measured instead
    theirs = er.measure_cell("underwater", exp, episodes=2, checkpoint=other)
    assert (
        theirs["mean_return"] == experiments.evaluate_checkpoint(exp, other, 2, seed=1000, progress=False).mean_return
    )
    assert theirs["mean_return"] != out["mean_return"]  # not the shipped DQN
    with pytest.raises(ValueError, match="unknown matrix column 'moon'"):
        er.measure_cell("moon", exp, episodes=1)
    with pytest.raises(ValueError, match="episodes must be a positive integer"):
        er.measure_cell("underwater", exp, episodes=0)


def test_standing_is_measured_under_the_evaluation_pushes():
    from course_lib.experiments.humanoid import EVAL_PUSHES, TRAIN_PUSHES

    exp = experiments.get("humanoid", "ppo", "stand")
    assert exp.env_kwargs.get("push_force") == TRAIN_PUSHES["push_force"] != EVAL_PUSHES["push_force"]
    env = er.measured_env("humanoid_stand", exp)
    try:
        assert env.unwrapped.config.push_force == EVAL_PUSHES["push_force"]
    finally:
        env.close()


def test_every_robot_puts_the_live_figure_beside_the_files():
    (row,) = er.every_robot("dqn", episodes=1, result=RESULT)
    assert row["robot"] == "underwater (soft landings)"
    assert row["matrix.json (100 episodes)"] == "42%" and row["met (matrix)"] == "no"
    assert row["here (1 episodes)"] in ("0%", "100%") and row["aim"] == ">= 95%" and row["trained (steps)"] == "5,000"


def test_show_acting_draws_a_2d_robot_as_an_animation():
    html = er.show_acting("underwater", experiments.get("underwater", "dqn"), frames=3, max_steps=10)
    assert "<img" in html.data or "animation" in html.data.lower()


def test_show_acting_draws_a_mujoco_robot_as_a_meshcat_page():
    page = er.show_acting("stewart", experiments.get("stewart", "sac"), max_steps=8)
    assert "<iframe" in page.data and "srcdoc" in page.data
