"""Target trajectories for the Stewart platform: where the platform should be at time t.

A trajectory is a function of time returning a 6-D pose ``(x, y, z, roll, pitch, yaw)``
relative to the platform's home pose (metres and radians). Every one starts at the
home pose at t = 0, so an episode begins with a small tracking error, stays within
8 cm of home (the env's workspace is a 10 cm ball), and draws
its parameters (size, direction, phase) from the env's random generator, so that the
agent cannot memorise one path.

The source's worked example (section 5) tracks "a circular trajectory in the xz-plane
while maintaining constant height". Its picture is a three.js scene, where y points
up, so its xz-plane is horizontal. MuJoCo's z points up: here the circle lies in the
horizontal xy-plane at constant height z, which is the same motion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TRAJECTORIES = ("circle", "sinusoid", "point_to_point", "figure_eight")


@dataclass
class TrajectoryConfig:
    """Ranges that the random trajectory parameters are drawn from (uniformly)."""

    duration: float = 10.0  # s; one full circle / figure-eight per 1000-step episode (source, section 5.2)
    radius: tuple[float, float] = (0.02, 0.04)  # m, circle radius: the far side lies 2r from home
    eight_size: tuple[float, float] = (0.02, 0.05)  # m, figure-eight half-length
    sine_amplitude: tuple[float, float] = (0.01, 0.04)  # m, sinusoid amplitude along a random direction
    sine_frequency: tuple[float, float] = (0.1, 0.5)  # Hz
    angle_amplitude: tuple[float, float] = (0.0, 0.05)  # rad, orientation part of sinusoid / point-to-point
    waypoints: int = 4  # point-to-point: number of random waypoints after home
    waypoint_box: float = 0.04  # m, waypoints lie in [-box, box]^3 around home

    def validate(self) -> None:
        for name in ("radius", "eight_size", "sine_amplitude", "sine_frequency", "angle_amplitude"):
            lo, hi = getattr(self, name)
            if not 0 <= lo <= hi:
                raise ValueError(f"trajectory range {name} must satisfy 0 <= low <= high, got {(lo, hi)}")
        if self.duration <= 0:
            raise ValueError(f"trajectory duration must be positive, got {self.duration}")
        if self.waypoints < 1:
            raise ValueError(f"point_to_point needs at least one waypoint, got {self.waypoints}")


def _uniform(rng: np.random.Generator, bounds) -> float:
    return float(rng.uniform(bounds[0], bounds[1]))


def _random_unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def circle(t: np.ndarray, rng: np.random.Generator, cfg: TrajectoryConfig) -> np.ndarray:
    """A horizontal circle through home: constant height and orientation, one lap per episode."""
    r = _uniform(rng, cfg.radius)
    phase = rng.uniform(0, 2 * np.pi)  # where on the circle home sits
    direction = rng.choice([-1.0, 1.0])  # clockwise or counter-clockwise
    angle = phase + direction * 2 * np.pi * t / cfg.duration
    pose = np.zeros((len(t), 6))
    # Centre chosen so that the circle passes through home at t = 0.
    pose[:, 0] = r * (np.cos(angle) - np.cos(phase))
    pose[:, 1] = r * (np.sin(angle) - np.sin(phase))
    return pose


def figure_eight(t: np.ndarray, rng: np.random.Generator, cfg: TrajectoryConfig) -> np.ndarray:
    """A horizontal figure-eight (lemniscate of Gerono) centred at home, one loop per episode."""
    a = _uniform(rng, cfg.eight_size)
    heading = rng.uniform(0, 2 * np.pi)  # the eight's long axis in the horizontal plane
    w = 2 * np.pi * t / cfg.duration
    u, v = a * np.sin(w), a * np.sin(w) * np.cos(w)
    pose = np.zeros((len(t), 6))
    pose[:, 0] = np.cos(heading) * u - np.sin(heading) * v
    pose[:, 1] = np.sin(heading) * u + np.cos(heading) * v
    return pose


def sinusoid(t: np.ndarray, rng: np.random.Generator, cfg: TrajectoryConfig) -> np.ndarray:
    """Oscillation along a random 3-D direction, with a small rotation about a random axis."""
    amp = _uniform(rng, cfg.sine_amplitude)
    freq = _uniform(rng, cfg.sine_frequency)
    ang = _uniform(rng, cfg.angle_amplitude)
    s = np.sin(2 * np.pi * freq * t)[:, None]
    return np.hstack([amp * s * _random_unit(rng), ang * s * _random_unit(rng)])


def point_to_point(t: np.ndarray, rng: np.random.Generator, cfg: TrajectoryConfig) -> np.ndarray:
    """Hold-and-move between random waypoints; each move is a smooth minimum-jerk blend."""
    n = cfg.waypoints
    points = np.zeros((n + 1, 6))
    points[1:, :3] = rng.uniform(-cfg.waypoint_box, cfg.waypoint_box, size=(n, 3))
    points[1:, 3:] = rng.uniform(-1, 1, size=(n, 3)) * _uniform(rng, cfg.angle_amplitude)
    segment = cfg.duration / n
    k = np.minimum((t // segment).astype(int), n - 1)  # which move we are in
    # Move during the first half of each segment, then hold.
    s = np.clip((t - k * segment) / (0.5 * segment), 0.0, 1.0)[:, None]
    blend = 10 * s**3 - 15 * s**4 + 6 * s**5  # minimum-jerk profile: zero speed at both ends
    return points[k] + blend * (points[k + 1] - points[k])


GENERATORS = {"circle": circle, "sinusoid": sinusoid, "point_to_point": point_to_point, "figure_eight": figure_eight}


def make_trajectory(
    name: str, times: np.ndarray, rng: np.random.Generator, cfg: TrajectoryConfig | None = None
) -> np.ndarray:
    """Target poses relative to home at ``times``: an array of shape (len(times), 6)."""
    if name not in GENERATORS:
        raise ValueError(f"unknown trajectory {name!r}; choose one of {TRAJECTORIES}")
    cfg = cfg or TrajectoryConfig()
    return GENERATORS[name](np.asarray(times, dtype=float), rng, cfg)
