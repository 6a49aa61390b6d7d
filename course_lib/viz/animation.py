"""One episode as a small animation, for the 2-D robots (envs made with ``render_mode="rgb_array"``).

    frames, info = episode_frames(policy, env, seed=1000)
    HTML(animate(frames).to_jshtml())                   # in a notebook

The 3-D robots have their own viewer (:mod:`course_lib.viz.meshcat_scene`).

matplotlib's animation page links its buttons' icons (font-awesome) from a CDN: with no internet
the buttons are blank grey squares. ``animate`` returns an animation whose ``to_jshtml`` draws the
same buttons with inline SVG icons and no link, so a chapter works offline.
"""

from __future__ import annotations

import re
from typing import Any

import gymnasium as gym
import numpy as np

from course_lib.evaluate import make_actor


def episode_frames(
    policy: Any,
    env: gym.Env,
    seed: int,
    every: int = 5,
    max_frames: int = 80,
    deterministic: bool = True,
    options: dict | None = None,
    max_steps: int | None = None,
) -> tuple[list, dict]:
    """Run one episode of ``policy`` (anything ``course_lib.evaluate`` takes), reset with
    ``options`` (e.g. a held-out map) and cut after ``max_steps`` if given; return every
    ``every``-th rendered frame (at most ``max_frames``, thinned evenly, the last one kept) and
    the final info."""
    if every < 1 or max_frames < 2:
        raise ValueError(f"every must be >= 1 and max_frames >= 2, got every={every}, max_frames={max_frames}")
    act = make_actor(policy, deterministic=deterministic)
    if hasattr(policy, "reset"):  # controllers with a memory (e.g. a PD term) start afresh
        policy.reset()
    obs, info = env.reset(seed=seed, options=options)
    frames, t, done = [env.render()], 0, False
    while not done:
        obs, _, terminated, truncated, info = env.step(act(obs, info))
        t += 1
        done = terminated or truncated or (max_steps is not None and t >= max_steps)
        if t % every == 0 or done:
            frames.append(env.render())
    if len(frames) > max_frames:  # keep the animation small: thin evenly, keep the last frame
        keep = np.linspace(0, len(frames) - 1, max_frames).round().astype(int)
        frames = [frames[i] for i in keep]
    return frames, info


# font-awesome's classes in matplotlib's buttons -> the same icon as inline SVG (16 x 16 paths).
_ICON_PATHS = {
    "fa-minus": "M2 7h12v2H2z",
    "fa-plus": "M7 2h2v5h5v2H9v5H7V9H2V7h5z",
    "fa-fast-backward": "M1 2h2v12H1zM9 2 3 8l6 6zM15 2 9 8l6 6z",
    "fa-step-backward": "M3 2h2v12H3zM13 2 5 8l8 6z",
    "fa-play fa-flip-horizontal": "M12 2 2 8l10 6z",
    "fa-pause": "M3 2h4v12H3zM9 2h4v12H9z",
    "fa-play": "M4 2l10 6-10 6z",
    "fa-step-forward": "M11 2h2v12h-2zM3 2l8 6-8 6z",
    "fa-fast-forward": "M13 2h2v12h-2zM1 2l6 6-6 6zM7 2l6 6-6 6z",
}
_ICON = re.compile(r'<i class="fa ([a-z -]+)"></i>')
_CDN_STYLESHEET = re.compile(r"<link[^>]*font-awesome[^>]*>\s*")


def _svg_icon(match: re.Match) -> str:
    path = _ICON_PATHS.get(match.group(1))
    if path is None:  # an icon matplotlib added since: left as it is (tests/test_offline_html.py fails)
        return match.group(0)
    svg = '<svg viewBox="0 0 16 16" width="1em" height="1em" aria-hidden="true">'
    return f'{svg}<path fill="currentColor" d="{path}"/></svg>'


def offline_jshtml(page: str) -> str:
    """matplotlib's animation HTML without its CDN stylesheet, the icons drawn inline."""
    return _ICON.sub(_svg_icon, _CDN_STYLESHEET.sub("", page))


def animate(frames: list, interval_ms: int = 100, width_in: float = 5.0) -> Any:
    """A matplotlib animation of rendered frames (``HTML(anim.to_jshtml())`` in a notebook,
    ``anim.save("x.gif", writer=PillowWriter(fps=10))`` to a file)."""
    import matplotlib.pyplot as plt
    from matplotlib import animation

    if not frames:
        raise ValueError("animate needs at least one frame")
    h, w = frames[0].shape[:2]
    fig, ax = plt.subplots(figsize=(width_in, width_in * h / w), dpi=60)
    ax.set_axis_off()
    fig.subplots_adjust(0, 0, 1, 1)
    image = ax.imshow(frames[0])

    def show(i: int) -> list:
        image.set_data(frames[i])
        return [image]

    class OfflineAnimation(animation.FuncAnimation):  # here, so matplotlib loads only when animating
        def to_jshtml(self, *args: Any, **kwargs: Any) -> str:  # also what _repr_html_ shows
            return offline_jshtml(super().to_jshtml(*args, **kwargs))

    anim = OfflineAnimation(fig, show, frames=len(frames), interval=interval_ms, blit=True)
    plt.close(fig)
    return anim
