"""A scripted controller for the underwater robot: fly the velocity that points at the flag.

It reads only the observation (the source's Table 1), like a learned policy would, and
works for both action spaces:

1. Undo the observation scaling to get metres and metres per second.
2. Choose a *desired velocity*: along the straight line to the flag (the waypoints lie
   near that line), at a cruise speed that shrinks near the flag, and never sinking faster
   than a limit that falls with the height above the seabed, so the touchdown is soft.
3. Steer the velocity error to zero:
   - discrete: one thruster per step, by priority: right the robot if it tilts too far,
     else brake the sinking with the bottom thruster, else correct sideways drift with a
     side thruster (the right-side thruster pushes left, the left-side one pushes right);
   - continuous: proportional throttles, around the bottom throttle that hovers.

The current is never observed; the controller feels it only as a velocity error, which
is why it is decent but not perfect (``benchmarks/underwater_baselines.py`` measures it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from course_lib.envs.underwater import UnderwaterConfig


@dataclass
class ScriptedConfig:
    """Gains of the scripted controller (course choices, set by hand and checked on seeds 1000-1099,
    which the benchmark (seeds 0-99) does not use)."""

    cruise_speed: float = 1.0  # m/s along the line to the flag
    approach_gain: float = 0.4  # 1/s: desired speed = min(cruise, min_speed + gain * distance)
    min_speed: float = 0.2  # m/s, desired speed when on the flag
    landing_speed: float = 0.35  # m/s, the sink rate allowed at the seabed
    sink_gain: float = 0.25  # 1/s: allowed sink rate grows with height above the seabed
    tilt_limit_deg: float = 20.0  # discrete: right the robot beyond this tilt
    vertical_deadband: float = 0.05  # m/s of sink-rate error tolerated before braking (discrete)
    horizontal_deadband: float = 0.1  # m/s of sideways error tolerated (discrete)
    hover_throttle: float = 0.45  # continuous: bottom throttle that about cancels the net weight
    vertical_gain: float = 1.5  # continuous: throttle per m/s of sink-rate error
    horizontal_gain: float = 1.0  # continuous: throttle per m/s of sideways error
    tilt_gain: float = 1.0  # continuous: side throttle per rad of tilt


class UnderwaterScriptedController:
    """``act(obs)`` -> an action of ``course_lib/Underwater-v0`` (or of the continuous variant).

    ``UnderwaterScriptedController(env)`` reads the observation scales and the action space
    from the env; without an env it assumes the default ``UnderwaterConfig`` and discrete actions.
    """

    def __init__(
        self,
        env=None,
        config: ScriptedConfig | None = None,
        continuous: bool | None = None,
        env_config: UnderwaterConfig | None = None,
    ):
        if env is not None:
            base = env.unwrapped
            env_config = env_config or base.config
            if continuous is None:
                continuous = getattr(base.action_space, "shape", ()) == (3,)
        self.env_config = env_config or UnderwaterConfig()
        self.config = config or ScriptedConfig()
        self.continuous = bool(continuous)

    def reset(self) -> None:
        """Nothing to forget: the controller has no memory (kept for the common interface)."""

    def desired_velocity(self, dx: float, dy: float) -> tuple[float, float]:
        c = self.config
        distance = math.hypot(dx, dy)
        if distance < 1e-9:
            return 0.0, -c.landing_speed
        speed = min(c.cruise_speed, c.min_speed + c.approach_gain * distance)
        vx, vy = speed * dx / distance, speed * dy / distance
        height = max(-dy, 0.0)  # of the robot's centre above its resting height on the flag
        vy = max(vy, -(c.landing_speed + c.sink_gain * height))  # sink no faster than this
        return vx, vy

    def act(self, obs: np.ndarray, deterministic: bool = True) -> Any:
        obs = np.asarray(obs, dtype=np.float64).reshape(-1)
        if obs.shape != (6,) or not np.all(np.isfinite(obs)):
            raise ValueError(f"the underwater observation must be 6 finite numbers, got {obs.tolist()}")
        e, c = self.env_config, self.config
        dx, dy = obs[0] * e.world_width / 2, obs[1] * e.start_height
        vx, vy = obs[2] * e.obs_velocity_scale, obs[3] * e.obs_velocity_scale
        tilt = obs[4] * math.pi
        vx_goal, vy_goal = self.desired_velocity(dx, dy)
        ex, ey = vx_goal - vx, vy_goal - vy  # velocity error: ey > 0 means "sinking too fast"
        if self.continuous:
            return self._throttles(ex, ey, tilt)
        if abs(tilt) > math.radians(c.tilt_limit_deg):
            return 3 if tilt > 0 else 1  # the left-side thruster turns a left-leaning robot back, and vice versa
        if ey > c.vertical_deadband:
            return 2
        if ex < -c.horizontal_deadband:
            return 1  # right-side thruster pushes left
        if ex > c.horizontal_deadband:
            return 3  # left-side thruster pushes right
        return 0

    def _throttles(self, ex: float, ey: float, tilt: float) -> np.ndarray:
        c = self.config
        bottom = c.hover_throttle + c.vertical_gain * ey
        side = c.horizontal_gain * ex + c.tilt_gain * tilt  # > 0: push right (left thruster), turn clockwise
        left, right = max(side, 0.0), max(-side, 0.0)
        return np.clip(np.array([right, bottom, left], dtype=np.float32), 0.0, 1.0)

    __call__ = act
