"""The robot x algorithm matrix: one tuned experiment per cell, trained and evaluated the same way.

An :class:`Experiment` names a robot, an algorithm (and a task, for the humanoid), the env
(with any wrappers, e.g. action discretisation for DQN), the agent config and the training
budget. Each robot's module (``underwater.py``, ``mobile.py``, ``stewart.py``,
``humanoid.py``) registers its rows; the shell and the notebooks use them alike::

    from course_lib import experiments
    exp = experiments.get("underwater", "ppo")
    agent, record = experiments.train(exp)                 # progress bar, periodic checkpoints
    result = experiments.evaluate_checkpoint(exp, episodes=20)

or ``python -m course_lib train --robot underwater --algo ppo``.

Training keeps its full, resumable checkpoint (networks, optimisers, replay memory) under
``runs/`` (not committed); the small policy-only file that the notebooks load is exported to
``course_lib/checkpoints/<robot>_<algo>[_<task>].pt``, with beside it a ``.json`` record of
the run that made it (machine, budget, seed, wall-clock, evaluation).
"""
from __future__ import annotations

import dataclasses
import importlib
import json
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym

import course_lib  # noqa: F401  (registers the environments)

CHECKPOINT_DIR = Path(__file__).resolve().parents[1] / "checkpoints"
RUNS_DIR = Path("runs")  # full training checkpoints, relative to where training runs
ALGOS = ("dqn", "ppo", "ppo_sil", "sac", "td3")
ROBOT_MODULES = ("underwater", "mobile", "stewart", "humanoid")


@dataclasses.dataclass
class Experiment:
    robot: str  # "underwater", "mobilenav", "stewart", "humanoid"
    algo: str  # one of ALGOS
    env_id: str
    config: object  # an agent config instance (PPOConfig, SACConfig, ...)
    total_steps: int  # the full training budget of the benchmark
    task: str | None = None  # e.g. "stand" / "walk" for the humanoid
    env_kwargs: dict = dataclasses.field(default_factory=dict)
    wrappers: tuple[Callable[[gym.Env], gym.Env], ...] = ()  # applied in order to the made env
    eval_options: Callable[[int], dict] | dict | None = None  # reset options per evaluation episode
    notes: str = ""  # why this config: what was tuned and why

    @property
    def name(self) -> str:
        return "_".join(p for p in (self.robot, self.algo, self.task) if p)

    def make_env(self, **overrides) -> gym.Env:
        env = gym.make(self.env_id, **{**self.env_kwargs, **overrides})
        for wrap in self.wrappers:
            env = wrap(env)
        return env

    def agent_class(self):
        from course_lib import agents

        return {"dqn": agents.DQN, "ppo": agents.PPO, "ppo_sil": agents.PPO, "sac": agents.SAC,
                "td3": agents.TD3}[self.algo]

    @property
    def checkpoint(self) -> Path:
        """The policy-only file the notebooks load."""
        return CHECKPOINT_DIR / f"{self.name}.pt"

    @property
    def run_checkpoint(self) -> Path:
        """The full, resumable training checkpoint."""
        return RUNS_DIR / f"{self.name}.pt"


_REGISTRY: dict[str, Experiment] = {}
_loaded = False


def register(experiment: Experiment) -> Experiment:
    if experiment.algo not in ALGOS:
        raise ValueError(f"unknown algorithm {experiment.algo!r}; use one of {ALGOS}")
    _REGISTRY[experiment.name] = experiment
    return experiment


def _load_all() -> None:
    global _loaded
    if not _loaded:
        for module in ROBOT_MODULES:
            try:
                importlib.import_module(f"course_lib.experiments.{module}")
            except ModuleNotFoundError as err:  # a robot whose rows are not written yet
                if err.name != f"course_lib.experiments.{module}":
                    raise
        _loaded = True


def all_experiments() -> list[Experiment]:
    _load_all()
    return list(_REGISTRY.values())


def get(robot: str, algo: str, task: str | None = None) -> Experiment:
    _load_all()
    name = "_".join(p for p in (robot, algo, task) if p)
    if name not in _REGISTRY:
        known = ", ".join(sorted(_REGISTRY)) or "none yet"
        raise ValueError(f"no experiment {name!r}; known: {known}")
    return _REGISTRY[name]


def machine() -> dict:
    return {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
            "cpu_count": os.cpu_count(), "python": platform.python_version(),
            "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None}


def export_policy(full_checkpoint: os.PathLike, out: os.PathLike) -> Path:
    """Copy a training checkpoint without its resumable state: the actor, normaliser, spaces,
    config and training log, all that ``load_policy`` and the plots need (a few hundred kB)."""
    from course_lib.agents.checkpoint import read_checkpoint, write_checkpoint

    data = read_checkpoint(full_checkpoint)
    data["state"] = None
    write_checkpoint(data, out)
    return Path(out)


def train(exp: Experiment, total_steps: int | None = None, seed: int | None = None, checkpoint: os.PathLike | None = None,
          checkpoint_every: int | None = None, resume: bool = False, progress: bool = True, callback=None,
          run_checkpoint: os.PathLike | None = None):
    """Train ``exp`` (its full budget unless ``total_steps`` is given) and export its policy.

    The full checkpoint (``run_checkpoint``, default ``runs/<name>.pt``) is saved every
    ``checkpoint_every`` steps (default: a tenth of the budget), so an interrupted run resumes
    with ``resume=True``. The policy-only file goes to ``checkpoint`` (default
    ``course_lib/checkpoints/<name>.pt``) with ``<checkpoint>.json``, the record of the run.
    Returns ``(agent, record)``.
    """
    steps = exp.total_steps if total_steps is None else int(total_steps)
    config = exp.config if seed is None else dataclasses.replace(exp.config, seed=seed)
    path = Path(checkpoint) if checkpoint is not None else exp.checkpoint
    if run_checkpoint is not None:
        run_path = Path(run_checkpoint)
    elif checkpoint is not None:  # keep the full checkpoint beside a custom policy file
        run_path = path.with_name(path.stem + ".run.pt")
    else:
        run_path = exp.run_checkpoint
    run_path.parent.mkdir(parents=True, exist_ok=True)
    agent = exp.agent_class()(exp.make_env, config)
    if resume and run_path.exists():
        # Load here rather than in learn(): a curriculum counted by the env copies (ProgressCurriculum)
        # must continue where the run stopped, not start over with the helping hand at full force.
        agent.load_state(run_path)
        _resume_curricula(agent)
    start = time.perf_counter()
    log = agent.learn(steps, callback=callback, checkpoint=run_path,
                      checkpoint_every=checkpoint_every or max(steps // 10, 1), progress=progress)
    export_policy(run_path, path)
    record = {
        "experiment": exp.name, "env_id": exp.env_id, "env_kwargs": exp.env_kwargs, "algo": exp.algo,
        "task": exp.task, "total_steps": steps, "seed": config.seed, "wall_clock_s": time.perf_counter() - start,
        "episodes": len(log), "final_recent_return": float(log.recent_return()) if len(log) else None,
        "machine": machine(), "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "notes": exp.notes,
    }
    write_record(path, record)
    return agent, record


def _jsonable(value):
    """JSON for what a record holds beyond plain types: config dataclasses (e.g. a reward
    config in ``env_kwargs``) as their fields, numpy numbers as floats."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {"type": type(value).__name__, **dataclasses.asdict(value)}
    return float(value)


def _resume_curricula(agent) -> None:
    """Tell every step-counted curriculum (``Curriculum``, e.g. ProgressCurriculum) in the agent's
    env copies how far the run had got."""
    from course_lib.envs.wrappers import find_curricula

    for env in agent.envs.envs:
        for curriculum in find_curricula(env):
            curriculum.resume_at(agent.step // agent.num_envs)


def write_record(checkpoint: os.PathLike, record: dict) -> Path:
    out = Path(checkpoint).with_suffix(".json")
    old = json.loads(out.read_text()) if out.exists() else {}
    old.update(record)
    tmp = out.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(old, indent=2, default=_jsonable))
    os.replace(tmp, out)
    return out


def evaluate_checkpoint(exp: Experiment, checkpoint: os.PathLike | None = None, episodes: int = 20, seed: int = 1000,
                        progress: bool = True):
    """Evaluate a saved policy of ``exp`` with the course's protocol (held-out seeds from 1000)."""
    from course_lib.agents import load_policy
    from course_lib.evaluate import evaluate

    path = Path(checkpoint) if checkpoint is not None else exp.checkpoint
    if not path.exists():
        raise FileNotFoundError(f"no checkpoint at {path}; train it first: "
                                f"python -m course_lib train --robot {exp.robot} --algo {exp.algo}"
                                + (f" --task {exp.task}" if exp.task else ""))
    env = exp.make_env()
    try:
        policy = load_policy(path, env)
        return evaluate(policy, env, episodes=episodes, seed=seed, reset_options=exp.eval_options,
                        progress=progress, name=exp.name)
    finally:
        env.close()
