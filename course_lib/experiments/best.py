"""The policy a training run keeps: its best on validation episodes, ``best.pt`` beside the final one.

An off-policy agent's last policy is often not its best, and a PPO run can fall back late in
training. So ``experiments.train`` judges the policy at every periodic checkpoint (and the final
one) on the row's validation episodes (its protocol's ``validation_episodes`` episodes from seed
5000, the mobile robot on its validation maps: never the held-out test episodes), the rule of
stable-baselines3's ``EvalCallback``, and keeps the best as ``run_dir/best.pt`` with its record
``best.json`` (the step it was kept at, its validation figure, every round's figures). Ties keep
the earlier policy. The held-out figure of the run is then its ``best.pt``'s.

Validation runs in its own env with its own seeds, and under ``torch.random.fork_rng``, so a run
trains exactly as it would without it.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import torch

from course_lib.experiments.protocol import measure
from course_lib.records import write_record

BEST_FILE = "best.pt"  # inside a run folder, beside its record best.json


class KeepBest:
    """Called after every training iteration: every ``every`` steps, judge the live policy on
    validation episodes and keep it as ``best.pt`` when it beats the best so far. On a resumed run
    it reads the rounds of ``best.json`` up to the step resumed from."""

    def __init__(self, exp: Any, run_dir: os.PathLike, every: int, episodes: int | None = None, start_step: int = 0):
        self.exp, self.folder, self.every = exp, Path(run_dir), int(every)
        self.protocol = exp.evaluation
        self.episodes = int(episodes or self.protocol.validation_episodes)
        self.path = self.folder / BEST_FILE
        self.rounds: list[dict] = []
        self.best: dict | None = None
        self.last = 0
        if start_step > 0:
            self._resume(start_step)

    def _resume(self, step: int) -> None:
        try:
            saved = json.loads(self.path.with_suffix(".json").read_text())
        except (OSError, ValueError):
            return  # no record (or a broken one): the rounds start again at the step resumed from
        rounds = [r for r in saved.get("validation_rounds", []) if isinstance(r, dict) and r.get("step", 1e99) <= step]
        kept = saved.get("kept_at_step")
        if not self.path.exists() or not any(r["step"] == kept for r in rounds):
            return  # best.pt was kept after the checkpoint resumed from: judge the rounds again from here
        self.rounds, self.last = rounds, max(r["step"] for r in rounds)
        self.best = next(r for r in rounds if r["step"] == kept)

    def __call__(self, agent: Any) -> None:
        last = agent.last_checkpoint
        at_checkpoint = last is not None and last[1] == agent.step  # rounds only where run.pt was just saved
        if at_checkpoint and agent.step - self.last >= self.every:
            self.validate(agent)

    def validate(self, agent: Any) -> dict:
        """Judge the agent's policy as it is now; keep it if it is the best so far."""
        numpy_state = np.random.get_state()
        with torch.random.fork_rng(devices=[]):  # validation draws nothing from the run's generators
            result = measure(self.exp, agent.policy(), self.episodes, split="validation")
        np.random.set_state(numpy_state)
        result = {"step": int(agent.step), **result}
        self.rounds.append(result)
        self.last = int(agent.step)
        if self.best is None or self.protocol.rank(result) > self.protocol.rank(self.best):
            self.best = result
            tmp = self.folder / f".tmp-{BEST_FILE}"
            agent.save_policy(tmp)
            os.replace(tmp, self.path)
        # the rounds so far, so that a run interrupted after this point resumes with them (finish adds the rest)
        write_record(self.path, {"kept_at_step": self.best["step"], "validation_rounds": self.rounds})
        return result

    def finish(self, agent: Any, record: dict) -> dict:
        """After training: judge the final policy too (unless that step was just judged) and write
        ``best.json``: the run's record, with the step kept at and every round's figures."""
        if not self.rounds or self.rounds[-1]["step"] != agent.step:
            self.validate(agent)
        assert self.best is not None
        best = {
            **record,
            "total_steps": self.best["step"],
            "kept_at_step": self.best["step"],
            "final_steps": record["total_steps"],
            "validation": {k: v for k, v in self.best.items() if k != "step"},
            "validation_rule": f"the best of {len(self.rounds)} rounds on {self.episodes} validation episodes "
            f"({self.protocol.figure}; experiments.best.KeepBest), ties keep the earlier policy",
            "validation_rounds": self.rounds,
        }
        write_record(self.path, best)
        return best
