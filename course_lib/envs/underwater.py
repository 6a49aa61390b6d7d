"""The underwater thruster robot: land softly on a flag on the seabed, through waypoints.

Source: [sources: underwater robot] (ME5406 project 2, "Continuous
Control for Underwater Exploration Robot"). A 2-D water column, simulated in pymunk:

- The robot (a box) is dropped at rest from the top middle. Gravity pulls it down,
  buoyancy pushes it up with most of its weight, so it sinks slowly. Buoyancy acts at a
  point above the centre of mass (the centre of buoyancy), which gives a righting moment:
  a tilted robot swings back upright, like a real ROV.
- Water drag is linear plus quadratic in the velocity *relative to the water*; each
  episode draws a uniform current (direction and strength, sometimes none), so the water
  carries the robot along.
- Three thrusters, applied as forces at their mount points: a bottom one pushing up
  through the centre of mass, and two side ones at the lower corners whose nozzles point
  outwards and down at 45 degrees to the horizontal. The right-side thruster pushes the
  robot up and to the *left* and tilts it to the left; the left-side one mirrors it.
- A flag (the target) on the seabed and waypoints on the line from the drop point to
  the flag, both random each episode.

The MDP (source section 2.2):

- observation (Table 1), float32, scaled to about [-1, 1]:
  ``[dx, dy, vx, vy, tilt, d_wp]``: the vector from the robot to the landing point on
  the flag (dx / (world_width/2), dy / start_height; dy < 0 while above it), the
  velocity (/ obs_velocity_scale), the tilt angle (/ pi) and the distance to the nearest
  waypoint not yet passed (to the flag once all are passed; / start_height).
- actions (Table 2): ``UnderwaterEnv`` has Discrete(4): 0 nothing (free fall),
  1 right-side thruster, 2 bottom thruster, 3 left-side thruster, each at full thrust.
  ``UnderwaterContinuousEnv`` has three throttles ``[right, bottom, left]`` in [0, 1]^3.
- reward: the dense term ``-[Kp (d_t - d_{t-1}) + Kv (v_t - v_{t-1}) + Ka (a_t - a_{t-1})]``
  (distance to the flag, speed, absolute tilt), minus an energy cost per thruster-frame;
  +100 per waypoint passed; -200 for touching down faster than ``max_landing_speed``.
  The dense term is the undiscounted difference of a potential, ``Phi = -(Kp d + Kv v + Ka a)``,
  so over an episode it adds up to ``Phi_end - Phi_start`` (no back-and-forth earns extra). It is
  not Ng et al.'s policy-invariant shaping ``gamma Phi(s') - Phi(s)``: for an agent with
  ``gamma < 1`` it equals that term plus a running cost ``(1 - gamma) Phi(s') <= 0`` per step, and
  ``Phi_end`` at touchdown is kept, so it can change which behaviour is best (chapter 02).
- episode end: touching the seabed (terminated), leaving the world (terminated), or
  ``max_episode_steps`` (truncated).

``info`` carries ``success`` (a soft landing within ``target_tolerance`` of the flag and
not tipped over), ``crashed``, ``landed``, ``out_of_bounds``, ``waypoints_passed``,
``landing_speed`` (the speed at touchdown; the current speed before that) and
``distance`` (to the flag). The source's own success test, "episode return above 300",
is ``config.success_return``; the benchmark reports both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import pymunk
from gymnasium import spaces

from course_lib.envs.base import CourseEnv, make_config, wrap_angle

ACTION_NAMES = ("nothing (free fall)", "right-side thruster", "bottom thruster", "left-side thruster")
THRUSTERS = ("right", "bottom", "left")  # order of the continuous throttles
# Discrete action -> throttles (right, bottom, left): one thruster at full power, or none.
DISCRETE_THROTTLES = ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
OBS_BOUND = 3.0  # observations are clipped to [-3, 3]; in normal flight they stay in about [-1, 1]
ROBOT, SEABED = 1, 2  # pymunk collision types


@dataclass
class UnderwaterConfig:
    """Every constant of the underwater robot. The source gives the structure (Tables 1-2,
    section 2.2) and a few numbers; the rest are the course's choices, marked so."""

    # -- world (course choices: a 20 m x 14 m water column) --
    world_width: float = 20.0  # m
    world_height: float = 14.0  # m; the seabed is y = 0, leaving above this ends the episode
    start_height: float = (
        12.0  # m; drop height of the robot's centre ("dropped in the middle from the highest level", source 2.1)
    )
    dt: float = 0.05  # s per step (20 Hz control), one pymunk step
    max_episode_steps: int = 1000  # source Tab. 3, "max episode length"

    # -- robot body and water (course choices; sink speed about 1.5 m/s without thrust) --
    robot_width: float = 1.2  # m
    robot_height: float = 0.6  # m
    mass: float = 20.0  # kg
    gravity: float = 9.81  # m/s^2
    buoyancy_ratio: float = 0.9  # buoyancy / weight: "gravity and floating" make it fall slower (source 2.1)
    buoyancy_offset: float = 0.15  # m, centre of buoyancy above the centre of mass: the righting moment
    linear_drag: float = 4.0  # N per (m/s)
    quadratic_drag: float = 6.0  # N per (m/s)^2
    angular_drag: float = 8.0  # N m per (rad/s)

    # -- thrusters --
    bottom_thrust: float = 40.0  # N at full throttle, twice the net sinking force (course choice)
    side_thrust: float = 30.0  # N at full throttle (course choice)
    side_thruster_angle_deg: float = 45.0  # side nozzles at +-45 deg to the horizontal (source 2.1)

    # -- water current, drawn each episode (source 2.1: random direction, sometimes none) --
    current_max_speed: float = 0.4  # m/s, strength drawn uniformly in [0, max], direction uniformly (course choice)
    current_none_prob: float = 0.25  # probability of still water (course choice)

    # -- flag and waypoints (course choices) --
    target_margin: float = 2.0  # m, the flag is at least this far from the side walls
    n_waypoints: int = 3  # yellow diamonds between the drop point and the flag
    waypoint_radius: float = 1.0  # m, passing this close to a waypoint counts
    waypoint_jitter: float = 0.5  # m, sideways scatter of the waypoints off the straight line

    # -- landing (course choices; the source says "extreme velocity") --
    max_landing_speed: float = 1.0  # m/s, touching down faster is a crash
    target_tolerance: float = 1.0  # m, horizontal distance to the flag for a successful landing
    max_landing_tilt_deg: float = 30.0  # deg; the source notes it ignored landing pose, we do not

    # -- reward, source section 2.2 (the source gives the terms, not the gains) --
    k_distance: float = 10.0  # Kp, per m of distance to the flag (course value)
    k_velocity: float = 20.0  # Kv, per m/s of speed (course value)
    k_tilt: float = 20.0  # Ka, per rad of tilt (course value)
    energy_bottom: float = 0.1  # energy cost per frame of the bottom thruster at full throttle (source: "energy consume ... each frame"; course value)
    energy_side: float = 0.05  # energy cost per frame of a side thruster at full throttle (course value)
    waypoint_reward: float = 100.0  # source 2.2: +100 if the robot passes through a waypoint
    crash_penalty: float = 200.0  # source 2.2: -200 if the robot lands with extreme velocity
    soft_landing_bonus: float = (
        100.0  # course addition: paid for a successful landing, so that success itself is rewarded
    )
    out_of_bounds_penalty: float = 200.0  # course addition: leaving the world is no cheaper than crashing
    success_return: float = 300.0  # source 4.2: an episode "succeeds" when its return is above 300

    # -- observation and rendering --
    obs_velocity_scale: float = 2.0  # m/s that maps to 1.0 in the observation
    render_px_per_m: float = 30.0  # pixels per metre of the rgb_array frames

    def validate(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
                raise ValueError(f"UnderwaterConfig.{f.name} must be a finite number, got {value!r}")
        positive = (
            "world_width",
            "world_height",
            "start_height",
            "dt",
            "max_episode_steps",
            "robot_width",
            "robot_height",
            "mass",
            "gravity",
            "max_landing_speed",
            "target_tolerance",
            "waypoint_radius",
            "obs_velocity_scale",
            "render_px_per_m",
        )
        for name in positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"UnderwaterConfig.{name} must be positive, got {getattr(self, name)}")
        non_negative = (
            "buoyancy_offset",
            "linear_drag",
            "quadratic_drag",
            "angular_drag",
            "bottom_thrust",
            "side_thrust",
            "current_max_speed",
            "target_margin",
            "waypoint_jitter",
            "k_distance",
            "k_velocity",
            "k_tilt",
            "energy_bottom",
            "energy_side",
            "waypoint_reward",
            "crash_penalty",
            "soft_landing_bonus",
            "out_of_bounds_penalty",
            "n_waypoints",
        )
        for name in non_negative:
            if getattr(self, name) < 0:
                raise ValueError(f"UnderwaterConfig.{name} must be >= 0, got {getattr(self, name)}")
        if not 0.0 <= self.buoyancy_ratio < 1.0:
            raise ValueError(f"buoyancy_ratio must be in [0, 1) so the robot sinks, got {self.buoyancy_ratio}")
        if not 0.0 <= self.current_none_prob <= 1.0:
            raise ValueError(f"current_none_prob must be a probability in [0, 1], got {self.current_none_prob}")
        if not 0.0 <= self.side_thruster_angle_deg <= 90.0:
            raise ValueError(f"side_thruster_angle_deg must be in [0, 90], got {self.side_thruster_angle_deg}")
        if not 0.0 < self.max_landing_tilt_deg <= 180.0:
            raise ValueError(f"max_landing_tilt_deg must be in (0, 180], got {self.max_landing_tilt_deg}")
        if not self.robot_height < self.start_height < self.world_height:
            raise ValueError(
                f"start_height must lie between robot_height ({self.robot_height}) and "
                f"world_height ({self.world_height}), got {self.start_height}"
            )
        if 2 * self.target_margin >= self.world_width:
            raise ValueError(
                f"target_margin {self.target_margin} leaves no room for the flag in a {self.world_width} m wide world"
            )
        if int(self.max_episode_steps) != self.max_episode_steps or int(self.n_waypoints) != self.n_waypoints:
            raise ValueError("max_episode_steps and n_waypoints must be whole numbers")


class UnderwaterEnv(CourseEnv):
    """The underwater thruster robot with the source's four discrete actions."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}
    env_name = "Underwater-v0"
    reset_options = ("target_x", "current")
    action_meaning = ", ".join(f"{i} {name}" for i, name in enumerate(ACTION_NAMES))

    def __init__(self, config: UnderwaterConfig | None = None, render_mode: str | None = None, **overrides):
        self.config = make_config(UnderwaterConfig, config, overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(6,), dtype=np.float32)
        self.action_space = self._make_action_space()
        c = self.config
        # Thruster geometry in the body frame: (mount point, force direction at full throttle).
        hw, hh = c.robot_width / 2, c.robot_height / 2
        ca, sa = math.cos(math.radians(c.side_thruster_angle_deg)), math.sin(math.radians(c.side_thruster_angle_deg))
        self.thrusters = (
            ((hw, -hh), (-ca * c.side_thrust, sa * c.side_thrust)),  # right: nozzle down-right, pushes up-left
            ((0.0, -hh), (0.0, c.bottom_thrust)),  # bottom: pushes straight up through the centre of mass
            ((-hw, -hh), (ca * c.side_thrust, sa * c.side_thrust)),  # left: nozzle down-left, pushes up-right
        )
        self.energy_costs = (c.energy_side, c.energy_bottom, c.energy_side)
        self.space: pymunk.Space | None = None
        self.throttles = (0.0, 0.0, 0.0)
        self._reset_state()

    # -- actions ----------------------------------------------------------------------
    def _make_action_space(self):
        return spaces.Discrete(4)

    def _throttles(self, action: int | np.ndarray) -> tuple[float, float, float]:
        """The throttles (right, bottom, left) that a checked discrete action sets."""
        return DISCRETE_THROTTLES[action]

    # -- episode set-up ---------------------------------------------------------------
    def _reset_state(self):
        self.steps = 0
        self.landed = False
        self.landing_speed = 0.0
        self.waypoints = np.zeros((0, 2))
        self._waypoint_list = []
        self.passed: list[bool] = []
        self.target = (self.config.world_width / 2, self.config.robot_height / 2)
        self.current = (0.0, 0.0)

    def _build_space(self):
        """A fresh pymunk Space each episode: the robot body and the seabed segment."""
        c = self.config
        space = pymunk.Space()
        space.gravity = (0.0, -c.gravity)
        body = pymunk.Body(c.mass, pymunk.moment_for_box(c.mass, (c.robot_width, c.robot_height)))
        body.position = (c.world_width / 2, c.start_height)
        shape = pymunk.Poly.create_box(body, (c.robot_width, c.robot_height))
        shape.collision_type = ROBOT
        seabed = pymunk.Segment(space.static_body, (-c.world_width, 0.0), (2 * c.world_width, 0.0), 0.0)
        seabed.collision_type = SEABED
        space.add(body, shape, seabed)
        space.on_collision(ROBOT, SEABED, begin=self._on_touchdown)
        self.space, self.body = space, body

    def _on_touchdown(self, arbiter, space, data):
        # Called inside space.step on first contact, before the contact is resolved.
        self.landed = True

    # reset() and step() (course_lib.envs.base.CourseEnv) check the options and the action, then call these.
    def _reset(self, options: dict):
        """Start an episode. ``options={"target_x": 4.0, "current": (0.3, 0.0)}`` sets up a chosen
        scenario; the random draws happen either way, so a seed gives the same rest of the episode."""
        c = self.config
        self._reset_state()
        self._build_space()
        rng = self.np_random
        x_flag = float(rng.uniform(c.target_margin, c.world_width - c.target_margin))
        n = int(c.n_waypoints)
        scatter = rng.uniform(-c.waypoint_jitter, c.waypoint_jitter, size=n)
        # The water current: still with probability current_none_prob, else a random direction and strength.
        if rng.random() < c.current_none_prob:
            self.current = (0.0, 0.0)
        else:
            heading, strength = rng.uniform(-math.pi, math.pi), rng.uniform(0.0, c.current_max_speed)
            self.current = (strength * math.cos(heading), strength * math.sin(heading))
        x_flag = self._apply_options(options, x_flag)
        # The flag, and the point where the robot's centre rests when it lands on it.
        self.target = (x_flag, c.robot_height / 2)
        # Waypoints evenly spaced on the line from the drop point to the flag, scattered sideways.
        start = np.array([c.world_width / 2, c.start_height])
        line = np.array(self.target) - start
        normal = np.array([-line[1], line[0]]) / np.linalg.norm(line)
        fractions = np.arange(1, n + 1) / (n + 1)
        self.waypoints = start + fractions[:, None] * line + scatter[:, None] * normal
        self._waypoint_list = [tuple(map(float, w)) for w in self.waypoints]  # plain floats for the step loop
        self.passed = [False] * n
        self.throttles = (0.0, 0.0, 0.0)
        self._read()
        distance, speed, tilt = self._measure()
        self._potential = self._shaping_potential(distance, speed, tilt)
        return self._observation(), self._info(distance, speed)

    def _apply_options(self, options: dict, x_flag: float) -> float:
        """Override the drawn flag position and current from ``reset(options=...)``; returns the flag's x."""
        c = self.config
        if "target_x" in options:
            x_flag = float(options["target_x"])
            if not c.target_margin <= x_flag <= c.world_width - c.target_margin:
                raise ValueError(
                    f"target_x must be in [{c.target_margin}, {c.world_width - c.target_margin}], got {x_flag}"
                )
        if "current" in options:
            current = np.asarray(options["current"], dtype=np.float64)
            if current.shape != (2,) or not np.all(np.isfinite(current)):
                raise ValueError(f"current must be two finite numbers (vx, vy) in m/s, got {options['current']!r}")
            self.current = (float(current[0]), float(current[1]))
        return x_flag

    # -- physics ----------------------------------------------------------------------
    def _apply_forces(self, throttles):
        """Buoyancy, drag and thrust for one step (pymunk adds gravity and clears forces after the step)."""
        c, body = self.config, self.body
        vx, vy = body.velocity
        rx, ry = vx - self.current[0], vy - self.current[1]  # velocity relative to the water
        k = c.linear_drag + c.quadratic_drag * math.hypot(rx, ry)  # F = -(b1 + b2 |v|) v
        body.force = (-k * rx, -k * ry)  # drag acts at the centre of mass
        body.torque = -c.angular_drag * body.angular_velocity
        # Buoyancy pushes straight up (world frame) at the centre of buoyancy, above the centre of mass.
        body.apply_force_at_world_point(
            (0.0, c.buoyancy_ratio * c.mass * c.gravity), body.local_to_world((0.0, c.buoyancy_offset))
        )
        # Thrusters push along the body's axes (local frame) at their mount points.
        for throttle, (point, force) in zip(throttles, self.thrusters, strict=True):
            if throttle > 0.0:
                body.apply_force_at_local_point((throttle * force[0], throttle * force[1]), point)
        return math.hypot(vx, vy)

    def _read(self):
        """Snapshot the body once per step: pymunk attribute reads are the slow part of a step."""
        x, y = self.body.position
        vx, vy = self.body.velocity
        self._state = (x, y, vx, vy, wrap_angle(self.body.angle))

    def _measure(self):
        """(distance to the flag, speed, |tilt|) of the robot at the last snapshot."""
        x, y, vx, vy, angle = self._state
        return math.hypot(self.target[0] - x, self.target[1] - y), math.hypot(vx, vy), abs(angle)

    def _shaping_potential(self, distance, speed, tilt):
        c = self.config
        return -(c.k_distance * distance + c.k_velocity * speed + c.k_tilt * tilt)

    def _step(self, action):
        throttles = self._throttles(action)
        c = self.config
        self.throttles = throttles
        speed_before = self._apply_forces(throttles)
        assert self.space is not None  # built by reset(); step() refuses to run before it
        self.space.step(c.dt)
        self.steps += 1
        self._read()

        distance, speed, tilt = self._measure()
        if self.landed:  # judge the touchdown by the speed it hit the seabed with, not after the bounce
            self.landing_speed = speed_before
            speed = speed_before
        # Dense reward: the change of the potential -(Kp d + Kv v + Ka a), i.e. -[Kp(d_t - d_{t-1}) + ...].
        potential = self._shaping_potential(distance, speed, tilt)
        reward = potential - self._potential
        self._potential = potential
        reward -= (
            throttles[0] * self.energy_costs[0]
            + throttles[1] * self.energy_costs[1]
            + throttles[2] * self.energy_costs[2]
        )
        # Waypoints: +waypoint_reward for each one newly passed.
        x, y = self._state[0], self._state[1]
        for i, (wx, wy) in enumerate(self._waypoint_list):
            if not self.passed[i] and math.hypot(wx - x, wy - y) <= c.waypoint_radius:
                self.passed[i] = True
                reward += c.waypoint_reward
        out_of_bounds = not (0.0 <= x <= c.world_width and y <= c.world_height) or y < -c.world_height
        terminated = self.landed or out_of_bounds
        if self.landed:
            if self._crashed():
                reward -= c.crash_penalty
            elif self._success():
                reward += c.soft_landing_bonus
        elif out_of_bounds:
            reward -= c.out_of_bounds_penalty
        truncated = not terminated and self.steps >= c.max_episode_steps
        info = self._info(distance, speed, out_of_bounds)
        return self._observation(), float(reward), bool(terminated), bool(truncated), info

    # -- what the agent sees ----------------------------------------------------------
    def _nearest_waypoint_distance(self, x, y):
        remaining = [
            math.hypot(wx - x, wy - y)
            for (wx, wy), done in zip(self._waypoint_list, self.passed, strict=True)
            if not done
        ]
        if not remaining:  # all passed: the flag is the next thing to reach
            return math.hypot(self.target[0] - x, self.target[1] - y)
        return min(remaining)

    def _observation(self) -> np.ndarray:
        c = self.config
        x, y, vx, vy, angle = self._state
        obs = (
            (self.target[0] - x) / (c.world_width / 2),
            (self.target[1] - y) / c.start_height,
            vx / c.obs_velocity_scale,
            vy / c.obs_velocity_scale,
            angle / math.pi,
            self._nearest_waypoint_distance(x, y) / c.start_height,
        )
        return np.array([min(max(v, -OBS_BOUND), OBS_BOUND) for v in obs], dtype=np.float32)

    def _crashed(self) -> bool:
        return self.landed and self.landing_speed > self.config.max_landing_speed

    def _success(self) -> bool:
        c = self.config
        return (
            self.landed
            and not self._crashed()
            and abs(self._state[0] - self.target[0]) <= c.target_tolerance
            and abs(self._state[4]) <= math.radians(c.max_landing_tilt_deg)
        )

    def _info(self, distance: float, speed: float, out_of_bounds: bool = False) -> dict:
        return {
            "success": self._success(),
            "crashed": self._crashed(),
            "landed": self.landed,
            "out_of_bounds": bool(out_of_bounds),
            "waypoints_passed": int(sum(self.passed)),
            "landing_speed": float(self.landing_speed if self.landed else speed),
            "distance": float(distance),
        }

    # -- pictures ---------------------------------------------------------------------
    def render(self) -> Any:
        if self.render_mode == "rgb_array":
            return self.render_rgb()
        return None

    def render_rgb(self) -> np.ndarray:
        """The scene as an (H, W, 3) uint8 frame, like the source's Figure 1."""
        if self.space is None:
            raise RuntimeError("call reset() before render()")
        from course_lib.envs._underwater_draw import draw_scene  # Pillow, only when drawing

        return draw_scene(self)


class UnderwaterContinuousEnv(UnderwaterEnv):
    """The same robot with three throttles ``[right, bottom, left]`` in [0, 1] (for SAC and TD3)."""

    env_name = "UnderwaterContinuous-v0"
    action_meaning = "throttles [right, bottom, left]"

    def _make_action_space(self):
        return spaces.Box(0.0, 1.0, shape=(3,), dtype=np.float32)

    def _throttles(self, action: int | np.ndarray) -> tuple[float, float, float]:
        right, bottom, left = np.asarray(action).tolist()  # checked: finite, in [0, 1]
        return right, bottom, left
