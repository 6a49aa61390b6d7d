"""The live training panel of the Stewart chapter: watch the agent learn ([sources: parallel robots], section 6).

On the left, the Stewart platform in meshcat tracking its target (the gold ring; the red dot
is the platform centre). On the right, the reward curve, growing as training goes on. Above
them the source's controls and readouts::

    [Train]  [Step]  Speed [----o----]
    Episode: 12   Error: 7.3 mm   Reward: 4210.5   Steps: 12,000   Best (this run): 4388.0 (6.1 mm)

- **Train** starts training *from scratch* (a fresh agent, same seed) and runs
  ``train_episodes`` episodes, redrawing after each; while it runs the button reads
  **Stop** and clicking it ends the run at the end of the current episode (the button reads
  *Stopping...* until then).
- **Step** advances one episode: the agent learns for one episode's worth of steps
  (``episode_steps``), then the current policy (deterministic) plays one episode on the
  panel's fixed display seed, and that episode is what the view replays.
- **Speed** is the replay speed of the view (1 = real time, the env's 100 Hz).

The readouts are of the displayed episode: its RMS position error and its return; ``Steps``
counts the agent's environment steps, ``Episode`` the panel's episodes so far (one per Step, or
per episode of Train: the count the status line gives when training ends), ``Best (this run)``
the best return of this run's displayed episodes (with its error). A policy loaded from elsewhere
and shown with ``show_policy`` (a checkpoint) is a reference: ``Loaded policy`` in the readout and
a dashed line on the curve, never this run's best.

The view is a static meshcat page in an iframe (``viz/meshcat_scene.py``), rebuilt after
each episode, so the panel needs no meshcat server. Everything the buttons do is a method
(``train``, ``step``, ``stop``) and every readout an attribute, so a test (or a notebook
cell) drives the panel from the kernel without a browser: ``panel.step_button.click()``,
``panel.speed.value = 2``.
"""

from __future__ import annotations

import io
import math
import threading
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from course_lib.viz.meshcat_scene import iframe, stewart_scene

RECORD_EVERY = 4  # keep every 4th control step: 25 frames per simulated second at 100 Hz


class LivePanel:
    """Train an agent on a Stewart env and show each episode (see the module docstring).

    ``make_env()`` builds the env (the agent gets its own copy, the panel one for display);
    ``make_agent(make_env)`` builds a fresh agent (e.g. ``lambda f: SAC(f, SACConfig(...))``).
    ``background=True`` runs Train in a thread so that the notebook stays responsive (and
    Stop works); ``False`` runs it in the caller, as a test wants.
    """

    def __init__(
        self,
        make_env: Callable,
        make_agent: Callable,
        episode_steps: int = 1000,
        train_episodes: int = 30,
        display_seed: int = 0,
        view_height: int = 360,
        background: bool = True,
    ):
        for name, value in (
            ("episode_steps", episode_steps),
            ("train_episodes", train_episodes),
            ("view_height", view_height),
        ):
            if not isinstance(value, (int, np.integer)) or value < 1:
                raise ValueError(f"LivePanel {name} must be a positive integer, got {value!r}")
        import ipywidgets as w

        self.make_env, self.make_agent = make_env, make_agent
        self.episode_steps, self.train_episodes = int(episode_steps), int(train_episodes)
        self.display_seed, self.view_height, self.background = display_seed, int(view_height), background
        self.env = make_env()
        self.agent: Any = None  # the agent make_agent builds (any course agent), None until the first step
        self.history: dict[str, list] = {"step": [], "return": [], "rms_mm": []}  # one entry per displayed episode
        self.best: tuple[float, float] | None = None  # (return, rms mm) of the best episode of this run shown
        self.reference: tuple[float, float] | None = None  # (return, rms mm) of a loaded policy shown (show_policy)
        self._last_qpos = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

        self.train_button = w.Button(description="Train", button_style="success", tooltip="train from scratch")
        self.step_button = w.Button(description="Step", tooltip="advance one episode")
        self.speed = w.FloatSlider(
            value=1.0, min=0.25, max=4.0, step=0.25, description="Speed", continuous_update=False
        )
        self.readout = w.HTML()
        self.status = w.HTML()
        self.view = w.HTML(layout=w.Layout(width="55%"))
        self.curve = w.Image(format="png", layout=w.Layout(width="45%"))
        self.train_button.on_click(lambda _: self._on_train())
        self.step_button.on_click(lambda _: self.step())
        self.speed.observe(lambda _: self._redraw_view(), names="value")
        self.widget = w.VBox(
            [
                w.HBox([self.train_button, self.step_button, self.speed]),
                self.readout,
                w.HBox([self.view, self.curve]),
                self.status,
            ]
        )
        self._show_still()
        self._update_readout(None, None)

    # -- what the buttons do ---------------------------------------------------------------
    def reset_agent(self) -> None:
        """A fresh agent: training starts again from scratch."""
        if self.agent is not None:
            self.agent.close()
        self.agent = self.make_agent(self.make_env)
        self.history = {"step": [], "return": [], "rms_mm": []}
        self.best = None  # the best episode shown of this run (Step / Train)

    def step(self) -> dict:
        """Learn for one episode's worth of steps, then play and show one episode."""
        if self.agent is None:
            self.reset_agent()
        assert self.agent is not None  # reset_agent made one
        self.agent.learn(self.agent.step + self.episode_steps, progress=False)
        return self.show_policy(self.agent.policy(), step=self.agent.step)

    def train(self, episodes: int | None = None) -> None:
        """From scratch: a fresh agent, then ``episodes`` (default ``train_episodes``) steps."""
        episodes = self.train_episodes if episodes is None else episodes
        if not isinstance(episodes, (int, np.integer)) or episodes < 1:
            raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
        self._stop.clear()
        self.reset_agent()
        try:
            for _ in range(episodes):
                self.step()
                if self._stop.is_set():  # checked after each episode: Stop ends the one under way
                    break
            shown = len(self.history["step"])  # the count the readout's Episode shows
            self.status.value = (
                f"stopped after {shown} episodes" if self._stop.is_set() else f"trained {shown} episodes from scratch"
            )
        except Exception as err:  # show it in the panel too: a thread's error is otherwise lost
            self.status.value = f"<b>training failed:</b> {type(err).__name__}: {err}"
            raise
        finally:
            self.train_button.description, self.train_button.button_style = "Train", "success"
            self.train_button.disabled = False

    def stop(self) -> None:
        """End a running Train at the end of its current episode (the button says so at once)."""
        self._stop.set()
        if self.running:
            self.train_button.description, self.train_button.disabled = "Stopping...", True
            self.status.value = "stopping at the end of this episode"

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def _on_train(self) -> None:
        if self.running:
            self.stop()
            return
        self.train_button.description, self.train_button.button_style = "Stop", "warning"
        if self.background:
            self._thread = threading.Thread(target=self.train, daemon=True)
            self._thread.start()
        else:
            self.train()

    # -- showing an episode -----------------------------------------------------------------
    def show_policy(self, policy: Any, step: int | None = None) -> dict:
        """Play ``policy`` for one episode on the display seed and show it (also for a loaded
        checkpoint: ``panel.show_policy(load_policy(path))``). Returns the episode's numbers."""
        ep = play_episode(self.env, policy, seed=self.display_seed, max_steps=self.episode_steps)
        steps_played, rms_mm, ret = ep["steps"], ep["rms_mm"], ep["return"]
        if step is not None:
            self.history["step"].append(int(step))
            self.history["return"].append(ret)
            self.history["rms_mm"].append(float(rms_mm))
        if step is None:  # a policy from elsewhere (a checkpoint): a reference line, not this run's best
            self.reference = (ret, float(rms_mm))
        elif self.best is None or ret > self.best[0]:
            self.best = (ret, float(rms_mm))
        self._last_qpos = ep["qpos"]
        self._redraw_view()
        self._redraw_curve()
        self._update_readout(rms_mm, ret, steps_played if ep["terminated"] else None)
        return {"return": ret, "rms_mm": float(rms_mm), "steps": steps_played}

    @property
    def fps(self) -> float:
        """Frames per second of the replay: real time times the Speed slider."""
        return self.speed.value / (RECORD_EVERY * self.env.unwrapped.config.dt)

    def _redraw_view(self) -> None:
        if self._last_qpos is None:
            return
        scene = stewart_scene(self.env, self._last_qpos, fps=self.fps)
        self.view.value = iframe(scene.html(), height=self.view_height)

    def _show_still(self) -> None:
        self.env.reset(seed=self.display_seed)
        self._last_qpos = self.env.unwrapped.data.qpos.copy()[None]
        self._redraw_view()
        self._last_qpos = None

    def _redraw_curve(self) -> None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(4.6, 3.2), dpi=80)
        ax = fig.add_subplot()
        log = self.agent.log if self.agent is not None else None
        if log is not None and len(log):
            ax.plot(log.steps, log.returns, color="0.7", lw=1, label="training episodes")
        if self.history["step"]:
            ax.plot(
                self.history["step"],
                self.history["return"],
                "o-",
                color="tab:red",
                ms=3,
                label="shown episode (deterministic)",
            )
        ax.set_xlabel("environment steps")
        ax.set_ylabel("episode return")
        ax.set_title("reward curve")
        if self.reference is not None:
            ax.axhline(self.reference[0], color="tab:green", ls="--", lw=1, label="loaded policy")
        if ax.has_data() or self.reference is not None:
            ax.legend(fontsize=7, loc="lower right")
        fig.tight_layout()
        buf = io.BytesIO()
        fig.savefig(buf, format="png")
        self.curve.value = buf.getvalue()

    def _update_readout(self, rms_mm, ret, steps_played=None) -> None:
        episodes = len(self.history["step"])  # panel episodes (Step or Train), as the status counts them
        steps = self.agent.step if self.agent is not None else 0
        error = "--" if rms_mm is None else f"{rms_mm:.1f} mm"
        if steps_played is not None:  # the episode ended early: the platform fell or left the workspace
            error += f" (fell after {steps_played} steps)"
        reward = "--" if ret is None else f"{ret:.1f}"
        best = "--" if self.best is None else f"{self.best[0]:.1f} ({self.best[1]:.1f} mm)"
        self.values = {"episode": episodes, "error": error, "reward": reward, "steps": steps, "best": best}
        loaded = ""
        if self.reference is not None:
            self.values["loaded"] = f"{self.reference[0]:.1f} ({self.reference[1]:.1f} mm)"
            loaded = f" &nbsp; <b>Loaded policy:</b> {self.values['loaded']}"
        self.readout.value = (
            f"<b>Episode:</b> {episodes} &nbsp; <b>Error:</b> {error} &nbsp; "
            f"<b>Reward:</b> {reward} &nbsp; <b>Steps:</b> {steps:,} &nbsp; <b>Best (this run):</b> {best}{loaded}"
        )

    def _ipython_display_(self):
        from IPython.display import display

        display(self.widget)


def play_episode(
    env: gym.Env,
    policy: Any,
    seed: int | None = None,
    max_steps: int | None = None,
    every: int = RECORD_EVERY,
    options: dict | None = None,
) -> dict:
    """One deterministic episode of ``policy`` (anything with ``act(obs)``, or a function):
    every ``every``-th ``qpos`` for the view, the return, and the RMS position error (mm) over
    the steps played, also when ``max_steps`` cuts the episode before the env's own end.
    ``options`` go to ``reset`` (e.g. ``{"trajectory": "circle"}``)."""
    act = policy.act if hasattr(policy, "act") else policy
    if hasattr(policy, "reset"):
        policy.reset()
    base = env.unwrapped
    obs, info = env.reset(seed=seed, options=options)
    frames, ret, sq, steps = [base.data.qpos.copy()], 0.0, 0.0, 0
    while max_steps is None or steps < max_steps:
        obs, reward, terminated, truncated, info = env.step(act(obs))
        ret += float(reward)
        sq += info["position_error"] ** 2
        steps += 1
        if steps % every == 0:
            frames.append(base.data.qpos.copy())
        if terminated or truncated:
            break
    return {
        "qpos": np.array(frames),
        "return": ret,
        "rms_mm": 1000.0 * math.sqrt(sq / max(steps, 1)),
        "steps": steps,
        "terminated": bool(terminated),
    }


def sac_panel(experiment: Any, episode_steps: int = 1000, **kwargs: Any) -> LivePanel:
    """A panel that trains an experiment row (e.g. ``experiments.get("stewart", "sac")``)."""

    def make_agent(make_env):
        return experiment.agent_class()(make_env, experiment.config)

    return LivePanel(experiment.make_env, make_agent, episode_steps=episode_steps, **kwargs)
