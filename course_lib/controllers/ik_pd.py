"""IK + PD: the classical baseline for the Stewart platform ([sources: parallel robots], sections 1 and 5).

Each control step:

1. **Inverse kinematics** (closed form): from the target pose in the observation,
   the six leg lengths the platform needs, ``L*_i = |p* + R* p_i - b_i|``. The current
   leg lengths come the same way from the current pose, and their rates from the
   platform's twist, ``dL_i/dt = u_i . (v + w x R p_i)``.
2. **PD on each leg**: ``F_i = Kp (L*_i - L_i) + Kd (dL*_i/dt - dL_i/dt) + F_grav,i``,
   where ``dL*/dt`` is the change of ``L*`` since the previous step and ``F_grav`` holds
   the robot up: the static leg forces that balance, at the target pose, the weight of
   the platform and payload and of the legs hanging from their base joints
   (``LegStatics``), less what counterbalance springs push, if the robot has them.
3. The action is ``F / F_max``, clipped to ``[-1, 1]``.

The controller reads the pose, velocities and target from the observation; from the
env it was built with it takes only what a designer knows from the drawings: the
geometry (attachment points), the masses, ``F_max`` and the observation scaling.
What it does not model: the actuators' friction (each leg's viscous damping costs a
steady lag of about ``damping * speed / Kp``, under a millimetre on the default circle),
the dynamics while the platform accelerates, and the compliance of the joints. That
is where its tracking error comes from, and what a learned policy may compensate for.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from course_lib.envs.stewart import LegStatics, leg_vectors


@dataclass
class IKPDConfig:
    kp: float = 6000.0  # N/m per leg
    # The D term acts at 100 Hz on legs of about 1 kg effective mass: above kd ~ 2 m / dt = 200
    # it overshoots every step. The actuators' own damping (200 N s/m) does most of the damping.
    kd: float = 50.0  # N s/m per leg
    gravity_compensation: bool = True  # add the static leg forces that hold the payload up
    target_velocity: bool = True  # differentiate the target leg lengths (feed-forward in the D term)

    def validate(self) -> None:
        if not (np.isfinite(self.kp) and self.kp >= 0 and np.isfinite(self.kd) and self.kd >= 0):
            raise ValueError(f"IK+PD gains must be finite and non-negative, got kp={self.kp}, kd={self.kd}")


class IKPDController:
    """``act(obs) -> action`` for ``course_lib/Stewart-v0``; call ``reset()`` at each new episode."""

    def __init__(self, env, config: IKPDConfig | None = None, **overrides):
        self.config = config or IKPDConfig(**overrides)
        self.config.validate()
        self.env = env.unwrapped
        cfg = self.env.config
        self.base, self.top = self.env.base_points, self.env.platform_points
        self.home = self.env.home
        self.f_max = cfg.f_max
        self.dt = cfg.dt
        model = self.env.model
        # What the designer knows of the masses, and of the counterbalance springs if any.
        self.statics = LegStatics(model, self.env.home_lengths)
        slides = [model.joint(f"slide{i}").id for i in range(6)]
        self.spring_k = model.jnt_stiffness[slides].copy()
        self.spring_ref = model.qpos_spring[model.jnt_qposadr[slides]].copy()
        self.home_lengths = self.env.home_lengths
        self._prev_target = None

    @property
    def mass(self) -> float:
        """The platform + payload mass the controller believes in (kg)."""
        return self.statics.mass

    @mass.setter
    def mass(self, value: float) -> None:
        self.statics.mass = float(value)

    def reset(self) -> None:
        self._prev_target = None

    def gravity_forces(self, rpy: np.ndarray, lengths: np.ndarray, dirs: np.ndarray, arms: np.ndarray) -> np.ndarray:
        """Actuator forces (N) that hold the robot still at this pose: the static leg
        forces (``LegStatics``) minus what the counterbalance springs already push."""
        springs = -self.spring_k * ((lengths - self.home_lengths) - self.spring_ref)
        return self.statics.forces(rpy, lengths, dirs, arms) - springs

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        """Leg commands in [-1, 1] for one observation (``deterministic`` is accepted for
        symmetry with learned policies; the controller always is)."""
        obs = np.asarray(obs, dtype=float)
        if obs.shape != (24,):
            raise ValueError(f"IK+PD needs one 24-number Stewart observation, got shape {obs.shape}")
        x = self.env.unscale_obs(obs)
        home = self.home
        # 1. inverse kinematics, current and target
        _, L, dirs, arms = leg_vectors(home + x["position"], x["rpy"], self.base, self.top)
        _, L_star, dirs_t, arms_t = leg_vectors(home + x["target_position"], x["target_rpy"], self.base, self.top)
        L_dot = np.einsum("ij,ij->i", dirs, x["velocity"] + np.cross(x["angular_velocity"], arms))
        L_star_dot = np.zeros(6)
        if self.config.target_velocity and self._prev_target is not None:
            L_star_dot = (L_star - self._prev_target) / self.dt
        self._prev_target = L_star
        # 2. PD on each leg, plus the static forces that carry the payload
        force = self.config.kp * (L_star - L) + self.config.kd * (L_star_dot - L_dot)
        if self.config.gravity_compensation:
            force += self.gravity_forces(x["target_rpy"], L_star, dirs_t, arms_t)
        # 3. normalised command
        return np.clip(force / self.f_max, -1.0, 1.0).astype(np.float32)
