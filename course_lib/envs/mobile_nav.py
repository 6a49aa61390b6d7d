"""MobileNav: an e-puck-like differential-drive robot that drives to a goal among obstacles.

The task of the mobile-robot source ([sources: mobile robot], sections 3.1 and
3.4), moved from Webots to a 2-D pymunk world::

    import gymnasium as gym, course_lib
    env = gym.make("course_lib/MobileNav-v0")                      # training maps
    obs, info = env.reset(seed=0, options={"map_set": "test", "map_index": 7})

**Robot.** Two velocity-controlled wheels, radius R = 0.0205 m, axle L = 0.052 m, speed
limit 6.28 rad/s, one control step every 64 ms. The wheel speeds give the body's forward
speed v = R (w_l + w_r) / 2 and turn rate w = R (w_r - w_l) / L; pymunk moves the round
body (e-puck: 74 mm across) with that velocity and handles contact with obstacles.

**Sensors.** Eight infrared proximity sensors look along [15, 45, 90, 150, -150, -90,
-45, -15] degrees from the heading. Each is a ray cast (``segment_query_first``, with a
``ShapeFilter`` that skips the robot's own shape) from the body's edge; the distance
to the first hit becomes a raw reading in 0..4095 through the Webots e-puck sensor
table (4095 at contact, 67 at 7 cm, 0 beyond: nearer means larger). GPS and IMU give
the pose; the wheel encoders count wheel angle (radians), for odometry.

**Observation** (float32, 10 values, source 3.1): ``[p0..p7, d, phi]`` with
``p_i = raw_i / 4095`` in [0, 1], ``d`` the distance to the goal (m) and ``phi`` the
bearing to the goal relative to the heading, wrapped to [-pi, pi).

**Action** (float32, 2 values in [-1, 1]): ``[a_left, a_right]``, wheel speeds
``clip(6.28 * a, -6.28, 6.28)`` rad/s. Reverse and turning on the spot are allowed.

**Reward** (source 3.1): ``r_t = (d_{t-1} - d_t) - 0.01 - 10 C_t``, where ``C_t = 1``
when any ``p_i >= tau = 0.10`` (an obstacle within about 2 cm); +100 on reaching the
goal (``d < 0.10`` m). Options beyond the source, for training: ``collision_penalty`` (on
contact) and ``reverse_penalty`` (per step, times the backward share of full speed). Episodes
end on success or on contact with an obstacle or wall, and are truncated at 500 steps (32 s).

**Learning it.** At full wheel speed the robot closes 8.2 mm per step, less than the
0.01 step cost, so under the source's reward the dense term barely separates driving
at the goal from standing still, and the +100 must be found by exploration; an agent
first learns to stand still. Normalise the observations (the IR values are small:
0.016 at 7 cm, 0.1 at 2 cm). ``progress_weight`` (default 1, the source's) scales the
progress term for reward-shaping experiments. A retired probe (``benchmarks/README.md``) trained
stable-baselines3 PPO with both, in the empty arena and (``--arena maps``) on
obstacle maps; its result files say how far each got. To generalise to the held-out
maps, training on ``map_set="random"`` (a fresh map per episode) is an option beside
the source's 5 training maps.

**Maps** (``course_lib.envs.nav_maps``): 5 training maps and 100 held-out test maps
from disjoint seed ranges, and fresh random ones. Pick with the config
(``map_set="test", map_index=3``) or per episode with
``reset(options={"map_set": ..., "map_index": ...})``; without an index, each reset
draws one map of the set from the episode's random stream.

**info** at every step: ``success``, ``collision`` (contact this step),
``near_obstacle`` (C_t), ``distance``, ``path_length`` (m driven), ``pose``
(x, y, yaw: GPS + IMU), ``encoders`` (left, right wheel angle in rad), ``ir_raw``
(the 8 raw readings); at reset also ``goal``, ``map_set``, ``map_index``, ``map_seed``.
Controllers that need more than the observation (the APF's odometry reads ``encoders``)
get ``info`` through ``course_lib.evaluate``.

**Rendering**: ``render_mode="rgb_array"`` gives a top view (obstacles, goal, robot,
heading, IR rays coloured by reading) as a uint8 image; ``env.unwrapped.render_rgb()``
gives it in any render mode. For experiments: ``env.unwrapped.nav_map`` (the current
map, drawable with ``nav_maps.plot_map``) and ``env.unwrapped.place_robot(x, y, yaw)``
(move the robot, get the new observation).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pymunk
from gymnasium import spaces

from course_lib.envs.base import CourseEnv, make_config, wrap_angle
from course_lib.envs.nav_maps import MAP_SETS, MapConfig, NavMap, box_distance, get_map, map_seed

# Webots e-puck proximity sensor lookup table: (distance from the sensor in m, raw value).
# Beyond the last point the reading is 0 (we drop Webots' ambient floor of ~67, which
# the source's APF would otherwise take for an obstacle in every direction).
EPUCK_IR_TABLE = (
    (0.000, 4095.0),
    (0.005, 2133.33),
    (0.010, 1465.73),
    (0.015, 601.46),
    (0.020, 383.84),
    (0.030, 234.93),
    (0.040, 158.03),
    (0.050, 120.0),
    (0.060, 104.09),
    (0.070, 67.19),
)

ROBOT_GROUP = 1  # pymunk ShapeFilter group of the robot: its own rays skip it
ROBOT_TYPE, OBSTACLE_TYPE = 1, 2  # pymunk collision types


@dataclass
class MobileNavConfig:
    """Every constant of the task. Source: [sources: mobile robot] (sections 3.1, 3.4)."""

    # robot
    wheel_radius: float = 0.0205  # source 3.4: R (m)
    axle_length: float = 0.052  # source 3.4: L (m)
    max_wheel_speed: float = 6.28  # source 3.1/3.4: motor limit (rad/s)
    dt: float = 0.064  # source 3.1: control step 64 ms
    robot_radius: float = 0.037  # e-puck datasheet: 74 mm body (not in the source)
    robot_mass: float = 0.16  # e-puck datasheet: about 160 g (kg)
    substeps: int = 4  # ours: physics steps per control step (smooth arcs)
    # sensors
    ir_angles_deg: tuple[float, ...] = (15, 45, 90, 150, -150, -90, -45, -15)  # source 3.4
    ir_table: tuple[tuple[float, float], ...] = EPUCK_IR_TABLE  # Webots e-puck model
    ir_max_raw: float = 4095.0  # source 3.1: p = raw / 4095
    ir_noise: float = 0.0  # ours: Gaussian noise, std as a fraction of the reading (0: exact)
    # reward and episode
    tau: float = 0.10  # source 3.1: collision-proxy threshold on max p
    progress_weight: float = 1.0  # source 3.1: the (implicit) 1 in 1 * (d_{t-1} - d_t)
    step_cost: float = 0.01  # source 3.1
    proximity_penalty: float = 10.0  # source 3.1: the 10 in -10 C_t
    success_bonus: float = 100.0  # source 3.1
    success_distance: float = 0.10  # source 3.1: success when d < 0.10 m
    collision_penalty: float = 0.0  # ours: the source has none beyond -10 C_t
    # ours: a cost per step for driving backwards, times the share of full speed (0 at or above standstill). The
    # sensors look ahead and to the sides (only the +-150 degree pair looks back), so reversing hides obstacles from
    # the proximity term: trained policies learned to drive backwards (benchmarks/mobile_bounded.py, ``*_norev``).
    reverse_penalty: float = 0.0
    terminate_on_collision: bool = True  # source 3.1: episodes end on collision
    max_steps: int = 500  # source 3.1: truncation
    # start pose spread, so that 100 episodes on one map differ (Webots' physics noise did that)
    start_pos_noise: float = 0.02  # ours: uniform in +-0.02 m on x and y
    start_yaw_noise: float = 0.10  # ours: uniform in +-0.1 rad
    # maps
    map_set: str = "train"  # "train" (5 maps), "test" (100 held-out maps) or "random"
    map_index: int | None = None  # a fixed map of the set; None: drawn at each reset
    maps: MapConfig = field(default_factory=MapConfig)
    render_px_per_m: float = 200.0  # ours: rgb_array scale

    def validate(self) -> None:
        for name in ("wheel_radius", "axle_length", "max_wheel_speed", "dt", "robot_radius", "robot_mass"):
            if not getattr(self, name) > 0:
                raise ValueError(f"MobileNavConfig.{name} must be positive, got {getattr(self, name)}")
        if not isinstance(self.substeps, int) or self.substeps < 1:
            raise ValueError(f"MobileNavConfig.substeps must be an integer >= 1, got {self.substeps}")
        if not isinstance(self.max_steps, int) or self.max_steps < 1:
            raise ValueError(f"MobileNavConfig.max_steps must be an integer >= 1, got {self.max_steps}")
        if len(self.ir_angles_deg) < 1:
            raise ValueError("MobileNavConfig.ir_angles_deg needs at least one sensor")
        dists = [d for d, _ in self.ir_table]
        if len(dists) < 2 or any(b <= a for a, b in itertools.pairwise(dists)) or dists[0] != 0:
            raise ValueError("MobileNavConfig.ir_table must start at distance 0 and increase strictly")
        if not 0 < self.tau <= 1:
            raise ValueError(f"MobileNavConfig.tau must be in (0, 1], got {self.tau}")
        if not self.reverse_penalty >= 0:
            raise ValueError(f"MobileNavConfig.reverse_penalty must be >= 0, got {self.reverse_penalty}")
        if self.ir_noise < 0 or self.start_pos_noise < 0 or self.start_yaw_noise < 0:
            raise ValueError("noise levels must be >= 0")
        if self.map_set not in MAP_SETS:
            raise ValueError(f"MobileNavConfig.map_set must be one of {MAP_SETS}, got {self.map_set!r}")
        if self.map_index is not None:
            map_seed(self.map_set, self.map_index, self.maps)  # raises on a bad index
        if abs(self.maps.robot_radius - self.robot_radius) > 1e-12:
            raise ValueError("maps.robot_radius must equal robot_radius (the solvability check uses it)")
        self.maps.validate()


class MobileNavEnv(CourseEnv):
    """Differential-drive robot, 8 IR rays, goal at [1.5, 0], seeded obstacle maps (see the module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 16}
    env_name = "MobileNav-v0"
    reset_options = ("map_set", "map_index")
    action_meaning = "wheel speeds [left, right], scaled by max_wheel_speed"

    def __init__(self, config: MobileNavConfig | None = None, render_mode: str | None = None, **overrides):
        self.config = make_config(MobileNavConfig, config, overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        cfg = self.config

        n = len(cfg.ir_angles_deg)
        self.ir_angles = np.deg2rad(np.asarray(cfg.ir_angles_deg, dtype=float))
        self._ir_cos_sin = [(math.cos(a), math.sin(a)) for a in self.ir_angles]
        self._ir_range = cfg.ir_table[-1][0]
        self._table_d = np.array([d for d, _ in cfg.ir_table])
        self._table_raw = np.array([r for _, r in cfg.ir_table])
        x0, x1, y0, y1 = cfg.maps.arena
        self.max_distance = math.hypot(x1 - x0, y1 - y0)  # no point of the arena is farther from the goal
        low = np.array([0.0] * n + [0.0, -math.pi], dtype=np.float32)
        high = np.array([1.0] * n + [self.max_distance, math.pi], dtype=np.float32)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self._filter = pymunk.ShapeFilter(group=ROBOT_GROUP)  # rays ignore the robot's own shape
        self.space: pymunk.Space | None = None
        self.nav_map: NavMap | None = None
        self._background: np.ndarray | None = None

    # -- building the world ---------------------------------------------------------------
    def _build_space(self, nav_map: NavMap, start_xy, start_yaw) -> None:
        cfg = self.config
        space = pymunk.Space()
        space.collision_slop = 1e-4  # pymunk's default (0.1) assumes pixels; we work in metres
        static = space.static_body
        shapes: list[pymunk.Shape] = [pymunk.Circle(static, r, (x, y)) for x, y, r in nav_map.circles]
        shapes += [pymunk.Poly(static, [tuple(c) for c in nav_map.box_corners(b)]) for b in nav_map.boxes]
        x0, x1, y0, y1 = nav_map.arena
        corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
        half = cfg.maps.wall_thickness / 2
        shapes += [pymunk.Segment(static, corners[i], corners[(i + 1) % 4], half) for i in range(4)]
        for s in shapes:
            s.collision_type = OBSTACLE_TYPE
        body = pymunk.Body(cfg.robot_mass, pymunk.moment_for_circle(cfg.robot_mass, 0, cfg.robot_radius))
        body.position, body.angle = start_xy, start_yaw
        robot = pymunk.Circle(body, cfg.robot_radius)
        robot.filter = self._filter
        robot.collision_type = ROBOT_TYPE
        space.add(body, robot, *shapes)

        def touched(arbiter, space, data):  # pymunk calls this while robot and obstacle touch
            self._contact = True

        space.on_collision(ROBOT_TYPE, OBSTACLE_TYPE, pre_solve=touched)
        self.space, self.body, self.robot_shape = space, body, robot

    def _read_ir(self) -> np.ndarray:
        """Raw readings 0..4095 of the IR rays (larger = nearer), from ray casts."""
        cfg = self.config
        space = self.space
        assert space is not None  # built by reset(), which every observation follows
        x, y = self.body.position
        th = self.body.angle
        c, s = math.cos(th), math.sin(th)
        r0, r1 = cfg.robot_radius, cfg.robot_radius + self._ir_range
        dist = np.full(len(self._ir_cos_sin), np.inf)
        for i, (ca, sa) in enumerate(self._ir_cos_sin):
            dx, dy = c * ca - s * sa, s * ca + c * sa  # ray direction in the world frame
            hit = space.segment_query_first((x + r0 * dx, y + r0 * dy), (x + r1 * dx, y + r1 * dy), 0.0, self._filter)
            if hit is not None:
                dist[i] = hit.alpha * self._ir_range
        raw = np.where(np.isfinite(dist), np.interp(dist, self._table_d, self._table_raw), 0.0)
        if cfg.ir_noise > 0:
            raw = raw * (1.0 + cfg.ir_noise * self.np_random.standard_normal(raw.shape))
        self._ir_dist = dist
        return np.clip(raw, 0.0, cfg.ir_max_raw)

    @property
    def _map(self) -> NavMap:
        if self.nav_map is None:
            raise RuntimeError("call reset() first: the env has no map yet")
        return self.nav_map

    def _observe(self):
        x, y = self.body.position
        gx, gy = self._map.goal
        self._raw = self._read_ir()
        self._p = self._raw / self.config.ir_max_raw
        self._d = math.hypot(gx - x, gy - y)
        self._phi = wrap_angle(math.atan2(gy - y, gx - x) - self.body.angle)
        obs = np.empty(len(self._p) + 2, dtype=np.float32)
        obs[:-2] = self._p
        obs[-2] = min(self._d, self.max_distance)
        obs[-1] = min(self._phi, math.pi)  # float32 rounding must not leave the space
        return obs

    def _info(self) -> dict:
        x, y = self.body.position
        return {
            "success": self._d < self.config.success_distance,
            "collision": self._collided,
            "near_obstacle": bool(self._p.max() >= self.config.tau),
            "distance": self._d,
            "path_length": self._path_length,
            "pose": np.array([x, y, wrap_angle(self.body.angle)]),
            "encoders": self._encoders.copy(),
            "ir_raw": self._raw.copy(),
        }

    # -- the gymnasium interface ----------------------------------------------------------
    # reset() and step() (course_lib.envs.base.CourseEnv) check the options and the action, then call these.
    def _reset(self, options: dict):
        cfg = self.config
        map_set = options.get("map_set", cfg.map_set)
        if map_set not in MAP_SETS:
            raise ValueError(f"map_set must be one of {MAP_SETS}, got {map_set!r}")
        index = options.get("map_index", cfg.map_index if map_set == cfg.map_set else None)
        if index is None:  # draw a map of the set from this episode's random stream
            size = {"train": cfg.maps.n_train, "test": cfg.maps.n_test}.get(map_set, 2**31 - 1)
            index = int(self.np_random.integers(size))
        self.map_set, self.map_index = map_set, index
        self.map_seed = map_seed(map_set, index, cfg.maps)
        nav_map = get_map(self.map_seed, cfg.maps)
        if nav_map is not self.nav_map:
            self._background = None
        self.nav_map = nav_map

        jitter = self.np_random.uniform(-1.0, 1.0, size=3) * [
            cfg.start_pos_noise,
            cfg.start_pos_noise,
            cfg.start_yaw_noise,
        ]
        start = (nav_map.start[0] + jitter[0], nav_map.start[1] + jitter[1])
        self._build_space(nav_map, start, nav_map.start_yaw + jitter[2])
        self._encoders = np.zeros(2)
        self._contact = self._collided = False
        self._path_length = 0.0
        self.steps = 0
        obs = self._observe()
        info = self._info()
        info.update(goal=np.array(nav_map.goal, dtype=float), map_set=map_set, map_index=index, map_seed=self.map_seed)
        return obs, info

    def place_robot(self, x: float, y: float, yaw: float) -> np.ndarray:
        """Put the robot at a pose (for experiments with the sensors) and return the new observation."""
        if self.space is None:
            raise RuntimeError("call reset() before place_robot()")
        self.body.position, self.body.angle = (float(x), float(y)), float(yaw)
        self.body.velocity, self.body.angular_velocity = (0.0, 0.0), 0.0
        self.space.reindex_shapes_for_body(self.body)
        return self._observe()

    def _step(self, a: np.ndarray):
        cfg = self.config
        w_max = cfg.max_wheel_speed
        w_left, w_right = np.clip(w_max * a, -w_max, w_max)  # source 3.1: clip(6.28 a)
        v = cfg.wheel_radius * (w_left + w_right) / 2  # forward speed (m/s)
        w = cfg.wheel_radius * (w_right - w_left) / cfg.axle_length  # turn rate (rad/s)
        d_prev = self._d
        x_prev, y_prev = self.body.position

        self._contact = False
        h = cfg.dt / cfg.substeps
        space = self.space
        assert space is not None  # step() refuses to run before reset()
        for _ in range(cfg.substeps):  # velocity-controlled wheels: set the body's velocity, let pymunk move it
            th = self.body.angle
            self.body.velocity = (v * math.cos(th), v * math.sin(th))
            self.body.angular_velocity = w
            space.step(h)
        self._encoders += (w_left * cfg.dt, w_right * cfg.dt)  # encoders count wheel turns, slip or not
        self._collided = self._contact
        x, y = self.body.position
        self._path_length += math.hypot(x - x_prev, y - y_prev)
        self.steps += 1

        obs = self._observe()
        near = self._p.max() >= cfg.tau
        success = self._d < cfg.success_distance
        reward = cfg.progress_weight * (d_prev - self._d) - cfg.step_cost - cfg.proximity_penalty * near
        reward += cfg.success_bonus * success - cfg.collision_penalty * self._collided
        reward -= cfg.reverse_penalty * max(0.0, -v) / (cfg.wheel_radius * w_max)
        terminated = bool(success or (self._collided and cfg.terminate_on_collision))
        truncated = bool(self.steps >= cfg.max_steps and not terminated)
        return obs, float(reward), terminated, truncated, self._info()

    # -- pictures -------------------------------------------------------------------------
    def _to_px(self, x, y):
        x0, _, _, y1 = self._map.arena
        k = self.config.render_px_per_m
        return (np.asarray(x) - x0) * k, (y1 - np.asarray(y)) * k  # column, row (image y points down)

    def _render_background(self) -> np.ndarray:
        x0, x1, y0, y1 = self._map.arena
        k = self.config.render_px_per_m
        h, w = int(round((y1 - y0) * k)), int(round((x1 - x0) * k))
        cols, rows = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
        X, Y = x0 + cols / k, y1 - rows / k
        img = np.full((h, w, 3), 245, dtype=np.uint8)
        occ = np.zeros((h, w), dtype=bool)
        for cx, cy, r in self._map.circles:
            occ |= (X - cx) ** 2 + (Y - cy) ** 2 <= r * r
        for box in self._map.boxes:
            occ |= box_distance(X, Y, box) <= 0.0
        border = max(int(self.config.maps.wall_thickness / 2 * k), 2)
        occ[:border] = occ[-border:] = True
        occ[:, :border] = occ[:, -border:] = True
        img[occ] = (140, 140, 140)
        gx, gy = self._map.goal
        tol = (X - gx) ** 2 + (Y - gy) ** 2 <= self.config.success_distance**2
        img[tol] = (190, 235, 190)  # the success zone
        img[(X - gx) ** 2 + (Y - gy) ** 2 <= 0.015**2] = (20, 140, 20)
        return img

    def _disk(self, img, x, y, r, colour):
        col, row = self._to_px(x, y)
        rr = r * self.config.render_px_per_m
        r0, r1 = max(int(row - rr), 0), min(int(row + rr) + 2, img.shape[0])
        c0, c1 = max(int(col - rr), 0), min(int(col + rr) + 2, img.shape[1])
        R, C = np.ogrid[r0:r1, c0:c1]
        img[r0:r1, c0:c1][(R + 0.5 - row) ** 2 + (C + 0.5 - col) ** 2 <= rr * rr] = colour

    def _line(self, img, p, q, colour):
        n = int(np.hypot(q[0] - p[0], q[1] - p[1]) * self.config.render_px_per_m) + 2
        col, row = self._to_px(np.linspace(p[0], q[0], n), np.linspace(p[1], q[1], n))
        ok = (row >= 0) & (row < img.shape[0]) & (col >= 0) & (col < img.shape[1])
        img[row[ok].astype(int), col[ok].astype(int)] = colour

    def render(self) -> Any:
        if self.render_mode != "rgb_array":
            return None
        if self.space is None:
            raise RuntimeError("call reset() before render()")
        return self.render_rgb()

    def render_rgb(self) -> np.ndarray:
        """The top view as a (H, W, 3) uint8 image, whatever the render_mode."""
        if self._background is None:
            self._background = self._render_background()
        img = self._background.copy()
        cfg = self.config
        x, y = self.body.position
        th = self.body.angle
        for i, a in enumerate(self.ir_angles):  # rays: grey when clear, red as the reading grows
            dx, dy = math.cos(th + a), math.sin(th + a)
            reach = self._ir_dist[i] if np.isfinite(self._ir_dist[i]) else self._ir_range
            p = (x + cfg.robot_radius * dx, y + cfg.robot_radius * dy)
            q = (p[0] + reach * dx, p[1] + reach * dy)
            level = float(self._p[i])
            colour = (int(150 + 105 * min(level * 5, 1.0)), int(150 * (1 - min(level * 5, 1.0))), 60)
            self._line(img, p, q, colour)
        self._disk(img, x, y, cfg.robot_radius, (40, 80, 200) if not self._collided else (220, 40, 40))
        tip = (x + cfg.robot_radius * math.cos(th), y + cfg.robot_radius * math.sin(th))
        self._line(img, (x, y), tip, (255, 255, 255))
        return img

    def close(self) -> None:
        self.space = None
