"""MuJoCo's OpenGL backend, chosen on ``import course_lib`` so that a machine without a display works.

MuJoCo's Python bindings read ``MUJOCO_GL`` once, when ``mujoco`` is first imported, and default
to GLFW, which needs a display: on a headless server (a lab machine, CI, ``make lab`` over ssh)
the first ``env.render()`` then kills the Jupyter kernel, which no ``try/except`` can catch. So,
as dm_control does, ``course_lib/__init__.py`` calls :func:`use_headless_backend` before anything
imports ``mujoco``: on Linux with no ``DISPLAY`` or ``WAYLAND_DISPLAY`` and ``MUJOCO_GL`` unset, it
sets ``MUJOCO_GL`` to the first of EGL and OSMesa whose library loads. An explicit ``MUJOCO_GL``
is always kept.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys
import warnings
from collections.abc import Callable, Mapping, MutableMapping

HEADLESS_BACKENDS = ("egl", "osmesa")  # the order dm_control tries: EGL is faster (GPU or llvmpipe)
# The shared libraries each backend loads (mujoco.egl / mujoco.osmesa, through PyOpenGL).
LIBRARIES = {
    "egl": ("libEGL.so.1", "libEGL.so", "EGL"),
    "osmesa": ("libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so", "OSMesa"),
}


class NoOffscreenGL(RuntimeError):
    """Neither EGL nor OSMesa can be loaded on a machine without a display."""


def library_loads(backend: str) -> bool:
    """Whether one of ``backend``'s libraries can be loaded (``ctypes.CDLL``)."""
    for name in LIBRARIES[backend]:
        path = name if name.startswith("lib") else ctypes.util.find_library(name)
        if path is None:
            continue
        try:
            ctypes.CDLL(path)
        except OSError:
            continue
        return True
    return False


def choose_mujoco_gl(
    environ: Mapping[str, str],
    platform: str = sys.platform,
    loadable: Callable[[str], bool] = library_loads,
) -> str | None:
    """The ``MUJOCO_GL`` to set, or None to leave MuJoCo's own choice (``MUJOCO_GL`` already set,
    a display present, or not Linux: macOS and Windows have a context without a display server).

    Raises :class:`NoOffscreenGL` when headless and neither backend's library loads.
    """
    if environ.get("MUJOCO_GL") or not platform.startswith("linux"):
        return None
    if environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"):
        return None
    # mujoco.egl and mujoco.osmesa refuse a PYOPENGL_PLATFORM other than their own: follow one set.
    pyopengl = environ.get("PYOPENGL_PLATFORM", "").lower()
    candidates = (pyopengl,) if pyopengl in HEADLESS_BACKENDS else HEADLESS_BACKENDS
    for backend in candidates:
        if loadable(backend):
            return backend
    raise NoOffscreenGL(
        "course_lib: no display and no offscreen OpenGL library (tried "
        + ", ".join(f"{b}: {LIBRARIES[b][0]}" for b in candidates)
        + "): MuJoCo's pictures (env.render(), render_rgb) will raise an error; simulation, "
        "training and the 3-D meshcat views still work. Install EGL (apt install libegl1 "
        "libgl1-mesa-dri) or OSMesa (apt install libosmesa6), or set MUJOCO_GL yourself."
    )


def use_headless_backend(
    environ: MutableMapping[str, str] = os.environ,
    platform: str = sys.platform,
    loadable: Callable[[str], bool] = library_loads,
) -> str | None:
    """Set ``MUJOCO_GL`` in ``environ`` as :func:`choose_mujoco_gl` says; return the value set (or None).

    With no library it warns and still sets ``egl``: rendering then raises a Python error that a
    ``try/except`` catches, where GLFW without a display kills the kernel.
    """
    try:
        choice = choose_mujoco_gl(environ, platform, loadable)
    except NoOffscreenGL as exc:
        warnings.warn(str(exc), RuntimeWarning, stacklevel=2)
        choice = HEADLESS_BACKENDS[0]
    if choice is None:
        return None
    if "mujoco" in sys.modules:  # too late for this process: mujoco read MUJOCO_GL on import
        warnings.warn(
            f"course_lib: mujoco was imported before course_lib on a machine without a display; "
            f"rendering may fail. Import course_lib first, or set MUJOCO_GL={choice} before starting Python.",
            RuntimeWarning,
            stacklevel=2,
        )
    environ["MUJOCO_GL"] = choice
    return choice
