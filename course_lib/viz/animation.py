"""One episode as a small animation, for the 2-D robots (envs made with ``render_mode="rgb_array"``).

    frames, info = episode_frames(policy, env, seed=1000)
    HTML(animate(frames).to_jshtml())                   # in a notebook

The 3-D robots have their own viewer (:mod:`course_lib.viz.meshcat_scene`).
"""

from __future__ import annotations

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

    anim = animation.FuncAnimation(fig, show, frames=len(frames), interval=interval_ms, blit=True)
    plt.close(fig)
    return anim
