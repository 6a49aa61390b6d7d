"""The training log every agent returns from ``learn`` (and keeps in its checkpoint).

- ``log.episodes``: one entry per finished episode: ``step`` (the agent's step count when it
  ended), ``return``, ``length`` and ``success`` (``info["is_success"]`` or
  ``info["success"]`` at the episode's last step, ``None`` when the env reports neither);
- ``log.losses``: ``{name: {"step": [...], "value": [...]}}``, one mean per training
  iteration (e.g. ``policy_loss``, ``q_loss``, ``sil/p``).

It is plain lists of numbers, so ``to_dict`` is JSON-ready and ``course_lib.viz.curves``
plots it directly.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class TrainingLog:
    episodes: dict[str, list] = field(default_factory=lambda: {"step": [], "return": [], "length": [], "success": []})
    losses: dict[str, dict[str, list]] = field(default_factory=dict)

    def add_episode(self, step: int, ret: float, length: int, success: Any = None) -> None:
        self.episodes["step"].append(int(step))
        self.episodes["return"].append(float(ret))
        self.episodes["length"].append(int(length))
        self.episodes["success"].append(None if success is None else bool(success))

    def add_losses(self, step: int, values: dict[str, float]) -> None:
        for name, value in values.items():
            entry = self.losses.setdefault(name, {"step": [], "value": []})
            entry["step"].append(int(step))
            entry["value"].append(float(value))

    def recent_return(self, n: int = 20) -> float:
        """Mean return of the last ``n`` episodes (nan before the first one ends)."""
        r = self.episodes["return"][-n:]
        return float(np.mean(r)) if r else math.nan

    @property
    def returns(self) -> np.ndarray:
        return np.asarray(self.episodes["return"], float)

    @property
    def steps(self) -> np.ndarray:
        return np.asarray(self.episodes["step"], int)

    def __len__(self) -> int:
        return len(self.episodes["return"])

    def to_dict(self) -> dict:
        return {
            "episodes": {k: list(v) for k, v in self.episodes.items()},
            "losses": {k: {"step": list(v["step"]), "value": list(v["value"])} for k, v in self.losses.items()},
        }

    @classmethod
    def from_dict(cls, d: dict) -> TrainingLog:
        return cls(
            episodes={k: list(v) for k, v in d["episodes"].items()},
            losses={k: {"step": list(v["step"]), "value": list(v["value"])} for k, v in d["losses"].items()},
        )

    def save_json(self, path: str | os.PathLike) -> None:
        with open(path, "w") as f:
            json.dump(self.to_dict(), f)

    @classmethod
    def load(cls, source: Any) -> TrainingLog:
        """A log from a ``TrainingLog``, a dict, a ``.json`` file or an agent checkpoint."""
        if isinstance(source, TrainingLog):
            return source
        if isinstance(source, dict):
            return cls.from_dict(source)
        path = str(source)
        if path.endswith(".json"):
            with open(path) as f:
                return cls.from_dict(json.load(f))
        from course_lib.agents.checkpoint import read_checkpoint

        return cls.from_dict(read_checkpoint(path)["log"])
