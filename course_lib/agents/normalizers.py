"""A running mean/std observation normaliser.

Source ``001_b84bf64f9b2f86f0.txt`` section 7.2: "Always normalize observations to roughly
[-1, 1] or zero mean with unit variance ... Use a running mean/std normalizer". Positions in
metres and velocities in m/s have very different scales; the network sees
``clip((obs - mean) / sqrt(var + eps), -clip, clip)`` instead.

The statistics are updated from every observation the agent collects while training
(Chan et al.'s parallel algorithm, so a batch of environments updates them at once),
saved in the checkpoint, and frozen in a loaded policy.
"""
from __future__ import annotations

import numpy as np


class RunningMeanStd:
    def __init__(self, shape: tuple[int, ...], clip: float = 10.0, eps: float = 1e-8):
        self.mean = np.zeros(shape, np.float64)
        self.var = np.ones(shape, np.float64)
        self.count = 1e-4  # a tiny prior count, so the first update is not a division by zero
        self.clip, self.eps = clip, eps

    def update(self, batch: np.ndarray) -> None:
        """Fold a batch of observations, shape (n, *shape), into the statistics."""
        b_mean, b_var, b_count = batch.mean(0), batch.var(0), batch.shape[0]
        delta, total = b_mean - self.mean, self.count + b_count
        self.mean = self.mean + delta * b_count / total
        m2 = self.var * self.count + b_var * b_count + delta**2 * self.count * b_count / total
        self.var, self.count = m2 / total, total

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        z = (obs - self.mean) / np.sqrt(self.var + self.eps)
        return np.clip(z, -self.clip, self.clip).astype(np.float32)

    def state_dict(self) -> dict:
        return {"mean": self.mean.tolist(), "var": self.var.tolist(), "count": float(self.count),
                "clip": self.clip, "eps": self.eps}

    def load_state_dict(self, state: dict) -> None:
        self.mean = np.asarray(state["mean"], np.float64).reshape(self.mean.shape)
        self.var = np.asarray(state["var"], np.float64).reshape(self.var.shape)
        self.count, self.clip, self.eps = state["count"], state["clip"], state["eps"]
