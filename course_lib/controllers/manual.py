"""Manual control of the underwater robot: you are the policy (the source's "keyboard" row).

Two pieces:

- :class:`ManualController`, a policy fed by key events. ``act(obs)`` returns the action
  of the keys held right now, so ``course_lib.evaluate`` can run it like any controller.
  Events are plain dicts in the format of browser key events (``{"type": "keydown",
  "key": "ArrowLeft"}``), which is how tests drive it without a browser.
- :class:`ManualPanel`, an ipywidgets panel for JupyterLab: the live frame, buttons for
  the three thrusters, a box to type keys into, and a Play widget that steps the
  simulation at the env's frame rate. With the ``ipyevents`` package installed, real
  keydown/keyup events on the frame are used as well. :class:`ScoredPanel`
  (:func:`manual_scoreboard`) adds a running score, chapter 04's keyboard row.

Keys name the direction you want to go, not the thruster: left (``ArrowLeft`` or
``a``) fires the right-side thruster, which pushes the robot left; up (``ArrowUp`` or
``w``) fires the bottom thruster; right (``ArrowRight`` or ``d``) fires the left-side
thruster. A button press or a typed key fires its thruster for ``pulse_steps`` steps,
since neither can tell how long a key is held.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

# direction -> discrete action of course_lib/Underwater-v0 (1 right-side, 2 bottom, 3 left-side thruster)
DIRECTIONS = {"left": 1, "up": 2, "right": 3}
DEFAULT_KEYMAP = {
    "ArrowLeft": "left",
    "a": "left",
    "A": "left",
    "ArrowUp": "up",
    "w": "up",
    "W": "up",
    "ArrowRight": "right",
    "d": "right",
    "D": "right",
}


class ManualController:
    """A policy whose actions come from key events (or button presses) instead of a network."""

    def __init__(self, env=None, continuous: bool | None = None, keymap: dict | None = None, pulse_steps: int = 5):
        if continuous is None:
            continuous = env is not None and getattr(env.unwrapped.action_space, "shape", ()) == (3,)
        if pulse_steps < 1:
            raise ValueError(f"pulse_steps must be at least 1, got {pulse_steps}")
        self.continuous = bool(continuous)
        self.keymap = dict(DEFAULT_KEYMAP if keymap is None else keymap)
        bad = set(self.keymap.values()) - set(DIRECTIONS)
        if bad:
            raise ValueError(f"keymap directions must be among {sorted(DIRECTIONS)}, got {sorted(bad)}")
        self.pulse_steps = int(pulse_steps)
        self.held: list[str] = []  # directions whose key is down, most recent last
        self.pulses: dict[str, int] = {}  # direction -> steps of thrust left from a button or typed key

    # -- feeding it -------------------------------------------------------------------
    def handle_event(self, event: dict) -> None:
        """Take a key event ``{"type": "keydown" | "keyup", "key": ...}``; unknown keys are ignored."""
        kind, key = event.get("type"), event.get("key")
        if kind not in ("keydown", "keyup"):
            raise ValueError(f"key event type must be 'keydown' or 'keyup', got {kind!r}")
        direction = self.keymap.get(key)
        if direction is None:
            return
        if direction in self.held:
            self.held.remove(direction)
        if kind == "keydown":
            self.held.append(direction)

    def press(self, key: str) -> None:
        self.handle_event({"type": "keydown", "key": key})

    def release(self, key: str) -> None:
        self.handle_event({"type": "keyup", "key": key})

    def pulse(self, key_or_direction: str, steps: int | None = None) -> None:
        """Fire the thruster of a key (or direction) for the next ``steps`` steps (a button press)."""
        direction = self.keymap.get(key_or_direction, key_or_direction)
        if direction not in DIRECTIONS:
            raise ValueError(
                f"unknown key or direction {key_or_direction!r}; use one of {sorted(self.keymap)} "
                f"or {sorted(DIRECTIONS)}"
            )
        self.pulses[direction] = self.pulse_steps if steps is None else int(steps)

    def reset(self) -> None:
        """Release everything (called by ``evaluate`` before each episode)."""
        self.held.clear()
        self.pulses.clear()

    # -- the policy -------------------------------------------------------------------
    def active(self) -> list[str]:
        """Directions firing now: held keys, then pulses, most recent last."""
        pulsing = [d for d, n in self.pulses.items() if n > 0 and d not in self.held]
        return pulsing + self.held

    def act(self, obs: np.ndarray | None = None, deterministic: bool = True) -> Any:
        active = self.active()
        for d in list(self.pulses):  # a step of every pulse is used up
            self.pulses[d] -= 1
            if self.pulses[d] <= 0:
                del self.pulses[d]
        if self.continuous:
            throttles = np.zeros(3, dtype=np.float32)  # [right, bottom, left]
            for d in active:
                throttles[DIRECTIONS[d] - 1] = 1.0
            return throttles
        return DIRECTIONS[active[-1]] if active else 0  # the discrete robot fires one thruster: the latest


class ManualPanel:
    """Fly the robot yourself in JupyterLab: ``ManualPanel(gym.make(..., render_mode="rgb_array"))``.

    Press Play (or Step), then steer with the buttons or by typing a/w/d into the key box.
    ``panel.tick()`` advances one step, so the panel is also testable without a browser.
    """

    def __init__(self, env, seed: int = 0, pulse_steps: int = 5, show: bool = True):
        import ipywidgets as widgets
        from IPython.display import display

        if env.unwrapped.render_mode != "rgb_array":
            raise ValueError("ManualPanel needs an env made with render_mode='rgb_array'")
        self.env, self.seed = env, seed
        self.controller = ManualController(env, pulse_steps=pulse_steps)
        self.image = widgets.Image(format="png")
        self.status = widgets.HTML()
        buttons = []
        for label, direction in (("◀ left", "left"), ("▲ up", "up"), ("right ▶", "right")):
            b = widgets.Button(description=label, layout=widgets.Layout(width="90px"))
            b.on_click(lambda _b, d=direction: self.controller.pulse(d))
            buttons.append(b)
        self.buttons = dict(zip(("left", "up", "right"), buttons, strict=True))
        self.keybox = widgets.Text(placeholder="click here, type a / w / d", layout=widgets.Layout(width="220px"))
        self.keybox.observe(self._typed, names="value")
        step = widgets.Button(description="Step")
        step.on_click(lambda _b: self.tick())
        again = widgets.Button(description="New episode", button_style="warning")
        again.on_click(lambda _b: self.new_episode())
        fps = env.unwrapped.metadata.get("render_fps", 20)
        self.play = widgets.Play(interval=int(1000 / fps), max=10**6, show_repeat=False)
        self.play.observe(lambda _change: self.tick(), names="value")
        self._attach_keyboard(widgets)
        self.widget = widgets.VBox(
            [self.image, widgets.HBox([self.play, step, again]), widgets.HBox([*buttons, self.keybox]), self.status]
        )
        self.new_episode()
        if show:
            display(self.widget)

    def _attach_keyboard(self, widgets):
        """Real key events on the frame, when the optional ipyevents package is there."""
        try:
            from ipyevents import Event
        except ImportError:
            self.key_events = None
            return
        self.key_events = Event(source=self.image, watched_events=["keydown", "keyup"], prevent_default_action=True)
        self.key_events.on_dom_event(self.controller.handle_event)

    def _typed(self, change):
        for ch in change["new"]:
            if ch in self.controller.keymap:
                self.controller.pulse(ch)
        if change["new"]:
            self.keybox.value = ""

    def new_episode(self) -> None:
        self.obs, self.info = self.env.reset(seed=self.seed)
        self.seed += 1
        self.controller.reset()
        self.total, self.done = 0.0, False
        self._show()

    def tick(self) -> None:
        """One step with the action of the keys pressed now (nothing once the episode is over)."""
        if self.done:
            return
        self.obs, reward, terminated, truncated, self.info = self.env.step(self.controller.act(self.obs))
        self.total += reward
        self.done = terminated or truncated
        self._show()

    def _show(self) -> None:
        import io

        from PIL import Image

        buf = io.BytesIO()
        Image.fromarray(self.env.render()).save(buf, format="png")
        self.image.value = buf.getvalue()
        i = self.info
        verdict = ""
        if self.done:
            verdict = (
                "<b>landed on the flag!</b>"
                if i["success"]
                else "<b>crashed</b>"
                if i["crashed"]
                else "<b>episode over</b>"
            )
        self.status.value = (
            f"return {self.total:.1f} &nbsp; waypoints {i['waypoints_passed']} &nbsp; "
            f"speed {i['landing_speed']:.2f} m/s &nbsp; distance {i['distance']:.1f} m &nbsp; {verdict}"
        )


class ScoredPanel(ManualPanel):
    """A :class:`ManualPanel` that counts every episode you fly, so that your own success rate
    can sit beside the agents' (the source's keyboard row). ``scores`` holds one
    ``{"success", "return", "crashed"}`` dict per finished episode; :meth:`summary` gives their
    success rate and mean return."""

    def __init__(self, *args, **kwargs):
        self.scores: list[dict] = []
        super().__init__(*args, **kwargs)

    def tick(self) -> None:
        was_done = self.done
        super().tick()
        if self.done and not was_done:  # an episode just ended: count it
            self.scores.append(
                {
                    "success": bool(self.info["success"]),
                    "return": float(self.total),
                    "crashed": bool(self.info["crashed"]),
                }
            )
            s = self.summary()
            self.status.value += (
                f"<br>your score: {s['episodes']} episodes, success "
                f"{s['success_rate']:.0%}, mean return {s['mean_return']:.1f}"
            )

    def summary(self) -> dict:
        n = len(self.scores)
        return {
            "episodes": n,
            "success_rate": sum(s["success"] for s in self.scores) / n if n else float("nan"),
            "mean_return": sum(s["return"] for s in self.scores) / n if n else float("nan"),
        }


def manual_scoreboard(env: gym.Env, seed: int = 2000, show: bool = True) -> ScoredPanel:
    """Chapter 04's manual-control panel with a running score (see :class:`ScoredPanel`).
    ``env`` must be made with ``render_mode="rgb_array"``."""
    return ScoredPanel(env, seed=seed, show=show)
