"""Reward shaping for the Stewart platform's training: a bounded, positive tracking term.

The env's own reward (``envs/stewart.py``) is the source's (001, section 7.1). Its dense term
is too small to be felt: with errors in metres, ``alpha = 10`` per m^2 makes a 2 cm error cost
0.004 per step, next to the ``+5`` bonus inside 1 cm, so outside the bonus ball the reward is
flat (in effect a sparse reward) and inside it nothing pushes the error below a centimetre.
Raising ``alpha`` instead is a trap: with ``alpha = 1e4`` every step far from the target costs
more than ending the episode at once (the ``-100`` termination), and our first SAC run with that
weight learned to end its episodes almost at once (the "reward hacking" row of the source's
table 7.1; ``course_lib.analysis.reward_lessons.reward_hacking`` measures the loophole with
fixed policies). The source's ``alpha = 10`` is the largest weight for which 1000 steps at the
workspace edge (10 cm) still cost less than ``-100``.

:class:`PrecisionReward` adds ``5 exp(-|e| / 3 cm) + 5 exp(-(|e| / 5 mm)^2)``: a slope across
the whole workspace, steepest at a few millimetres; being positive, it never makes falling pay.
Every Stewart row of the experiment matrix trains with it; the tracking error the results
report (RMS position error in mm) does not depend on the reward.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
from gymnasium.utils import RecordConstructorArgs

PRECISION_WEIGHT = 5.0  # as large as the source's bonus (Fig. 2: "+5 if ||e|| < 0.01")
PRECISION_SCALE = 0.005  # m: the slope is steepest around 5 mm, the chapter's target
WIDE_WEIGHT = 5.0  # the same size again, for a term that reaches across the workspace ...
WIDE_SCALE = 0.03  # m: ... falling to a third at 3 cm (the workspace radius is 10 cm)


class PrecisionReward(gym.Wrapper, RecordConstructorArgs):
    """Add a bounded, positive tracking reward to the source's:
    ``wide_weight * exp(-|e| / wide_scale) + fine_weight * exp(-(|e| / fine_scale)^2)``,
    with ``|e|`` the position error (``info["position_error"]``, m).

    The wide term has a slope out to the workspace edge (the source's own dense term is
    too small to be felt beyond the +5 bonus ball: 2 cm costs 0.004 per step); the fine
    term is steepest at a few millimetres, where the chapter's 5 mm aim lies. Being
    positive, neither makes ending the episode attractive.
    """

    def __init__(
        self,
        env: gym.Env,
        wide_weight: float = WIDE_WEIGHT,
        wide_scale: float = WIDE_SCALE,
        fine_weight: float = PRECISION_WEIGHT,
        fine_scale: float = PRECISION_SCALE,
    ):
        for name, value in (("wide_weight", wide_weight), ("fine_weight", fine_weight)):
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"PrecisionReward {name} must be a finite number >= 0, got {value!r}")
        for name, value in (("wide_scale", wide_scale), ("fine_scale", fine_scale)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"PrecisionReward {name} must be a positive length in m, got {value!r}")
        RecordConstructorArgs.__init__(
            self, wide_weight=wide_weight, wide_scale=wide_scale, fine_weight=fine_weight, fine_scale=fine_scale
        )
        super().__init__(env)
        self.wide_weight, self.wide_scale = float(wide_weight), float(wide_scale)
        self.fine_weight, self.fine_scale = float(fine_weight), float(fine_scale)

    def step(self, action: Any) -> tuple:
        obs, reward, terminated, truncated, info = self.env.step(action)
        e = info["position_error"]
        shaped = self.wide_weight * math.exp(-e / self.wide_scale) + self.fine_weight * math.exp(
            -((e / self.fine_scale) ** 2)
        )
        return obs, reward + shaped, terminated, truncated, info
