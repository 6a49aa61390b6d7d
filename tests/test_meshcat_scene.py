"""meshcat views of MuJoCo models: geometry, animation, static pages, quirks, and a real browser."""

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import mujoco
import numpy as np
import pytest
import umsgpack

from course_lib.viz import meshcat_scene as ms

CHROMIUM = "/usr/bin/chromium"

ALL_SHAPES = """
<mujoco>
  <asset>
    <mesh name="tet" vertex="0 0 0  0.1 0 0  0 0.1 0  0 0 0.1"/>
    <material name="green" rgba="0 1 0 1"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.1" rgba="0.9 0.9 0.9 1"/>
    <body name="arm" pos="0 0 0.5">
      <joint name="hinge" type="hinge" axis="0 1 0"/>
      <geom name="box" type="box" size="0.1 0.05 0.02" rgba="1 0 0 1"/>
      <geom name="ball" type="sphere" pos="0.2 0 0" size="0.05" rgba="0 0 1 1"/>
      <geom name="cap" type="capsule" fromto="0 0 0 0 0 0.3" size="0.02" material="green"/>
      <geom name="cyl" type="cylinder" pos="0 0.2 0" size="0.03 0.1" rgba="1 1 0 1"/>
      <geom name="egg" type="ellipsoid" pos="0 -0.2 0" size="0.05 0.03 0.02" rgba="0 1 1 1"/>
      <geom name="tet" type="mesh" mesh="tet" pos="-0.2 0 0" rgba="1 0 1 1"/>
      <geom name="hidden" type="sphere" size="0.3" group="3"/>
    </body>
  </worldbody>
</mujoco>
"""


def decoded(scene):
    return [umsgpack.unpackb(c) for c in scene.vis.window.commands()]


def objects(scene):
    return {c["path"]: c["object"] for c in decoded(scene) if c["type"] == "set_object"}


def test_every_geom_type_becomes_a_coloured_shape():
    model = mujoco.MjModel.from_xml_string(ALL_SHAPES)
    scene = ms.MeshcatScene(model)
    objs = objects(scene)
    assert len(objs) == 7  # the group-3 collision sphere is not drawn
    colours = {path.rsplit("/", 1)[-1]: obj["materials"][0]["color"] for path, obj in objs.items()}
    gid = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i): f"geom{i:03d}" for i in range(model.ngeom)}
    assert colours[gid["box"]] == 0xFF0000
    assert colours[gid["ball"]] == 0x0000FF
    assert colours[gid["cap"]] == 0x00FF00  # from the material
    types = {path.rsplit("/", 1)[-1]: obj["geometries"][0]["type"] for path, obj in objs.items()}
    assert types[gid["box"]] == "BoxGeometry" and types[gid["ball"]] == "SphereGeometry"
    assert types[gid["cap"]] == types[gid["egg"]] == types[gid["tet"]] == "BufferGeometry"


def test_capsule_mesh_has_the_right_extent():
    verts, faces = ms._rounded_mesh([0.02] * 3, 0.15)
    assert verts[:, 2].max() == pytest.approx(0.17) and verts[:, 2].min() == pytest.approx(-0.17)
    assert np.linalg.norm(verts[:, :2], axis=1).max() == pytest.approx(0.02, rel=1e-6)
    assert faces.max() < len(verts)


def test_animation_from_qpos_and_from_body_frames():
    model = mujoco.MjModel.from_xml_string(ALL_SHAPES)
    scene = ms.MeshcatScene(model)
    qpos = np.linspace(0, np.pi, 30)[:, None]
    anim = scene.animate(qpos, fps=30)
    clips = anim.lower()
    assert len(clips) == 1  # one moving body (the world body is static)
    keys = clips[0]["clip"]["tracks"][0]["keys"]
    assert len(keys) == 30
    # The quaternion track holds the hinge rotation: half-way, a quarter turn about y.
    quat_track = [t for t in clips[0]["clip"]["tracks"] if t["name"] == ".quaternion"][0]
    x, y, z, w = quat_track["keys"][-1]["value"]
    assert abs(y) == pytest.approx(1.0, abs=1e-6)
    xpos, xquat = scene.body_frames(qpos)
    anim2 = scene.animate({"xpos": xpos, "xquat": xquat})
    assert anim2.lower()[0]["clip"]["tracks"][0]["keys"] == keys
    with pytest.raises(ValueError, match="shape"):
        scene.animate(np.zeros((5, 3)))
    with pytest.raises(ValueError, match="xpos"):
        scene.animate({"xpos": xpos[:, :1], "xquat": xquat})


def test_markers_and_bad_paths():
    model = mujoco.MjModel.from_xml_string(ALL_SHAPES)
    scene = ms.MeshcatScene(model)
    ring = np.c_[np.cos(np.linspace(0, 6.3, 50)), np.sin(np.linspace(0, 6.3, 50)), np.ones(50)]
    scene.add_path(ring, closed=True)
    scene.add_sphere((0, 0, 0.1), body="arm")
    objs = objects(scene)
    line = objs["/meshcat/markers/target"]
    assert line["object"]["type"] == "Line" and line["materials"][0]["color"] == ms.GOLD
    assert any(p.endswith("/dot") for p in objs)
    with pytest.raises(ValueError, match="points"):
        scene.add_path(np.zeros((1, 3)))
    with pytest.raises(ValueError, match="no body"):
        scene.add_sphere((0, 0, 0), body="nope")


def test_static_page_is_self_contained():
    model = mujoco.MjModel.from_xml_string(ALL_SHAPES)
    page = ms.MeshcatScene(model).html()
    assert "MeshCat.Viewer" in page and "handle_command_bytearray" in page
    assert "<script src=" not in page and 'src="http' not in page  # nothing to download
    commands = page.rsplit("<script>", 1)[1]
    assert "fetch(" not in commands  # decoded in order, not through asynchronous fetches
    assert len(page) > 500_000  # three.js and the viewer are inlined
    frame = ms.iframe(page, height=300)
    inner = frame.split('srcdoc="', 1)[1].split('" style=', 1)[0]
    assert '"' not in inner and "&quot;" in inner  # the page is escaped into the attribute


def test_static_window_quirks():
    vis = ms.static_visualizer()
    with pytest.raises(RuntimeError, match="render_rgb"):
        ms.get_image(vis)
    ms.close_visualizer(vis)  # nothing to stop, and no error


def test_live_server_close_and_get_image_do_not_hang():
    """meshcat 0.3.2: Visualizer.close() raises and get_image() waits for ever without a browser."""
    vis = ms.live_visualizer()
    try:
        vis["box"].set_object(ms.g.Box([0.1, 0.1, 0.1]))  # a live server takes commands
        with pytest.raises(AttributeError):
            vis.close()
        with pytest.raises(TimeoutError, match="browser"):
            ms.get_image(vis, timeout_s=1.0)
    finally:
        proc = vis.window.server_proc
        ms.close_visualizer(vis)
    assert proc.poll() is not None, "the meshcat server process must be stopped"


def test_any_model_the_gymnasium_humanoid():
    import gymnasium

    path = Path(gymnasium.__file__).parent / "envs" / "mujoco" / "assets" / "humanoid.xml"
    model = mujoco.MjModel.from_xml_path(str(path))
    scene = ms.MeshcatScene(model)
    assert len(objects(scene)) >= 15
    data = mujoco.MjData(model)
    frames = np.repeat(model.qpos0[None], 5, axis=0)
    frames[:, 2] += np.linspace(0, 0.2, 5)
    scene.animate(frames)
    scene.set_qpos(data.qpos)


def test_record_episode_and_stewart_scene():
    from course_lib.controllers.ik_pd import IKPDController
    from course_lib.envs.stewart import StewartEnv

    env = StewartEnv()
    rec = ms.record_episode(env, IKPDController(env), seed=0, max_steps=40, every=4)
    assert rec["qpos"].shape == (11, env.model.nq) and rec["steps"] == 40
    scene = ms.stewart_scene(env, rec["qpos"])
    assert "/meshcat/markers/target_ring" in objects(scene)


def test_offscreen_render_rgb():
    model = mujoco.MjModel.from_xml_string(ALL_SHAPES)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    try:
        img = ms.render_rgb(model, data, width=160, height=120)
    except Exception as exc:  # noqa: BLE001
        pytest.skip(f"no offscreen OpenGL here (MUJOCO_GL=egl needs libEGL): {exc}")
    assert img.shape == (120, 160, 3) and img.std() > 5
    frames = ms.render_frames(model, np.zeros((3, 1)), width=80, height=60)
    assert frames.shape == (3, 60, 80, 3)


# -- a real browser ----------------------------------------------------------------------------------
def screenshot(page: str, tmp_path: Path, name: str) -> np.ndarray:
    from PIL import Image

    html_file = tmp_path / f"{name}.html"
    html_file.write_text(page, encoding="utf-8")
    png = tmp_path / f"{name}.png"
    profile = tempfile.mkdtemp(prefix="chromium-profile-")
    try:
        subprocess.run(
            [
                CHROMIUM,
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--enable-unsafe-swiftshader",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--no-first-run",
                f"--user-data-dir={profile}",
                f"--screenshot={png}",
                "--window-size=640,480",
                "--virtual-time-budget=3000",
                html_file.as_uri(),
            ],
            check=True,
            timeout=90,
            capture_output=True,
        )
    finally:
        shutil.rmtree(profile, ignore_errors=True)
    return np.asarray(Image.open(png).convert("RGB")).astype(int)


def red_pixels(img: np.ndarray) -> int:
    """Pixels of the Stewart platform's red disc (rgba 0.85 0.20 0.15), lit or shaded."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return int(np.sum((r > 120) & (r > 2.2 * g) & (r > 2.2 * b)))


@pytest.mark.skipif(not os.path.exists(CHROMIUM), reason=f"headless chromium not installed at {CHROMIUM}")
def test_headless_chromium_shows_the_robot(tmp_path):
    from course_lib.controllers.ik_pd import IKPDController
    from course_lib.envs.stewart import StewartEnv

    env = StewartEnv()
    rec = ms.record_episode(env, IKPDController(env), seed=0, max_steps=100, every=10)
    robot = screenshot(ms.stewart_scene(env, rec["qpos"]).html(), tmp_path, "robot")
    # The same page without the robot: the background and the floor only.
    empty = ms.static_visualizer()
    blank = screenshot(empty.static_html(), tmp_path, "blank")
    assert robot.shape == (480, 640, 3)
    assert red_pixels(blank) < 50, "the empty scene should show (almost) no red: only its thin x-axis line"
    assert red_pixels(robot) > 2000, f"only {red_pixels(robot)} red pixels: the platform is not drawn"
    assert robot.std() > 20  # not a blank page


def test_the_course_humanoid_plays_in_meshcat():
    """The course's own humanoid (another module's model) builds and animates too."""
    try:
        import gymnasium as gym

        import course_lib  # noqa: F401

        env = gym.make("course_lib/HumanoidStand-v0")
    except Exception as exc:  # noqa: BLE001
        pytest.skip(f"course humanoid not available: {exc}")
    model = env.unwrapped.model
    rec = ms.record_episode(
        env, lambda obs: np.zeros(env.action_space.shape, dtype=np.float32), seed=0, max_steps=20, every=5
    )
    scene = ms.MeshcatScene(model)
    anim = scene.animate(rec["qpos"])
    assert len(objects(scene)) >= 10 and len(anim.lower()) >= 10  # many moving bodies
    env.close()


def vertices(obj) -> np.ndarray:
    """The vertex positions of a decoded mesh object (meshcat packs them as a float32 typed array)."""
    packed = obj["geometries"][0]["data"]["attributes"]["position"]["array"]
    return np.frombuffer(packed.data, dtype=np.float32).reshape(-1, 3)


def test_a_travelling_robot_stays_on_the_drawn_floor_and_in_view():
    """A walker covers metres: the floor is drawn past the end of its path (an infinite plane is
    otherwise DEFAULT_PLANE_SIZE m each way) and the camera aims at the middle of the path."""
    import gymnasium as gym

    import course_lib  # noqa: F401

    env = gym.make("course_lib/HumanoidWalk-v0")
    model = env.unwrapped.model
    frames = np.repeat(model.qpos0[None], 11, axis=0)
    frames[:, 0] = np.linspace(0.0, 7.0, 11)  # 7 m along x, as a 0.7 m/s walk does in 10 s
    scene = ms.travelling_scene(env, frames)
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    reach = np.abs(vertices(objects(scene)[f"/meshcat/robot/000_world/geom{floor:03d}"])).max()
    assert reach >= 7.0 + 1.0 > ms.DEFAULT_PLANE_SIZE
    camera = [c for c in decoded(scene) if c["path"] == "/Cameras/default" and c["type"] == "set_transform"][-1]
    assert np.asarray(camera["matrix"]).reshape(4, 4).T[0, 3] == pytest.approx(3.5)  # the path's middle
    standing = ms.MeshcatScene(model)  # a robot that stays put keeps the default floor
    assert np.abs(vertices(objects(standing)[f"/meshcat/robot/000_world/geom{floor:03d}"])).max() == pytest.approx(
        ms.DEFAULT_PLANE_SIZE
    )
    with pytest.raises(ValueError, match="qpos_frames"):
        ms.travelling_scene(env, np.zeros(5))
    env.close()
