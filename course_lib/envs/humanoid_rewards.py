"""Reward shaping for the humanoid: one small function per reward term.

Source: [sources: humanoid], section "Reward Shaping". The source
names the terms and how they are mixed, but gives no formulas, so the formulas here are
the course's choices (the usual ones of legged-robot RL), each with its width as a named
field of :class:`RewardConfig`.

Every term is a *kernel*: a number in [0, 1], 1 when the robot does exactly what we
want. That makes the mix easy to read: the reward is a weighted average of the terms,
so "the standing terms carry 80% of the total" means exactly that.

Two groups, as in the source:

- **standing** (the "general configuration for standing"): stay close to the standing
  pose (the source's "URDF default"), keep the torso upright, stay alive;
- **walking** (added on top for walking): track the commanded forward velocity, lift
  swinging feet, avoid hard impacts, and change actions smoothly (feasible for PID
  actuators on a real robot).

The total is::

    r = w * mean_scaled(standing terms) + (1 - w) * mean_scaled(walking terms)

(:func:`term_weights` and :func:`total_reward`), where ``mean_scaled`` weights each term by its scale (the source's "configuration
scales", the ``w_i`` of its formula) and ``w`` is the one curriculum weight: 0.8 at the
start of walking training (the source's 80%), lowered toward walking as training goes
on (:func:`curriculum_stand_weight`), and 1.0 for the standing task.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

STANDING_TERMS = ("pose", "upright", "alive")
WALKING_TERMS = ("forward_velocity", "feet_clearance", "contact_forces", "action_smoothness")
TERMS = STANDING_TERMS + WALKING_TERMS
VELOCITY_KERNELS = ("gaussian", "linear")


@dataclass
class RewardConfig:
    """Weights ("configuration scales") and kernel widths of the humanoid's reward."""

    # -- the source's configuration scales: relative weight of each term in its group --
    pose: float = 1.0  # deviation from the standing pose
    upright: float = 1.0  # torso orientation ("if necessary, an orientation reward")
    alive: float = 1.0  # 1 for every step the robot has not fallen
    forward_velocity: float = 1.0  # track the commanded forward velocity
    feet_clearance: float = 0.5  # swinging feet at a set height
    contact_forces: float = 0.5  # no foot force above a limit (no stomping)
    action_smoothness: float = 0.5  # small change of action between steps

    # -- the curriculum weight of the standing group --
    stand_weight_start: float = 0.8  # source: standing is "80% of the total reward during initial training"
    stand_weight_end: float = 0.3  # course's choice: where the walking curriculum ends

    # -- kernel widths (not in the source; the course's choices) --
    pose_sigma: float = 0.25  # rad of RMS joint deviation for e^-1
    upright_sigma: float = 0.3  # rad of torso tilt for e^-1
    velocity_sigma: float = 0.5  # m/s of velocity error for e^-1 (gaussian) or for 0 (linear)
    velocity_kernel: str = "gaussian"  # "gaussian" or "linear" (see forward_velocity_reward)
    clearance_height: float = 0.08  # m, target height of a swinging foot's sole
    clearance_sigma: float = 0.01  # m^2 * m/s, for e^-1 of sum (h - h_target)^2 * |v_xy|
    max_contact_force: float = 1.2  # body weights: a foot force above this is penalised
    contact_force_sigma: float = 0.5  # body weights of excess force for e^-1
    smoothness_sigma: float = 0.5  # RMS action change (action units) for e^-1

    def validate(self) -> None:
        for name in TERMS:
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"reward scale {name!r} must be >= 0, got {getattr(self, name)}")
        for group, names in (("standing", STANDING_TERMS), ("walking", WALKING_TERMS)):
            if sum(getattr(self, n) for n in names) <= 0.0:
                raise ValueError(f"the {group} reward scales {names} must not all be zero")
        for name in ("stand_weight_start", "stand_weight_end"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        for name in (
            "pose_sigma",
            "upright_sigma",
            "velocity_sigma",
            "clearance_sigma",
            "max_contact_force",
            "contact_force_sigma",
            "smoothness_sigma",
        ):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.velocity_kernel not in VELOCITY_KERNELS:
            raise ValueError(f"velocity_kernel must be one of {VELOCITY_KERNELS}, got {self.velocity_kernel!r}")
        if not self.clearance_height >= 0.0:
            raise ValueError(f"clearance_height must be >= 0, got {self.clearance_height}")


# -- standing terms ---------------------------------------------------------------------
def pose_reward(joint_pos: np.ndarray, standing_pose: np.ndarray, sigma: float) -> float:
    """exp(-mean((q - q_stand)^2) / sigma^2): 1 in the standing pose, toward 0 away from it."""
    d = joint_pos - standing_pose
    return math.exp(-float(d @ d) / (len(d) * sigma * sigma))


def upright_reward(gravity_body: Sequence[float] | np.ndarray, sigma: float) -> float:
    """exp(-(tilt / sigma)^2), tilt being the angle between the torso's up axis and vertical.

    ``gravity_body`` is the unit gravity direction seen from the torso; it is (0, 0, -1)
    when the torso is upright, so ``cos(tilt) = -gravity_body[2]``.
    """
    tilt = math.acos(min(1.0, max(-1.0, -float(gravity_body[2]))))
    return math.exp(-((tilt / sigma) ** 2))


def alive_reward(fallen: bool) -> float:
    """The alive bonus: 1 while standing, 0 on the step the robot falls."""
    return 0.0 if fallen else 1.0


# -- walking terms ----------------------------------------------------------------------
def forward_velocity_reward(velocity: float, command: float, sigma: float, kernel: str = "gaussian") -> float:
    """1 when the torso moves forward at the commanded speed, less the further it is off.

    - ``"gaussian"``: exp(-((v - v_cmd) / sigma)^2), the usual tracking kernel. It is flat far
      from the command: with sigma 0.25 a robot standing at a 0.5 m/s command scores
      exp(-4) = 0.02 and gains almost nothing from its first small steps.
    - ``"linear"``: max(0, 1 - |v - v_cmd| / sigma), a tent with the same slope, 1 / sigma,
      everywhere below the command: every extra cm/s pays the same, from a standstill on.
    """
    if kernel == "gaussian":
        return math.exp(-(((velocity - command) / sigma) ** 2))
    if kernel == "linear":
        return max(0.0, 1.0 - abs(velocity - command) / sigma)
    raise ValueError(f"velocity kernel must be one of {VELOCITY_KERNELS}, got {kernel!r}")


def feet_clearance_reward(
    foot_heights: Sequence[float] | np.ndarray,
    foot_speeds: Sequence[float] | np.ndarray,
    target_height: float,
    sigma: float,
) -> float:
    """exp(-sum((h - h_target)^2 * |v_xy|) / sigma) over the feet.

    A foot that moves horizontally is swinging and should be at ``target_height``; a foot
    at rest (``|v_xy| = 0``) costs nothing, so standing still scores 1. Dragging a foot
    along the floor scores low: on a real floor it would trip.
    """
    cost = sum((h - target_height) ** 2 * v for h, v in zip(foot_heights, foot_speeds, strict=True))
    return math.exp(-float(cost) / sigma)


def contact_forces_reward(foot_forces: Sequence[float] | np.ndarray, max_force: float, sigma: float) -> float:
    """exp(-sum(max(F - F_max, 0)) / sigma): penalise foot forces above a limit (impacts).

    Hard impacts damage real gearboxes and depend on the floor's stiffness and friction,
    which the simulator gets wrong; a policy that steps softly transfers better.
    """
    excess = sum(max(f - max_force, 0.0) for f in foot_forces)
    return math.exp(-float(excess) / sigma)


def action_smoothness_reward(action: np.ndarray, prev_action: np.ndarray, sigma: float) -> float:
    """exp(-mean((a - a_prev)^2) / sigma^2): 1 when the action does not change.

    Jumpy targets are what a PID-controlled actuator cannot follow on hardware.
    """
    d = action - prev_action
    return math.exp(-float(d @ d) / (len(d) * sigma * sigma))


# -- mixing -----------------------------------------------------------------------------
def curriculum_stand_weight(progress: float, config: RewardConfig) -> float:
    """The curriculum weight ``w`` of the standing group at training ``progress`` in [0, 1].

    Linear from ``stand_weight_start`` (0.8, the source) to ``stand_weight_end``.
    """
    if not 0.0 <= progress <= 1.0:
        raise ValueError(f"curriculum progress must be in [0, 1], got {progress}")
    return config.stand_weight_start + progress * (config.stand_weight_end - config.stand_weight_start)


def term_weights(config: RewardConfig, stand_weight: float) -> dict:
    """The effective weight of each term in the total reward; the weights sum to 1.

    A standing term gets ``w * scale / sum(standing scales)``, a walking term
    ``(1 - w) * scale / sum(walking scales)``: the standing terms carry the share ``w``.
    """
    if not 0.0 <= stand_weight <= 1.0:
        raise ValueError(f"stand_weight must be in [0, 1], got {stand_weight}")
    weights = {}
    for share, names in ((stand_weight, STANDING_TERMS), (1.0 - stand_weight, WALKING_TERMS)):
        total = sum(getattr(config, n) for n in names)
        for n in names:
            weights[n] = share * getattr(config, n) / total
    return weights


def total_reward(terms: dict, weights: dict) -> float:
    """Weighted sum of the terms, with ``weights`` from :func:`term_weights`."""
    return sum(w * terms[n] for n, w in weights.items())
