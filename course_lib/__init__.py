"""course_lib: the reference package of the course "Reinforcement learning for robots".

Importing it registers the course's environments with gymnasium
(``course_lib/GridWorld-v0``, ``course_lib/Underwater-v0``, ...). Heavy pieces
(torch agents, MuJoCo robots, plots) load only when first used, so that
``import course_lib`` stays fast. On a machine without a display it picks MuJoCo's
offscreen backend first (EGL, else OSMesa; see ``course_lib.rendering_backend``).
"""

from __future__ import annotations

import importlib

from course_lib.rendering_backend import use_headless_backend

# Before anything imports mujoco (it reads MUJOCO_GL once): EGL or OSMesa on a machine without a display.
use_headless_backend()

from course_lib import envs  # noqa: E402, F401  (registers the environments)
from course_lib.settings import QUICK, budget  # noqa: E402

__version__ = "0.1.0"

# Attributes loaded on first access: name -> "module:attribute" (or "module" alone).
_LAZY = {
    "agents": "course_lib.agents",
    "controllers": "course_lib.controllers",
    "viz": "course_lib.viz",
    "tabular": "course_lib.tabular",
    "model_free": "course_lib.model_free",
    "evaluate": "course_lib.evaluate:evaluate",
    "load_policy": "course_lib.agents:load_policy",
}


def __getattr__(name: str):
    target = _LAZY.get(name)
    if target is None:
        raise AttributeError(f"module 'course_lib' has no attribute {name!r}")
    module_name, _, attr = target.partition(":")
    module = importlib.import_module(module_name)
    value = getattr(module, attr) if attr else module
    globals()[name] = value
    return value


__all__ = ["QUICK", "budget", "__version__", *_LAZY]
