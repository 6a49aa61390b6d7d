"""Obstacle maps for the mobile robot (``course_lib/MobileNav-v0``), generated from a seed.

The source ([sources: mobile robot], sections 4.2-4.3) uses "a medium-complexity
map with several static obstacles", a training set of N = 5 random maps and 100
held-out test maps. It does not give the maps, so this module makes them:

- the arena is a walled rectangle; the robot starts at the origin facing +x and the
  goal is g = [1.5, 0] (source, section 3.1);
- a map holds a few disks (the source's Figure 2 draws obstacles as grey disks) and
  one or two thin walls, placed in the band between start and goal;
- at least one obstacle blocks the straight line from start to goal (otherwise the
  task is "drive straight"), the start and goal stay clear, and a path for the robot's
  body must exist: checked on an occupancy grid whose obstacles are inflated by the
  robot's radius plus a margin, with a flood fill from start to goal. A map that fails
  a check is drawn again from the same random stream, so a seed always gives one map;
- training maps use seeds ``train_seed + 0..4``, test maps ``test_seed + 0..99``: two
  disjoint seed ranges, so no test map is a training map.

Use::

    from course_lib.envs.nav_maps import MapConfig, get_map, map_seed
    nav_map = get_map(map_seed("test", 7))   # a NavMap: .circles, .boxes, .start, .goal
    plot_map(nav_map)                        # a matplotlib picture
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

MAP_SETS = ("train", "test", "random")


@dataclass(frozen=True)
class MapConfig:
    """How maps are drawn. Source values where the source gives them, ours elsewhere."""

    start: tuple[float, float] = (0.0, 0.0)  # ours: the robot's start position (m)
    start_yaw: float = 0.0  # ours: facing the goal
    goal: tuple[float, float] = (1.5, 0.0)  # source 3.1: g = [1.5, 0.0, 0.0]
    arena: tuple[float, float, float, float] = (-0.3, 1.8, -0.6, 0.6)  # ours: x_min, x_max, y_min, y_max (m)
    wall_thickness: float = 0.02  # ours: the arena's boundary walls (m)
    # Obstacles live in this band between start and goal: x_min, x_max, y_min, y_max (m).
    obstacle_zone: tuple[float, float, float, float] = (0.25, 1.25, -0.45, 0.45)  # ours
    n_circles: tuple[int, int] = (3, 5)  # ours: "several static obstacles" (source 4.2), inclusive range
    circle_radius: tuple[float, float] = (0.04, 0.10)  # ours (m)
    n_walls: tuple[int, int] = (1, 2)  # ours: thin walls make the field's local minima
    wall_length: tuple[float, float] = (0.15, 0.35)  # ours (m)
    wall_width: float = 0.03  # ours (m)
    clearance: float = 0.15  # ours: free radius around start and goal (m)
    require_blocked: bool = True  # ours: some obstacle must touch the straight start-goal corridor
    robot_radius: float = 0.037  # e-puck body radius (74 mm diameter), e-puck datasheet
    passage_margin: float = 0.01  # ours: a path must keep this much air beside the body (m)
    grid_resolution: float = 0.01  # ours: cell size of the solvability check (m)
    train_seed: int = 1_000  # ours: training maps use seeds train_seed + 0..n_train-1
    test_seed: int = 2_000  # ours: test maps use seeds test_seed + 0..n_test-1 (disjoint)
    random_seed: int = 1_000_000  # ours: "random" maps use seeds from here up
    n_train: int = 5  # source 4.3: N = 5 training maps
    n_test: int = 100  # source 4.3: 100 held-out maps
    max_tries: int = 200  # ours: redraws before giving up on a seed

    def validate(self) -> None:
        x0, x1, y0, y1 = self.arena
        if not (x0 < x1 and y0 < y1):
            raise ValueError(f"arena must be (x_min, x_max, y_min, y_max) with min < max, got {self.arena}")
        for name in ("start", "goal"):
            x, y = getattr(self, name)
            if not (x0 < x < x1 and y0 < y < y1):
                raise ValueError(f"{name} {getattr(self, name)} lies outside the arena {self.arena}")
        for name in ("n_circles", "n_walls", "circle_radius", "wall_length"):
            lo, hi = getattr(self, name)
            if lo > hi or lo < 0:
                raise ValueError(f"{name} must be a (low, high) range with 0 <= low <= high, got {(lo, hi)}")
        train = range(self.train_seed, self.train_seed + self.n_train)
        test = range(self.test_seed, self.test_seed + self.n_test)
        if set(train) & set(test) or max(train.stop, test.stop) > self.random_seed:
            raise ValueError(
                f"map seed ranges must be disjoint: train {train}, test {test}, random from {self.random_seed}"
            )
        if self.robot_radius <= 0 or self.grid_resolution <= 0:
            raise ValueError("robot_radius and grid_resolution must be positive")


@dataclass(frozen=True)
class NavMap:
    """One obstacle map: disks ``(x, y, r)`` and walls ``(cx, cy, length, width, angle)``."""

    seed: int
    circles: tuple[tuple[float, float, float], ...]
    boxes: tuple[tuple[float, float, float, float, float], ...]
    start: tuple[float, float]
    start_yaw: float
    goal: tuple[float, float]
    arena: tuple[float, float, float, float]
    path_length: float = field(default=float("nan"))  # shortest grid path for the robot's centre (m)

    def box_corners(self, box: Any) -> np.ndarray:
        """The four corners of a wall, counter-clockwise, as a (4, 2) array."""
        cx, cy, length, width, angle = box
        c, s = math.cos(angle), math.sin(angle)
        half = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * [length / 2, width / 2]
        return half @ np.array([[c, s], [-s, c]]) + [cx, cy]


def map_seed(map_set: str, index: int, config: MapConfig = MapConfig()) -> int:
    """The seed of map ``index`` in ``map_set`` ("train": 0..4, "test": 0..99, "random": any)."""
    if map_set not in MAP_SETS:
        raise ValueError(f"map_set must be one of {MAP_SETS}, got {map_set!r}")
    limit = {"train": config.n_train, "test": config.n_test}.get(map_set)
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or index < 0 or (limit and index >= limit):
        raise ValueError(
            f"map_index for map_set {map_set!r} must be an integer in 0..{(limit or 2**31) - 1}, got {index!r}"
        )
    base = {"train": config.train_seed, "test": config.test_seed, "random": config.random_seed}[map_set]
    return base + int(index)


# -- the solvability check -------------------------------------------------------------
def _grid(config: MapConfig):
    x0, x1, y0, y1 = config.arena
    res = config.grid_resolution
    xs = np.arange(x0 + res / 2, x1, res)
    ys = np.arange(y0 + res / 2, y1, res)
    return np.meshgrid(xs, ys)  # gx[row, col], gy[row, col]


def occupancy(circles: Any, boxes: Any, config: MapConfig, inflate: float = 0.0) -> np.ndarray:
    """Boolean grid (rows = y, cols = x): True where a point is within ``inflate`` of an obstacle or wall."""
    gx, gy = _grid(config)
    x0, x1, y0, y1 = config.arena
    edge = config.wall_thickness / 2 + inflate
    occ = (gx < x0 + edge) | (gx > x1 - edge) | (gy < y0 + edge) | (gy > y1 - edge)
    for x, y, r in circles:
        occ |= (gx - x) ** 2 + (gy - y) ** 2 <= (r + inflate) ** 2
    for box in boxes:
        occ |= box_distance(gx, gy, box) <= inflate + 1e-9
    return occ


def box_distance(x: float | np.ndarray, y: float | np.ndarray, box: tuple) -> float | np.ndarray:
    """Distance from points (x, y) (scalars or arrays) to a wall ``(cx, cy, length, width, angle)``; 0 inside."""
    cx, cy, length, width, angle = box
    c, s = math.cos(angle), math.sin(angle)
    u = (x - cx) * c + (y - cy) * s  # along the wall
    v = -(x - cx) * s + (y - cy) * c  # across it
    return np.hypot(np.maximum(np.abs(u) - length / 2, 0.0), np.maximum(np.abs(v) - width / 2, 0.0))


def _cell(point, config: MapConfig):
    x0, _, y0, _ = config.arena
    return int((point[1] - y0) / config.grid_resolution), int((point[0] - x0) / config.grid_resolution)


def shortest_path_length(free: np.ndarray, start_cell: Any, goal_cell: Any, resolution: float) -> float:
    """Length (m) of the shortest 4-connected path through ``free`` cells, or inf when none.

    A flood fill: each round grows the reached set by one cell in every direction.
    """
    if not (free[start_cell] and free[goal_cell]):
        return math.inf
    reached = np.zeros_like(free)
    reached[start_cell] = True
    for rounds in range(1, free.size):
        grown = reached.copy()
        grown[1:] |= reached[:-1]
        grown[:-1] |= reached[1:]
        grown[:, 1:] |= reached[:, :-1]
        grown[:, :-1] |= reached[:, 1:]
        grown &= free
        if grown[goal_cell]:
            return rounds * resolution
        if (grown == reached).all():
            return math.inf
        reached = grown
    return math.inf


def _blocks_straight_line(circles, boxes, config: MapConfig) -> bool:
    """Does any obstacle touch the corridor the robot sweeps driving straight to the goal?"""
    (sx, sy), (gx, gy) = config.start, config.goal
    n = max(int(math.hypot(gx - sx, gy - sy) / (config.grid_resolution / 2)), 2)
    pts = np.linspace([sx, sy], [gx, gy], n)
    r = config.robot_radius
    for x, y, rad in circles:
        if np.min(np.hypot(pts[:, 0] - x, pts[:, 1] - y)) <= rad + r:
            return True
    return any(np.min(box_distance(pts[:, 0], pts[:, 1], box)) <= r for box in boxes)


def _clear_of(point, circles, boxes, radius: float) -> bool:
    px, py = point
    for x, y, r in circles:
        if math.hypot(px - x, py - y) < r + radius:
            return False
    return all(box_distance(px, py, box) >= radius for box in boxes)


# -- drawing maps ------------------------------------------------------------------------
def _draw(rng: np.random.Generator, config: MapConfig):
    zx0, zx1, zy0, zy1 = config.obstacle_zone
    circles = []
    for _ in range(rng.integers(config.n_circles[0], config.n_circles[1] + 1)):
        r = rng.uniform(*config.circle_radius)
        circles.append((float(rng.uniform(zx0, zx1)), float(rng.uniform(zy0, zy1)), float(r)))
    boxes = []
    for _ in range(rng.integers(config.n_walls[0], config.n_walls[1] + 1)):
        boxes.append(
            (
                float(rng.uniform(zx0, zx1)),
                float(rng.uniform(zy0, zy1)),
                float(rng.uniform(*config.wall_length)),
                float(config.wall_width),
                float(rng.uniform(0, math.pi)),
            )
        )
    return circles, boxes


def generate_map(seed: int, config: MapConfig = MapConfig()) -> NavMap:
    """Draw the map of ``seed``: redraw until it is clear at start and goal, blocked on the straight line, and solvable."""
    config.validate()
    rng = np.random.default_rng(seed)
    inflate = config.robot_radius + config.passage_margin
    for _ in range(config.max_tries):
        circles, boxes = _draw(rng, config)
        if not all(_clear_of(p, circles, boxes, config.clearance) for p in (config.start, config.goal)):
            continue
        if config.require_blocked and not _blocks_straight_line(circles, boxes, config):
            continue
        free = ~occupancy(circles, boxes, config, inflate=inflate)
        length = shortest_path_length(
            free, _cell(config.start, config), _cell(config.goal, config), config.grid_resolution
        )
        if math.isfinite(length):
            (sx, sy), (gx, gy), (x0, x1, y0, y1) = config.start, config.goal, config.arena  # lists from JSON too
            return NavMap(
                seed=int(seed),
                circles=tuple(circles),
                boxes=tuple(boxes),
                start=(sx, sy),
                start_yaw=config.start_yaw,
                goal=(gx, gy),
                arena=(x0, x1, y0, y1),
                path_length=length,
            )
    raise ValueError(f"no solvable map for seed {seed} in {config.max_tries} tries; loosen the MapConfig")


@lru_cache(maxsize=512)
def get_map(seed: int, config: MapConfig = MapConfig()) -> NavMap:
    """``generate_map`` with a cache: the env asks for the same few maps again and again."""
    return generate_map(seed, config)


def plot_map(nav_map: NavMap, ax: Any = None, obstacle_color: str = "0.6") -> Any:
    """Draw a map with matplotlib (obstacles grey, start a black circle, goal a black star, like the source's Figure 2)."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Polygon, Rectangle

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 3.6))
    x0, x1, y0, y1 = nav_map.arena
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, lw=2, ec="0.2"))
    for x, y, r in nav_map.circles:
        ax.add_patch(Circle((x, y), r, color=obstacle_color))
    for box in nav_map.boxes:
        ax.add_patch(Polygon(nav_map.box_corners(box), color=obstacle_color))
    ax.plot(*nav_map.start, "ko", ms=8)
    ax.plot(*nav_map.goal, "k*", ms=14)
    ax.set_xlim(x0 - 0.02, x1 + 0.02)
    ax.set_ylim(y0 - 0.02, y1 + 0.02)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    return ax
