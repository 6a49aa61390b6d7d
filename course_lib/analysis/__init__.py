"""Measurements the chapters and benchmarks share, beside the experiment rows they measure.

- :func:`training_phases`: where a training curve's exploration, rapid learning and
  fine-tuning phases begin and end (chapter 07, ``benchmarks/stewart_agents.py``).
- :func:`measure_walking`: how far and how long the humanoid walks at a commanded speed
  (chapter 09, ``benchmarks/humanoid_walk.py``, ``benchmarks/humanoid_agents.py``).
- :mod:`course_lib.analysis.reward_lessons`: the Stewart source's reward-engineering table,
  one measured run of fixed policies per row (chapter 07).
- :mod:`course_lib.analysis.every_robot`: one algorithm's shipped checkpoints on every robot,
  measured with the matrix's protocol and shown acting (chapters 04 to 08, ``benchmarks/matrix.py``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

# The walking aim of the course (issue #8): forward at WALK_SPEED or more for 10 s without falling.
WALK_SPEED = 0.5  # m/s, also the command of the walking test


def training_phases(steps: Any, returns: Any, window: int = 20) -> dict:
    """Where the smoothed training return crosses 10 % and 90 % of its rise from the start
    to its best: before the first is exploration, between them rapid learning, after it
    fine-tuning (the source's three phases, 5.4), measured rather than assumed."""
    steps, returns = np.asarray(steps), np.asarray(returns, float)
    if len(returns) < 3:
        return {}
    from course_lib.viz.curves import smooth

    s = smooth(returns, window)
    lo, hi = s[: max(1, len(s) // 20)].mean(), s.max()
    if hi <= lo:
        return {}
    start = int(steps[np.argmax(s >= lo + 0.1 * (hi - lo))])
    end = int(steps[np.argmax(s >= lo + 0.9 * (hi - lo))])
    return {"exploration_end_step": start, "rapid_learning_end_step": end, "final_step": int(steps[-1])}


def measure_walking(
    act: Callable[[np.ndarray], np.ndarray],
    env: gym.Env,
    episodes: int = 3,
    seed: int = 1000,
    command: float = WALK_SPEED,
) -> dict:
    """Play ``episodes`` walking episodes at ``command`` m/s and measure how far and how long
    the robot went: per episode the seconds it stayed up, the forward distance of the torso
    (m) and its mean speed over the full 10 s (distance / episode length, so a fall early
    scores low). An episode *walks* when the robot stays up to the time limit at a mean speed
    of at least ``command``."""
    base = env.unwrapped
    rows = []
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k, options={"command": command})
        x0 = float(base.data.qpos[0])
        terminated = truncated = False
        while not (terminated or truncated):
            obs, _, terminated, truncated, info = env.step(act(obs))
        distance = float(base.data.qpos[0]) - x0
        rows.append(
            dict(
                seconds=info["time"],
                distance_m=distance,
                mean_speed=distance / base.config.episode_seconds,
                walked=bool(truncated and not terminated and distance / base.config.episode_seconds >= command),
            )
        )
    return dict(
        command=command,
        episodes=rows,
        seed=seed,
        mean_seconds=sum(r["seconds"] for r in rows) / episodes,
        mean_speed=sum(r["mean_speed"] for r in rows) / episodes,
        walked=sum(r["walked"] for r in rows) / episodes,
    )
