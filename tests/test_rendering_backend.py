"""Headless by default: import course_lib picks MuJoCo's offscreen backend when there is no display."""

import os
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from course_lib import rendering_backend as rb

ROOT = Path(__file__).resolve().parents[1]

EGL_ONLY = {"egl"}.__contains__
OSMESA_ONLY = {"osmesa"}.__contains__
BOTH = {"egl", "osmesa"}.__contains__
NONE = set().__contains__


def test_headless_linux_takes_egl_first_then_osmesa():
    assert rb.choose_mujoco_gl({}, "linux", BOTH) == "egl"
    assert rb.choose_mujoco_gl({}, "linux", EGL_ONLY) == "egl"
    assert rb.choose_mujoco_gl({}, "linux", OSMESA_ONLY) == "osmesa"


@pytest.mark.parametrize("display", [{"DISPLAY": ":0"}, {"WAYLAND_DISPLAY": "wayland-0"}])
def test_a_display_leaves_mujocos_default(display):
    assert rb.choose_mujoco_gl(display, "linux", BOTH) is None
    env = dict(display)
    assert rb.use_headless_backend(env, "linux", BOTH) is None
    assert "MUJOCO_GL" not in env


@pytest.mark.parametrize("value", ["glfw", "osmesa", "egl"])
def test_an_explicit_mujoco_gl_is_kept(value):
    env = {"MUJOCO_GL": value}
    assert rb.choose_mujoco_gl(env, "linux", NONE) is None  # kept even where its library is missing
    assert rb.use_headless_backend(env, "linux", BOTH) is None
    assert env == {"MUJOCO_GL": value}


def test_other_systems_have_a_context_without_a_display_server():
    assert rb.choose_mujoco_gl({}, "darwin", BOTH) is None
    assert rb.choose_mujoco_gl({}, "win32", BOTH) is None


def test_a_set_pyopengl_platform_is_followed():
    # mujoco.egl refuses PYOPENGL_PLATFORM=osmesa (and the other way round)
    assert rb.choose_mujoco_gl({"PYOPENGL_PLATFORM": "osmesa"}, "linux", BOTH) == "osmesa"


def test_no_library_warns_and_does_not_crash(monkeypatch):
    monkeypatch.delitem(sys.modules, "mujoco", raising=False)
    with pytest.raises(rb.NoOffscreenGL, match="libEGL.so.1.*libOSMesa"):
        rb.choose_mujoco_gl({}, "linux", NONE)
    env: dict[str, str] = {}
    with pytest.warns(RuntimeWarning, match="no display and no offscreen OpenGL library.*apt install"):
        assert rb.use_headless_backend(env, "linux", NONE) == "egl"
    # egl all the same: rendering then raises a Python error instead of GLFW killing the kernel
    assert env == {"MUJOCO_GL": "egl"}


def test_the_choice_is_written_into_the_environment(monkeypatch):
    monkeypatch.delitem(sys.modules, "mujoco", raising=False)
    env = {"PATH": "/usr/bin"}
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a normal headless start is silent
        assert rb.use_headless_backend(env, "linux", OSMESA_ONLY) == "osmesa"
    assert env == {"PATH": "/usr/bin", "MUJOCO_GL": "osmesa"}


def test_too_late_when_mujoco_came_first(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", sys.modules.get("mujoco", object()))
    with pytest.warns(RuntimeWarning, match="mujoco was imported before course_lib"):
        rb.use_headless_backend({}, "linux", EGL_ONLY)


def test_library_loads_really_loads(monkeypatch):
    monkeypatch.setitem(rb.LIBRARIES, "present", ("libnot-a-library.so.9", "c"))  # c: find_library finds libc
    monkeypatch.setitem(rb.LIBRARIES, "absent", ("libnot-a-library.so.9", "not-a-library-either"))
    assert rb.library_loads("present")
    assert not rb.library_loads("absent")


def headless_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY")}
    env.pop("PYOPENGL_PLATFORM", None)
    env["COURSE_QUICK"] = "1"
    return env


def expected_backend() -> str:
    try:
        return rb.choose_mujoco_gl({}, "linux") or ""
    except rb.NoOffscreenGL:
        pytest.skip("no EGL or OSMesa on this machine: nothing can render headless")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the headless choice is Linux's")
def test_import_course_lib_renders_without_a_display():
    backend = expected_backend()
    code = (
        "import os, course_lib, gymnasium as gym\n"
        "env = gym.make('course_lib/Stewart-v0', render_mode='rgb_array'); env.reset(seed=0)\n"
        "frame = env.render()\n"
        "print(os.environ['MUJOCO_GL'], frame.shape, float(frame.std()))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], env=headless_env(), capture_output=True, text=True, timeout=300, check=True
    )
    name, *_, std = out.stdout.split()
    assert name == backend
    assert float(std) > 10.0  # a picture of the platform, not a blank frame


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the headless choice is Linux's")
def test_the_bare_nbmake_command_runs_the_3d_chapter_headless():
    """`pytest --nbmake notebooks/...` as a user types it: no MUJOCO_GL, no display (the kernel
    died in chapter 03's first picture before course_lib chose a backend)."""
    expected_backend()
    out = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--nbmake", "notebooks/03_robots_3d.ipynb"],
        cwd=ROOT,
        env=headless_env(),
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]
    assert "1 passed" in out.stdout
