"""One algorithm on every robot: its shipped checkpoints measured live and shown acting.

The matrix (``benchmarks/matrix.py``, ``benchmarks/results/matrix.json``) measures every shipped
checkpoint on 100 held-out episodes. Each algorithm chapter (04 to 08) measures the same
checkpoints of its algorithm again, on a few episodes, with the same protocol (:func:`measure_cell`,
which the matrix benchmark calls too), puts the live figure beside the matrix's, and shows each
policy acting: an animation for the 2-D robots, a meshcat page for the MuJoCo ones::

    from course_lib.analysis.every_robot import show_every_robot
    rows = show_every_robot("sac", episodes=course_lib.budget(full=10, quick=1))

The columns (which robot, which task, which figure, which aim) are those of ``matrix.json``;
a column whose cell has no checkpoint of the algorithm is left out.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from course_lib import experiments
from course_lib.experiments import Experiment
from course_lib.experiments.protocol import TEST_SEED, VALIDATION_SEED, WALK_COMMAND, measure

EVAL_SEED = TEST_SEED  # the held-out seeds of the course: episode i from seed 1000 + i (validation: from 5000)
STEWART_MAX_STEPS = 1000  # a full-length Stewart episode: 10 s at 100 Hz
TWO_D = ("underwater", "mobilenav")  # drawn by course_lib.viz.animation; the others by meshcat


def measured_env(column: str, exp: Experiment, **overrides: Any) -> gym.Env:
    """The env that ``column`` of the matrix is measured on: the one of the row's protocol
    (``exp.evaluation.make_env``: standing under the evaluation pushes, 100 N where the row trains
    under 120 N; walking without the helping hand that training uses)."""
    _check_column(column)
    return exp.evaluation.make_env(exp, **overrides)


def _check_column(column: str) -> None:
    if column not in ("underwater", "mobilenav", "stewart", "humanoid_stand", "humanoid_walk"):
        raise ValueError(f"unknown matrix column {column!r}")


def measure_cell(column: str, exp: Experiment, episodes: int, seed: int = EVAL_SEED, checkpoint: Any = None) -> dict:
    """The figure of ``column`` (a key of ``matrix.json``'s ``aims``) for ``exp``'s shipped checkpoint
    (or ``checkpoint``, e.g. a training seed's ``policy.pt``) on ``episodes`` episodes from ``seed``
    (held out: 1000), by the row's own protocol (:func:`course_lib.experiments.protocol.measure`):
    the success rate (underwater, mobile robot), the RMS position error in mm and the share of
    full-length episodes (Stewart), the share still standing after 10 s of pushes, or the mean
    forward speed over 10 s and the share of episodes upright all the way (walking)."""
    _check_column(column)
    if isinstance(episodes, bool) or not isinstance(episodes, (int, np.integer)) or episodes < 1:
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    split = "validation" if seed >= VALIDATION_SEED else "test"
    out = measure(exp, checkpoint or exp.checkpoint, int(episodes), split=split, seed=seed)
    out["via"] = "course_lib.experiments.protocol.measure (the row's protocol)"
    return out


def cells_of(algo: str, result: dict) -> list[tuple[str, Experiment, dict]]:
    """``(column, experiment, cell)`` for every column of ``result`` (the dict of ``matrix.json``)
    where ``algo`` has a checkpoint, in the file's column order."""
    columns = result["aims"]
    if not any(key.endswith(f"/{algo}") for key in result["cells"]):
        raise ValueError(f"matrix.json has no cells of algorithm {algo!r}")
    out = []
    for column, aim in columns.items():
        cell = result["cells"].get(f"{column}/{algo}")
        if cell is None or "missing" in cell:
            continue
        out.append((column, experiments.get(aim["robot"], algo, aim["task"]), cell))
    return out


def every_robot(algo: str, episodes: int, result: dict | None = None) -> list[dict]:
    """One row per robot (and humanoid task) with a checkpoint of ``algo``: the figure measured here
    on ``episodes`` held-out episodes beside the one of ``matrix.json`` (on its 100), the aim, and
    whether the matrix's figure meets it. ``result`` defaults to the shipped ``matrix.json``."""
    from course_lib.viz.matrix import aim_label, figure_text

    result = _matrix() if result is None else result
    rows = []
    for column, exp, cell in cells_of(algo, result):
        aim = result["aims"][column]
        live = measure_cell(column, exp, episodes)
        rows.append(
            {
                "robot": aim["label"].replace("\n", " "),
                f"here ({episodes} episodes)": figure_text(live, aim["unit"]),
                f"matrix.json ({cell.get('episodes', '?')} episodes)": figure_text(cell, aim["unit"]),
                "aim": aim_label(aim),
                "met (matrix)": "yes" if cell["met"] else "no",
                "trained (steps)": f"{cell['training_steps']:,}",
            }
        )
    return rows


def show_acting(column: str, exp: Experiment, frames: int = 40, max_steps: int | None = None) -> Any:
    """``exp``'s shipped checkpoint playing episode 0 of the held-out seeds, as an IPython object
    to display: a 2-D robot as an animation (``frames`` frames of at most ``max_steps`` steps), a
    MuJoCo robot as a meshcat page (one frame every 4 steps of at most ``max_steps``)."""
    from course_lib.agents import load_policy

    options = exp.eval_options(0) if callable(exp.eval_options) else exp.eval_options
    if column in TWO_D:
        from IPython.display import HTML

        from course_lib.viz.animation import animate, episode_frames

        env = measured_env(column, exp, render_mode="rgb_array")
        try:
            policy = load_policy(exp.checkpoint, env)
            pictures, _ = episode_frames(
                policy, env, seed=EVAL_SEED, max_frames=frames, options=options, max_steps=max_steps
            )
        finally:
            env.close()
        return HTML(animate(pictures).to_jshtml())
    from course_lib.viz.meshcat_scene import record_episode, stewart_scene, travelling_scene

    env = measured_env(column, exp)
    try:
        policy = load_policy(exp.checkpoint, env)
        if column == "humanoid_walk":
            options = {**(options or {}), "command": WALK_COMMAND}
        episode = record_episode(env, policy, seed=EVAL_SEED, options=options, max_steps=max_steps, every=4)
        if column == "stewart":
            return stewart_scene(env, episode["qpos"]).show(height=340)
        return travelling_scene(env, episode["qpos"]).show(height=340)  # the humanoid, standing or walking
    finally:
        env.close()


def show_every_robot(
    algo: str, episodes: int, frames: int = 40, max_steps: int | None = None, result: dict | None = None
) -> list[dict]:
    """The table of :func:`every_robot`, the columns without a checkpoint of ``algo`` and why (from
    ``matrix.json``), then each checkpoint acting (:func:`show_acting`), in a notebook. Returns the
    table's rows."""
    from IPython.display import Markdown, display

    from course_lib.results import show_table

    result = _matrix() if result is None else result
    rows = every_robot(algo, episodes, result)
    show_table(rows)
    for column, aim in result["aims"].items():
        cell = result["cells"].get(f"{column}/{algo}", {})
        if "missing" in cell:
            print(f"{aim['label'].replace(chr(10), ' ')}: no checkpoint ({cell['missing']})")
    for (column, exp, _), row in zip(cells_of(algo, result), rows, strict=True):
        display(Markdown(f"**{row['robot']}**: `{exp.checkpoint.name}`, held-out seed {EVAL_SEED}"))
        display(show_acting(column, exp, frames=frames, max_steps=max_steps))
    return rows


def _matrix() -> dict:
    from course_lib.results import load_result

    result = load_result("matrix")
    if result is None:
        raise FileNotFoundError("benchmarks/results/matrix.json is missing: run python benchmarks/matrix.py --measure")
    return result
