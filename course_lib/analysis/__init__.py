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

from typing import Any

import numpy as np

# measure_walking lives with the walking protocol it serves (the experiment rows' own); the chapters import it here.
from course_lib.experiments.protocol import WALK_COMMAND, measure_walking

# The walking aim of the course (issue #8): forward at WALK_SPEED or more for 10 s without falling.
WALK_SPEED = WALK_COMMAND  # m/s, also the command of the walking test

__all__ = ["WALK_SPEED", "measure_walking", "training_phases"]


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
