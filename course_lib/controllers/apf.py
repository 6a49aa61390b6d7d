"""Artificial potential field (APF) controller for the mobile robot, the source's section 3.4.

Source: [sources: mobile robot]. The goal attracts, obstacles seen by the IR
sensors repel, and the robot steers along the sum of the forces::

    from course_lib.controllers.apf import APFController
    import course_lib

    apf = APFController()
    result = course_lib.evaluate(apf, "course_lib/MobileNav-v0", episodes=100)

One control step, with the source's parameters (all fields of :class:`APFConfig`):

1. **Odometry.** The wheel encoders' increments give the wheel travel
   ``ds_L = R d_enc_L``, ``ds_R = R d_enc_R``; then ``ds = (ds_L + ds_R) / 2``,
   ``dtheta = (ds_R - ds_L) / L``, ``theta <- wrap(theta + dtheta)``,
   ``x += ds cos(theta)``, ``y += ds sin(theta)``. The first step only stores the readings.
2. **Attraction** (conic): ``F_att = zeta * d * e_g = zeta * (g - p)``, zeta = 0.5.
3. **Repulsion.** Each sensor's raw reading ``s_i`` gives ``p_i = clip(s_i / 4000, 0, 1)``
   and a distance proxy ``q_i = D_max (1 - p_i)`` (D_max = 0.2 m, floored at 1e-6). Within
   the influence radius Q* = 0.2 m it pushes with ``eta (1/q_i - 1/Q*) / q_i**2`` (eta = 1)
   along its ray, rotated into the world frame; ``F = F_att - F_rep``.
4. **Steering.** ``theta_ref = atan2(F_y, F_x)``, ``theta_err = wrap(theta_ref - theta)``,
   ``omega = K_W theta_err`` (K_W = 2), ``v = K_V min(|F|, V_max) cos(theta_err)``
   (K_V = 1.5, V_max = 0.12 m/s); stop within the goal tolerance of 0.05 m.
5. **Wheels.** ``w_L = (v - L/2 omega) / R``, ``w_R = (v + L/2 omega) / R``, clipped to
   +-6.28 rad/s, and sent as the env's action ``w / 6.28`` in [-1, 1].

Where the readings come from: the IR readings from the observation (``p * 4095``);
the encoders, the start pose and the goal from the env's ``info`` (``info["encoders"]``,
``info["pose"]`` at reset, ``info["goal"]``), which ``course_lib.evaluate`` passes to
``act(obs, info=...)``. In your own loop::

    obs, info = env.reset(seed=0)
    apf.reset()
    while True:
        obs, r, terminated, truncated, info = env.step(apf.act(obs, info=info))
        if terminated or truncated:
            break

With ``state_source="observation"`` the controller instead works in the robot's own
frame from the observation's distance and bearing to the goal (GPS + IMU, no drift) and
needs no ``info``: the same field, another state estimate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from course_lib.envs.base import wrap_angle

STATE_SOURCES = ("odometry", "observation")


@dataclass
class APFConfig:
    """Every APF parameter. Source: [sources: mobile robot], section 3.4 ("Hyperparameters for reproducibility")."""

    zeta: float = 0.5  # attraction gain (conic potential)
    eta: float = 1.0  # repulsion gain
    q_star: float = 0.2  # Q*: influence radius of the repulsion (m)
    d_max: float = 0.2  # D_max: range of the linear distance proxy q = D_max (1 - p) (m)
    k_v: float = 1.5  # K_V: speed gain
    k_w: float = 2.0  # K_W: turn-rate gain
    v_max: float = 0.12  # V_max: cap on |F| in the speed law (m/s)
    omega_max: float = 6.28  # wheel speed limit (rad/s)
    wheel_radius: float = 0.0205  # R (m)
    axle_length: float = 0.052  # L (m)
    timestep: float = 0.064  # control period, 64 ms (odometry uses encoder increments, so no dt appears)
    goal_tolerance: float = 0.05  # stop when the estimated distance to the goal is below this (m)
    sensor_denominator: float = 4000.0  # p_i = clip(s_i / 4000, 0, 1)
    q_floor: float = 1e-6  # numerical guard on q_i
    ir_angles_deg: tuple[float, ...] = (15, 45, 90, 150, -150, -90, -45, -15)  # sensor rays in the robot frame
    obs_raw_scale: float = 4095.0  # the env's normalisation: raw reading = p_obs * 4095 (source 3.1)
    goal: tuple[float, float] = (1.5, 0.0)  # source 3.1: g; replaced by info["goal"] when the env gives one
    state_source: str = "odometry"  # "odometry" (source) or "observation" (distance and bearing from obs)

    def validate(self) -> None:
        for name in (
            "zeta",
            "eta",
            "q_star",
            "d_max",
            "k_v",
            "k_w",
            "v_max",
            "omega_max",
            "wheel_radius",
            "axle_length",
            "timestep",
            "sensor_denominator",
            "q_floor",
            "obs_raw_scale",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"APFConfig.{name} must be a positive number, got {value}")
        if self.goal_tolerance < 0:
            raise ValueError(f"APFConfig.goal_tolerance must be >= 0, got {self.goal_tolerance}")
        if self.state_source not in STATE_SOURCES:
            raise ValueError(f"APFConfig.state_source must be one of {STATE_SOURCES}, got {self.state_source!r}")


class APFController:
    """The source's APF controller; ``act(obs, info)`` returns the env action ``[a_left, a_right]``."""

    def __init__(self, config: APFConfig | None = None, **overrides):
        if config is not None and overrides:
            raise ValueError("pass either an APFConfig or keyword overrides, not both")
        self.config = config or APFConfig(**overrides)
        self.config.validate()
        angles = np.deg2rad(np.asarray(self.config.ir_angles_deg, dtype=float))
        self.rays = np.stack([np.cos(angles), np.sin(angles)], axis=1)  # unit rays n_i in the robot frame
        self.reset()

    def reset(self) -> None:
        """Forget the pose estimate; the next ``act`` starts odometry afresh."""
        self.pose: np.ndarray | None = None  # estimated [x, y, theta] in the world frame (odometry mode)
        self.goal = np.asarray(self.config.goal, dtype=float)
        self._prev_enc: np.ndarray | None = None
        self.force = np.zeros(2)  # the last resultant force F, for plots

    # -- 1. odometry ------------------------------------------------------------------------
    def _update_odometry(self, info) -> None:
        if info is None or "encoders" not in info:
            raise ValueError(
                "APFController with state_source='odometry' needs info['encoders']: call "
                "act(obs, info=info) with the env's info (course_lib.evaluate does), "
                "or use state_source='observation'"
            )
        cfg = self.config
        enc = np.asarray(info["encoders"], dtype=float)
        if self._prev_enc is None:  # first step: start from the known pose, store the readings
            if "pose" not in info:
                raise ValueError("the first info after reset must carry the start 'pose' [x, y, yaw]")
            self.pose = np.asarray(info["pose"], dtype=float).copy()
            if "goal" in info:
                self.goal = np.asarray(info["goal"], dtype=float)
            self._prev_enc = enc
            return
        ds_left, ds_right = cfg.wheel_radius * (enc - self._prev_enc)
        self._prev_enc = enc
        assert self.pose is not None  # set with the first readings, like _prev_enc
        ds = 0.5 * (ds_left + ds_right)
        theta = wrap_angle(self.pose[2] + (ds_right - ds_left) / cfg.axle_length)
        self.pose = np.array([self.pose[0] + ds * math.cos(theta), self.pose[1] + ds * math.sin(theta), theta])

    # -- 2-3. the field ---------------------------------------------------------------------
    def field(self, to_goal: np.ndarray, theta: float, raw: np.ndarray) -> np.ndarray:
        """Resultant force F = F_att - F_rep in the frame of ``to_goal`` (the vector g - p)."""
        cfg = self.config
        f_att = cfg.zeta * to_goal  # zeta * d * e_g
        p = np.clip(raw / cfg.sensor_denominator, 0.0, 1.0)
        q = np.maximum(cfg.d_max * (1.0 - p), cfg.q_floor)
        near = q < cfg.q_star
        magnitude = cfg.eta * (1.0 / q[near] - 1.0 / cfg.q_star) / q[near] ** 2
        c, s = math.cos(theta), math.sin(theta)
        rays_world = self.rays[near] @ np.array([[c, s], [-s, c]])  # rotate each ray by theta
        f_rep = magnitude @ rays_world if near.any() else np.zeros(2)
        return f_att - f_rep

    # -- 4-5. steering and wheels -----------------------------------------------------------
    def act(self, obs: np.ndarray, info: dict | None = None, deterministic: bool = True) -> np.ndarray:
        """The action for this step. ``deterministic`` is accepted for the common interface; the field is deterministic."""
        cfg = self.config
        obs = np.asarray(obs, dtype=float)
        n = len(self.rays)
        if obs.shape != (n + 2,):
            raise ValueError(f"APFController expects the MobileNav observation of shape ({n + 2},), got {obs.shape}")
        raw = obs[:n] * cfg.obs_raw_scale
        if cfg.state_source == "odometry":
            self._update_odometry(info)
            assert self.pose is not None  # odometry starts from the first info's pose
            to_goal = self.goal - self.pose[:2]
            theta = self.pose[2]
        else:  # robot frame: the robot at the origin facing +x, the goal at distance d, bearing phi
            d, phi = obs[n], obs[n + 1]
            to_goal = d * np.array([math.cos(phi), math.sin(phi)])
            theta = 0.0
        self.force = F = self.field(to_goal, theta, raw)
        if np.hypot(*to_goal) < cfg.goal_tolerance:
            v = omega = 0.0  # arrived (by the estimate)
        else:
            theta_err = wrap_angle(math.atan2(F[1], F[0]) - theta)
            omega = cfg.k_w * theta_err
            v = cfg.k_v * min(float(np.hypot(*F)), cfg.v_max) * math.cos(theta_err)
        half_axle = cfg.axle_length / 2
        wheels = np.array([v - half_axle * omega, v + half_axle * omega]) / cfg.wheel_radius
        wheels = np.clip(wheels, -cfg.omega_max, cfg.omega_max)
        return (wheels / cfg.omega_max).astype(np.float32)
