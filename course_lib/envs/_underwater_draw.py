"""Drawing the underwater scene with Pillow: robot, thruster flames, flag, waypoints, current.

Kept apart from the physics so that ``underwater.py`` reads as the MDP alone. Pillow
comes with matplotlib; a frame takes about a millisecond.
"""

from __future__ import annotations

import math
from functools import lru_cache

import gymnasium as gym
import numpy as np
from PIL import Image, ImageDraw

SEABED_DEPTH = 0.6  # m of sand drawn below y = 0


@lru_cache(maxsize=4)
def _background(width: int, height: int, seabed_row: int) -> np.ndarray:
    """Water darkening with depth, sand below the seabed (cached: it never changes)."""
    t = np.linspace(0.0, 1.0, height)[:, None]
    top, deep = np.array([120, 190, 235]), np.array([20, 70, 130])
    img = (top + t[..., None] * (deep - top)).astype(np.uint8)[:, 0, :]
    img = np.repeat(img[:, None, :], width, axis=1)
    img[seabed_row:] = (194, 170, 120)
    return img


def draw_scene(env: gym.Env) -> np.ndarray:
    c = env.config
    s = c.render_px_per_m
    width, height = int(round(c.world_width * s)), int(round((c.world_height + SEABED_DEPTH) * s))

    def px(x, y):  # world metres -> image pixels (y up -> row down)
        return (x * s, height - (y + SEABED_DEPTH) * s)

    img = Image.fromarray(_background(width, height, int(round(height - SEABED_DEPTH * s))))
    draw = ImageDraw.Draw(img)

    # The landing zone and the flag (red, like the source's Figure 1).
    fx = env.target[0]
    draw.line([px(fx - c.target_tolerance, 0.0), px(fx + c.target_tolerance, 0.0)], fill=(60, 200, 90), width=4)
    draw.line([px(fx, 0.0), px(fx, 1.6)], fill=(40, 40, 40), width=2)
    draw.polygon([px(fx, 1.6), px(fx + 0.8, 1.35), px(fx, 1.1)], fill=(220, 30, 30))

    # Waypoints: yellow diamonds, grey once passed; a faint ring shows the pass radius.
    for (wx, wy), passed in zip(env.waypoints, env.passed, strict=True):
        r = c.waypoint_radius
        draw.ellipse([px(wx - r, wy + r), px(wx + r, wy - r)], outline=(230, 230, 160))
        d = 0.35
        colour = (150, 150, 150) if passed else (255, 215, 0)
        draw.polygon([px(wx, wy + d), px(wx + d, wy), px(wx, wy - d), px(wx - d, wy)], fill=colour, outline=(90, 70, 0))

    # The robot: its box, then a flame behind each thruster that is on (length ~ throttle).
    body = env.body
    hw, hh = c.robot_width / 2, c.robot_height / 2
    corners = [body.local_to_world(p) for p in ((-hw, -hh), (hw, -hh), (hw, hh), (-hw, hh))]
    for throttle, (point, force) in zip(env.throttles, env.thrusters, strict=True):
        if throttle <= 0.0:
            continue
        norm = math.hypot(*force) or 1.0
        ux, uy = force[0] / norm, force[1] / norm  # thrust direction; the jet leaves the other way
        length, half = 0.3 + 0.7 * throttle, 0.15
        base = [
            body.local_to_world((point[0] - uy * half, point[1] + ux * half)),
            body.local_to_world((point[0] + uy * half, point[1] - ux * half)),
        ]
        tip = body.local_to_world((point[0] - ux * length, point[1] - uy * length))
        draw.polygon([px(*base[0]), px(*tip), px(*base[1])], fill=(255, 140, 0), outline=(255, 220, 80))
    draw.polygon([px(*p) for p in corners], fill=(250, 200, 40), outline=(30, 30, 30))
    window = body.local_to_world((0.0, hh * 0.2))
    draw.ellipse([px(window[0] - 0.15, window[1] + 0.15), px(window[0] + 0.15, window[1] - 0.15)], fill=(40, 60, 90))

    # The current: a red arrow in the top-left corner; no arrow means still water (as in the source).
    cx, cy = env.current
    strength = math.hypot(cx, cy)
    ox, oy = 1.5, c.world_height - 1.2
    if strength > 1e-9:
        scale = 1.0 / max(c.current_max_speed, 1e-9)  # full strength = 1 m long
        ex, ey = ox + cx * scale, oy + cy * scale
        draw.line([px(ox, oy), px(ex, ey)], fill=(220, 30, 30), width=3)
        ux, uy = cx / strength, cy / strength
        head = [
            (ex, ey),
            (ex - 0.3 * ux - 0.15 * uy, ey - 0.3 * uy + 0.15 * ux),
            (ex - 0.3 * ux + 0.15 * uy, ey - 0.3 * uy - 0.15 * ux),
        ]
        draw.polygon([px(*p) for p in head], fill=(220, 30, 30))
        label = f"current {strength:.2f} m/s"
    else:
        label = "still water"
    draw.text(px(0.3, c.world_height - 0.1), f"step {env.steps}   {label}", fill=(255, 255, 255))
    return np.asarray(img, dtype=np.uint8)
