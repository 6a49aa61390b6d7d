"""The robot x algorithm matrix: one tuned experiment per cell, trained and evaluated the same way.

An :class:`Experiment` names a robot, an algorithm (and a task, for the humanoid), the env
(with any wrappers, e.g. action discretisation for DQN), the agent config and the training
budget. The package holds the rows only: each robot's module, named as the robot
(``underwater.py``, ``mobilenav.py``, ``stewart.py``, ``humanoid.py``: the robots of
``course_lib.envs.ROBOTS``), registers its rows, with an algorithm of
``course_lib.agents.registry``. The shell and the notebooks use them alike::

    from course_lib import experiments
    exp = experiments.get("underwater", "ppo")
    agent, record = experiments.train(exp)                 # progress bar, periodic checkpoints
    result = experiments.evaluate_checkpoint(exp, episodes=20)

or ``python -m course_lib train --robot underwater --algo ppo``.

Training never writes to the course's files. A run lives in its own folder, ``runs/<name>/``
(relative to where training runs, or under ``$COURSE_RUNS_DIR``; not committed), or one the
user names: ``run.pt`` (the full, resumable checkpoint: networks, optimisers, replay memory),
``policy.pt`` (the small policy-only export that ``load_policy`` reads) and ``policy.json``
(the record of the run: machine, budget, steps trained, seed, wall-clock). The shipped
``course_lib/checkpoints/<robot>_<algo>[_<task>].pt`` that the notebooks load changes only
through :func:`promote`, an explicit step (``python -m course_lib promote ...``).
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import os
import shutil
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

import course_lib  # noqa: F401  (registers the environments)
from course_lib.agents import Agent, AgentConfig, DQNConfig
from course_lib.agents import registry as algorithms
from course_lib.envs import ROBOTS
from course_lib.experiments.best import BEST_FILE, KeepBest
from course_lib.experiments.protocol import Protocol
from course_lib.records import code_version, machine, write_record

if TYPE_CHECKING:
    from course_lib.evaluate import EvalResult

CHECKPOINT_DIR = Path(__file__).resolve().parents[1] / "checkpoints"
RUNS_DIR = Path("runs")  # training runs, relative to where training runs (unless $COURSE_RUNS_DIR is set)
RUN_FILE, POLICY_FILE = "run.pt", "policy.pt"  # inside a run folder, beside POLICY_FILE's .json record
SNAPSHOT_DIR = "snapshots"  # inside a run folder: step<N>.pt, the policy at each periodic checkpoint (keep_snapshots)


@dataclasses.dataclass
class Experiment:
    robot: str  # a robot of course_lib.envs.ROBOTS: "underwater", "mobilenav", "stewart", "humanoid"
    algo: str  # an algorithm of course_lib.agents.registry: "dqn", "ppo", "ppo_sil", "sac", "td3"
    env_id: str
    config: AgentConfig  # an agent config instance (PPOConfig, SACConfig, ...)
    total_steps: int  # the full training budget of the benchmark
    task: str | None = None  # e.g. "stand" / "walk" for the humanoid
    env_kwargs: dict = dataclasses.field(default_factory=dict)
    # Applied in order to the made env: wrapper classes of course_lib.envs.wrappers (or partials of them, or
    # functions that return them), never lambdas, so that a checkpoint records them and policy.make_env() rebuilds them.
    wrappers: tuple[Callable[[gym.Env], gym.Env], ...] = ()
    # How its policies are judged (figure, evaluation env, test and validation episodes, aims): one
    # protocol for train's kept policy, `evaluate`, the matrix and the chapters. None: mean return.
    protocol: Protocol | None = None
    # Steps between train's periodic checkpoints (and its validation rounds, at most protocol.validations of
    # them); None: a tenth of the budget. A row that needs its kept policy chosen more often says so here.
    checkpoint_every: int | None = None
    notes: str = ""  # at most two lines: what the settings are for, and the result file of the record

    @property
    def evaluation(self) -> Protocol:
        """The row's protocol (the default, mean return on the row's env, where it names none)."""
        return self.protocol if self.protocol is not None else Protocol()

    @property
    def eval_options(self) -> Callable[[int], dict] | dict | None:
        """The reset options of the held-out episodes (the protocol's ``test_options``)."""
        return self.evaluation.test_options

    @property
    def name(self) -> str:
        return "_".join(p for p in (self.robot, self.algo, self.task) if p)

    def make_env(self, **overrides: Any) -> gym.Env:
        env = gym.make(self.env_id, **{**self.env_kwargs, **overrides})
        for wrap in self.wrappers:
            env = wrap(env)
        return env

    def agent_class(self) -> type[Agent]:
        return algorithms.agent_class(self.algo)

    @property
    def checkpoint(self) -> Path:
        """The policy-only file the notebooks load."""
        return CHECKPOINT_DIR / f"{self.name}.pt"

    @property
    def run_dir(self) -> Path:
        """Where ``train`` keeps this row's run by default: ``runs/<name>`` (or under ``$COURSE_RUNS_DIR``)."""
        return runs_dir() / self.name

    @property
    def run_checkpoint(self) -> Path:
        """The full, resumable checkpoint of the default run."""
        return self.run_dir / RUN_FILE


def discretised_dqn_config(**overrides: Any) -> DQNConfig:
    """The DQN settings of the continuous robots seen through a discretisation (the Stewart platform,
    the standing humanoid): Double DQN, lr 1e-3, batch 64, a gradient step every 4 env steps, a hard
    target copy every 1000, epsilon 1 -> 0.04 over 30% of training, [256, 256]."""
    base = dict(
        seed=0,
        learning_rate=1e-3,
        buffer_size=100_000,
        batch_size=64,
        learning_starts=1000,
        train_freq=4,
        gradient_steps=1,
        target_update_interval=1000,
        double_dqn=True,
        exploration_fraction=0.3,
        hidden=(256, 256),
        torch_threads=1,
    )
    return DQNConfig(**{**base, **overrides})


def runs_dir() -> Path:
    """The folder that holds training runs: ``$COURSE_RUNS_DIR`` if set, else ``runs/`` under the cwd."""
    return Path(os.environ.get("COURSE_RUNS_DIR") or RUNS_DIR)


_REGISTRY: dict[str, Experiment] = {}
_loaded = False


def register(experiment: Experiment) -> Experiment:
    """Add a row to the matrix: its algorithm must be one of ``course_lib.agents.registry``, and a
    row of a course robot (``course_lib.envs.ROBOTS``) must use one of that robot's envs. (A row of
    your own robot, e.g. ``robot="cartpole"`` on ``CartPole-v1``, registers too; the course's rows
    are the modules named in ``ROBOTS``.)"""
    algorithms.get(experiment.algo)  # a ValueError naming the known algorithms
    if experiment.robot in ROBOTS and experiment.env_id not in ROBOTS[experiment.robot]:
        raise ValueError(
            f"{experiment.name}: env {experiment.env_id!r} is not one of robot {experiment.robot!r}'s "
            f"({', '.join(ROBOTS[experiment.robot])})"
        )
    _REGISTRY[experiment.name] = experiment
    return experiment


def _load_all() -> None:
    """Import every robot's module of rows (``course_lib/experiments/<robot>.py``); a robot
    without one is an error, not a silent gap in the matrix."""
    global _loaded
    if not _loaded:
        for robot in ROBOTS:
            try:
                importlib.import_module(f"course_lib.experiments.{robot}")
            except ModuleNotFoundError as err:
                if err.name != f"course_lib.experiments.{robot}":
                    raise
                raise ModuleNotFoundError(
                    f"robot {robot!r} (course_lib.envs.ROBOTS) has no experiment rows: write "
                    f"course_lib/experiments/{robot}.py",
                    name=err.name,
                ) from None
        _loaded = True


def all_experiments() -> list[Experiment]:
    _load_all()
    return list(_REGISTRY.values())


def rows(robot: str, task: str | None = None) -> list[Experiment]:
    """The rows of ``robot`` with ``task`` (None: the rows without one), in the order registered,
    e.g. ``[e.algo for e in rows("stewart")]`` -> sac, td3, ppo, ppo_sil, dqn."""
    return [e for e in all_experiments() if e.robot == robot and e.task == task]


def get(robot: str, algo: str, task: str | None = None) -> Experiment:
    """The tuned row of ``robot`` x ``algo`` (x ``task``), or, for a registered algorithm that the robot
    has no row for, its default row (:func:`default_row`)."""
    _load_all()
    name = "_".join(p for p in (robot, algo, task) if p)
    if name in _REGISTRY:
        return _REGISTRY[name]
    if algo in algorithms.ALGORITHMS and rows(robot, task):
        return default_row(robot, algo, task)
    known = ", ".join(sorted(_REGISTRY)) or "none yet"
    raise ValueError(f"no experiment {name!r}; known: {known}")


def default_row(robot: str, algo: str, task: str | None = None) -> Experiment:
    """A row for any registered algorithm on any robot, before anyone tunes one: the algorithm's default
    config (seed 0, one torch thread) on the env, budget and protocol of the robot's row for ``task``
    whose config the algorithm's config extends (A2C's extends PPO's), else of the robot's first row.
    A tuned row, registered in ``course_lib/experiments/<robot>.py``, replaces it."""
    template_rows = rows(robot, task)
    if not template_rows:
        raise ValueError(f"robot {robot!r} has no rows for task {task!r} to take a default row's env from")
    config_class = algorithms.config_class(algo)
    related = [
        r for r in template_rows if isinstance(r.config, type(r.config)) and issubclass(config_class, type(r.config))
    ]
    template = (related or template_rows)[0]
    config = config_class(seed=0, torch_threads=1)
    return dataclasses.replace(
        template,
        algo=algo,
        config=config,
        notes=f"default row: {algorithms.get(algo).label}'s default settings on the env of {template.name}",
    )


def export_policy(full_checkpoint: os.PathLike, out: os.PathLike) -> Path:
    """Copy a training checkpoint without its resumable state: the actor, normaliser, spaces,
    config and training log, all that ``load_policy`` and the plots need (a few hundred kB)."""
    from course_lib.agents.checkpoint import read_checkpoint, write_checkpoint

    data = read_checkpoint(full_checkpoint)
    data["state"] = None
    write_checkpoint(data, out)
    return Path(out)


def snapshot_policy(agent: Any, run_dir: os.PathLike) -> Path | None:
    """Called after a training iteration: if the agent has just written its periodic checkpoint,
    keep its policy of that step as ``run_dir/snapshots/step<N>.pt`` (see ``train``'s
    ``keep_snapshots``). Returns the file written, or None."""
    last = agent.last_checkpoint
    if last is None or last[1] != agent.step:  # no checkpoint at this very step: the weights have moved on
        return None
    path = Path(run_dir) / SNAPSHOT_DIR / f"step{agent.step}.pt"
    if path.exists():
        return None
    path.parent.mkdir(parents=True, exist_ok=True)
    agent.save_policy(path)
    return path


def default_checkpoint_every(steps: int) -> int:
    """The steps between a run's checkpoints (and snapshots) when none are asked for: a tenth of the run."""
    return max(int(steps) // 10, 1)


def train(
    exp: Experiment,
    total_steps: int | None = None,
    seed: int | None = None,
    run_dir: os.PathLike | None = None,
    checkpoint_every: int | None = None,
    resume: bool = False,
    progress: bool = True,
    callback: Any = None,
    keep_snapshots: bool = False,
    keep_best: bool = True,
) -> tuple:
    """Train ``exp`` (its full budget unless ``total_steps`` is given) in the folder ``run_dir``
    (default ``runs/<name>``, see :func:`runs_dir`). Returns ``(agent, record)``.

    ``keep_best`` (the default): at every periodic checkpoint and at the end, judge the policy on
    the row's validation episodes (its protocol's, never the held-out ones) and keep the best as
    ``run_dir/best.pt`` with its record ``best.json`` (:mod:`course_lib.experiments.best`): a round at
    checkpoints at least ``total_steps / protocol.validations`` apart (10 rounds by default, a
    checkpoint every tenth of the run) and one for the final policy. ``record["best"]`` says which
    step was kept.

    ``keep_snapshots``: at every periodic checkpoint, also write the policy as it is then to
    ``run_dir/snapshots/step<N>.pt`` (policy-only, small), so that a kept policy can be chosen
    along training on validation episodes afterwards (``benchmarks/promote_on_validation.py
    --along``): an off-policy agent's last policy is often not its best.

    The full checkpoint ``run_dir/run.pt`` is saved every ``checkpoint_every`` steps (default: the
    row's ``checkpoint_every``, else a tenth of the budget) and at the end, so an interrupted run continues with ``resume=True``;
    the policy-only ``run_dir/policy.pt`` and its record ``run_dir/policy.json`` are written at
    the end. The record's ``total_steps`` is the steps actually trained (an agent finishes its
    last rollout, so it may exceed ``requested_steps``). The course's shipped checkpoint is
    left alone: :func:`promote` copies a finished run there.
    """
    steps = exp.total_steps if total_steps is None else total_steps
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise ValueError(f"total_steps must be a positive integer, got {steps!r}")
    steps = int(steps)
    config = exp.config if seed is None else dataclasses.replace(exp.config, seed=seed)
    folder = Path(run_dir) if run_dir is not None else exp.run_dir
    if _inside(folder, CHECKPOINT_DIR):
        raise ValueError(
            f"run_dir {str(folder)!r} is inside the course's checkpoints ({CHECKPOINT_DIR}); train "
            "elsewhere and use experiments.promote to replace a shipped checkpoint"
        )
    folder.mkdir(parents=True, exist_ok=True)
    run_path, policy_path = folder / RUN_FILE, folder / POLICY_FILE
    code = code_version()  # at the start: the code that trains, even if the tree changes meanwhile
    agent = exp.agent_class()(exp.make_env, config)
    if resume and not run_path.exists():  # say so: a typo in --out must not pass for a resumed run
        warnings.warn(f"resume=True but {run_path} does not exist: training {exp.name} from scratch", stacklevel=2)
    earlier, resumed = None, resume and run_path.exists()
    if resumed:
        # Load here rather than in learn(): a curriculum counted by the env copies (ProgressCurriculum)
        # must continue where the run stopped, not start over with the helping hand at full force.
        agent.load_state(run_path)
        _resume_curricula(agent)
        earlier = _earlier_training(policy_path, agent.step)
    start = time.perf_counter()
    every = checkpoint_every or exp.checkpoint_every or default_checkpoint_every(steps)
    # validation rounds at checkpoints (so that a resumed run's rounds match its run.pt), at most the protocol's count
    rounds_every = max(every, steps // exp.evaluation.validations)
    best = KeepBest(exp, folder, rounds_every, start_step=agent.step if resumed else 0) if keep_best else None

    def on_iteration(a: Any) -> Any:
        if keep_snapshots:
            snapshot_policy(a, folder)
        if best is not None:
            best(a)
        return None if callback is None else callback(a)

    log = agent.learn(steps, callback=on_iteration, checkpoint=run_path, checkpoint_every=every, progress=progress)
    export_policy(run_path, policy_path)
    record = {
        "experiment": exp.name,
        "env_id": exp.env_id,
        "env_kwargs": exp.env_kwargs,
        "algo": exp.algo,
        "task": exp.task,
        "wrappers": agent.env_record()["wrappers"],
        "total_steps": int(agent.step),
        "requested_steps": steps,
        "seed": config.seed,
        "wall_clock_s": time.perf_counter() - start + (earlier["wall_clock_s"] if earlier else 0.0),
        "episodes": len(log),
        "final_recent_return": float(log.recent_return()) if len(log) else None,
        "machine": machine(),
        "code_version": code,
        "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "notes": exp.notes,
    }
    if resumed:
        # a resumed run's wall-clock is the whole run's where the earlier part's record says how long it took
        record["resumed_from"] = earlier or "an interrupted run: wall_clock_s counts the resumed part only"
    if best is not None:
        kept = best.finish(agent, record)
        record["best"] = {"file": BEST_FILE, "kept_at_step": kept["kept_at_step"], **kept["validation"]}
    write_record(policy_path, record)
    return agent, record


def _earlier_training(policy_record: Path, step: int) -> dict | None:
    """What the record of the run being resumed says of it (its steps, wall-clock, date and the code
    that trained it), if that record belongs to the very checkpoint resumed from (the same step);
    None where it does not."""
    path = policy_record.with_suffix(".json")
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if record.get("total_steps") != step or not isinstance(record.get("wall_clock_s"), (int, float)):
        return None
    return {
        "steps": step,
        "wall_clock_s": float(record["wall_clock_s"]),
        "date": record.get("date"),
        "code_version": record.get("code_version"),  # the resumed part's is the record's own
    }


def promote(exp: Experiment, run_dir: os.PathLike | None = None, policy: str = POLICY_FILE) -> Path:
    """Make a finished run the course's checkpoint of ``exp``: copy ``run_dir/policy.pt`` (or
    ``policy="best.pt"``, the run's policy kept on validation) and its record to ``exp.checkpoint``
    (``course_lib/checkpoints/<name>.pt`` and ``.json``).

    The only way the shipped checkpoints change. The old record is replaced, not merged, and
    what was replaced is printed (its steps, seed and date). Returns the new checkpoint's path.
    """
    from course_lib.agents.checkpoint import read_checkpoint

    folder = Path(run_dir) if run_dir is not None else exp.run_dir
    if policy not in (POLICY_FILE, BEST_FILE):
        raise ValueError(f"policy must be {POLICY_FILE!r} (the final one) or {BEST_FILE!r} (kept on validation)")
    source, record_file = folder / policy, (folder / policy).with_suffix(".json")
    for f in (source, record_file):
        if not f.exists():
            task = f" --task {exp.task}" if exp.task else ""
            raise FileNotFoundError(
                f"no {f.name} in {folder}: train the run first "
                f"(python -m course_lib train --robot {exp.robot} --algo {exp.algo}{task})"
            )
    data, record = read_checkpoint(source), json.loads(record_file.read_text())
    if data["algo"] != exp.agent_class().algo or record.get("experiment") != exp.name:
        raise ValueError(f"{folder} holds a run of {record.get('experiment')!r} ({data['algo']}), not of {exp.name!r}")
    target = exp.checkpoint
    old = target.with_suffix(".json")
    if old.exists():
        was = json.loads(old.read_text())
        print(
            f"promote: replacing {target.name} ({was.get('total_steps')} steps, seed {was.get('seed')}, "
            f"{was.get('date')}) with {source} ({record.get('total_steps')} steps, seed {record.get('seed')})"
        )
    else:
        print(f"promote: {source} -> {target} (new)")
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".tmp-promote-{target.name}")
    shutil.copyfile(source, tmp)  # a new file: the usual mode (0644 under the default umask)
    os.replace(tmp, target)
    write_record(target, {**record, "promoted_from": str(folder)})
    return target


def _inside(path: Path, folder: Path) -> bool:
    path, folder = path.resolve(), folder.resolve()
    return path == folder or folder in path.parents


def _resume_curricula(agent) -> None:
    """Tell every step-counted curriculum (``Curriculum``, e.g. ProgressCurriculum) in the agent's
    env copies how far the run had got."""
    from course_lib.envs.wrappers import find_curricula

    for env in agent.envs.envs:
        for curriculum in find_curricula(env):
            curriculum.resume_at(agent.step // agent.num_envs)


def evaluate_checkpoint(
    exp: Experiment, checkpoint: os.PathLike | None = None, episodes: int = 20, seed: int = 1000, progress: bool = True
) -> EvalResult:
    """Evaluate a saved policy of ``exp`` on held-out episodes (seeds from 1000) of the env its protocol
    measures it on (``exp.evaluation.make_env``: standing under the evaluation pushes, walking without
    the helping hand), with the protocol's test reset options (the mobile robot's test maps). The
    row's figure itself: :func:`course_lib.experiments.protocol.measure`."""
    from course_lib.agents import load_policy
    from course_lib.evaluate import evaluate

    path = Path(checkpoint) if checkpoint is not None else exp.checkpoint
    if not path.exists():
        names = f"--robot {exp.robot} --algo {exp.algo}" + (f" --task {exp.task}" if exp.task else "")
        raise FileNotFoundError(
            f"no checkpoint at {path}; train it first: python -m course_lib train {names} "
            f"(then evaluate runs/{exp.name}/policy.pt, or make it the course's checkpoint with "
            f"python -m course_lib promote {names})"
        )
    env = exp.evaluation.make_env(exp)
    try:
        policy = load_policy(path, env)
        return evaluate(
            policy, env, episodes=episodes, seed=seed, reset_options=exp.eval_options, progress=progress, name=exp.name
        )
    finally:
        env.close()
