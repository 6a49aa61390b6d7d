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

Checkpoints are ``course_lib/checkpoints/<robot>_<algo>[_<task>].pt``; beside each, a
``.json`` record of the run that made it (machine, budget, seed, wall-clock, evaluation).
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
        return CHECKPOINT_DIR / f"{self.name}.pt"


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


def train(exp: Experiment, total_steps: int | None = None, seed: int | None = None, checkpoint: os.PathLike | None = None,
          checkpoint_every: int | None = None, resume: bool = False, progress: bool = True, callback=None):
    """Train ``exp`` (its full budget unless ``total_steps`` is given) and save the checkpoint.

    Saves every ``checkpoint_every`` steps (default: a tenth of the budget) so that an
    interrupted run resumes with ``resume=True``. Writes ``<checkpoint>.json``, the record
    of the run. Returns ``(agent, record)``.
    """
    steps = exp.total_steps if total_steps is None else int(total_steps)
    config = exp.config if seed is None else dataclasses.replace(exp.config, seed=seed)
    path = Path(checkpoint) if checkpoint is not None else exp.checkpoint
    path.parent.mkdir(parents=True, exist_ok=True)
    agent = exp.agent_class()(exp.make_env, config)
    start = time.perf_counter()
    log = agent.learn(steps, callback=callback, checkpoint=path, checkpoint_every=checkpoint_every or max(steps // 10, 1),
                      resume=resume, progress=progress)
    record = {
        "experiment": exp.name, "env_id": exp.env_id, "env_kwargs": exp.env_kwargs, "algo": exp.algo,
        "task": exp.task, "total_steps": steps, "seed": config.seed, "wall_clock_s": time.perf_counter() - start,
        "episodes": len(log), "final_recent_return": float(log.recent_return()) if len(log) else None,
        "machine": machine(), "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "notes": exp.notes,
    }
    write_record(path, record)
    return agent, record


def write_record(checkpoint: os.PathLike, record: dict) -> Path:
    out = Path(checkpoint).with_suffix(".json")
    old = json.loads(out.read_text()) if out.exists() else {}
    old.update(record)
    tmp = out.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(old, indent=2, default=float))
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
