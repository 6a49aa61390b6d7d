"""3-D views of any MuJoCo model in meshcat, as self-contained pages that work offline.

meshcat draws a scene in the browser with three.js. Its usual mode is a live server
(a separate process) that the notebook talks to over a socket; here the default is a
*static* page instead: every meshcat command is recorded in Python and written into
one HTML page together with meshcat's viewer bundle (three.js included). The page is
shown in the notebook in an ``<iframe srcdoc=...>``, so it needs no server, no
network, and still shows when the notebook is opened again later::

    scene = MeshcatScene(env.unwrapped.model)      # boxes, spheres, capsules, ... with colours
    scene.animate(qpos_frames, fps=25)               # a recorded trajectory, looped
    scene.add_path(ring_xyz, color=GOLD)             # e.g. the Stewart target ring
    scene.show(height=400)                           # IPython HTML with the iframe

How the model becomes a scene: each MuJoCo body is a meshcat node whose transform is
the body's world pose (``data.xpos``, ``data.xquat``); each visible geom is a child
node at its fixed offset in the body, drawn as the matching three.js shape. Playing a
trajectory therefore only moves bodies, whatever the robot.

meshcat 0.3.2 quirks, handled here: ``Visualizer.close()`` raises (the window has no
``close``), so ``close_visualizer`` stops the server process itself; ``get_image()``
waits forever for a browser that never connects, so ``get_image`` here times out with
an error, and ``render_rgb`` renders a picture through MuJoCo instead (offscreen,
EGL or OSMesa on a machine without a display, chosen by ``import course_lib``).
"""

from __future__ import annotations

import base64
import html as html_lib
import os
from typing import Any

import gymnasium as gym
import meshcat
import meshcat.geometry as g
import mujoco
import numpy as np
import umsgpack
from meshcat.animation import Animation
from meshcat.servers.tree import SceneTree, find_node, walk

GOLD = 0xFFC400  # the source's target ring (001, section 6: "the gold ring is the target trajectory")
RED = 0xE02020  # the source's platform-centre dot
VISIBLE_GROUPS = (0, 1, 2)  # MuJoCo's viewer shows geom groups 0-2 by default
DEFAULT_PLANE_SIZE = 2.0  # half-size (m) drawn for an infinite MuJoCo plane


# ---------------------------------------------------------------------------------------
# A meshcat "window" that records commands into a page instead of sending them to a server
# ---------------------------------------------------------------------------------------
class StaticWindow:
    """Stands in for meshcat's ``ViewerWindow``: keeps the scene tree that the server would.

    ``meshcat.Visualizer(window=StaticWindow())`` then works as usual (``vis["a/b"].
    set_object(...)``, ``set_transform``, ``set_animation``) and ``vis.static_html()``
    returns the page, without starting any process.
    """

    def __init__(self):
        self.tree = SceneTree()

    def send(self, command: Any) -> None:
        data = command.lower()
        path = [p for p in data["path"].split("/") if p]
        packed = umsgpack.packb(data)
        node = find_node(self.tree, path)
        kind = data["type"]
        if kind == "set_object":
            node.object, node.properties = packed, []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        elif kind == "delete":
            if path:
                find_node(self.tree, path[:-1]).pop(path[-1], None)
            else:
                self.tree = SceneTree()
        else:
            raise ValueError(f"StaticWindow cannot record a {kind!r} command")

    def commands(self) -> list[bytes]:
        """The recorded commands in the order the server would replay them."""
        out = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            for extra in (node.transform, node.animation):
                if extra is not None:
                    out.append(extra)
        return out

    def get_scene(self) -> str:
        return static_page(self.commands())

    def get_image(self) -> None:
        raise RuntimeError(
            "a static meshcat scene has no browser to take a picture; use render_rgb() "
            "(MuJoCo offscreen rendering) or screenshot the page with headless chromium"
        )

    def close(self) -> None:  # nothing to stop
        pass

    @property
    def web_url(self) -> str:
        return "(static page: no server)"


def _viewer_bundle() -> str:
    path = os.path.join(os.path.dirname(meshcat.__file__), "viewer", "dist", "main.min.js")
    with open(path, encoding="utf-8") as f:
        return f.read()


def static_page(commands: list[bytes]) -> str:
    """One HTML page: meshcat's viewer bundle (three.js inlined) and the scene's commands.

    Like meshcat's own ``static_html`` page, but the commands are decoded synchronously,
    in order, so that a transform never arrives before the object it moves.
    """
    encoded = ",\n".join(f'"{base64.b64encode(c).decode("ascii")}"' for c in commands)
    bundle = _viewer_bundle().replace("</script", "<\\/script")
    return f"""<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>MeshCat</title>
<style>body {{margin: 0;}} #meshcat-pane {{width: 100vw; height: 100vh; overflow: hidden;}}</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>{bundle}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var commands = [{encoded}];
for (var i = 0; i < commands.length; i++) {{
  var bytes = Uint8Array.from(atob(commands[i]), function (c) {{ return c.charCodeAt(0); }});
  viewer.handle_command_bytearray(bytes);
}}
</script>
</body>
</html>
"""


def static_visualizer() -> meshcat.Visualizer:
    """A meshcat ``Visualizer`` that builds a static page (no server process)."""
    return meshcat.Visualizer(window=StaticWindow())


def live_visualizer() -> meshcat.Visualizer:
    """A live meshcat server (a subprocess; open ``vis.url()`` in a browser). Stop it with
    ``close_visualizer``."""
    return meshcat.Visualizer()


def close_visualizer(vis: meshcat.Visualizer) -> None:
    """Stop a live visualizer's server process (meshcat 0.3.2's ``Visualizer.close()`` raises)."""
    proc = getattr(vis.window, "server_proc", None)
    if proc is not None and proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except Exception:  # noqa: BLE001  (a stuck server is killed)
            proc.kill()
            proc.wait(timeout=5)
    socket = getattr(vis.window, "zmq_socket", None)
    if socket is not None:
        socket.close(linger=0)


def get_image(vis: meshcat.Visualizer, timeout_s: float = 5.0) -> Any:
    """``vis.get_image()`` with a timeout: meshcat's own call blocks forever when no browser
    shows the scene. Raises ``TimeoutError`` instead.

    After a timeout the server still waits for a browser before it answers anything
    else: open ``vis.url()`` to let it finish, or stop it with ``close_visualizer(vis)``.
    """
    window = vis.window
    if isinstance(window, StaticWindow):
        return window.get_image()
    import io

    import zmq
    from meshcat.commands import CaptureImage
    from PIL import Image

    data = CaptureImage().lower()
    window.zmq_socket.send_multipart([data["type"].encode(), b"", umsgpack.packb(data)])
    if not window.zmq_socket.poll(int(timeout_s * 1000), zmq.POLLIN):
        window.zmq_socket.close(linger=0)
        window.connect_zmq()  # a REQ socket that missed its reply is unusable: open a fresh one
        raise TimeoutError(
            f"meshcat get_image got no picture in {timeout_s} s: no browser is showing "
            f"{window.web_url} (the server now waits for one; close_visualizer(vis) stops it). "
            "Use render_rgb() for a picture without a browser."
        )
    return Image.open(io.BytesIO(window.zmq_socket.recv()))


def iframe(page: str, height: int = 400) -> str:
    """HTML for an iframe that holds ``page`` inline (``srcdoc``): no server, works offline."""
    return (
        f'<div style="height: {int(height)}px; width: 100%; resize: both; overflow: hidden">'
        f'<iframe srcdoc="{html_lib.escape(page, quote=True)}" '
        f'style="width: 100%; height: 100%; border: none"></iframe></div>'
    )


# ---------------------------------------------------------------------------------------
# MuJoCo geoms -> meshcat shapes
# ---------------------------------------------------------------------------------------
def _hex(rgba) -> int:
    r, gr, b = (int(round(255 * float(np.clip(c, 0, 1)))) for c in rgba[:3])
    return (r << 16) | (gr << 8) | b


def _rounded_mesh(radii, half_length: float = 0.0, n_lon: int = 20, n_lat: int = 8):
    """Vertices and faces of a capsule along z (two half-spheres joined by a cylinder);
    ``half_length=0`` gives a sphere, and unequal ``radii`` an ellipsoid."""
    upper = np.linspace(0.0, np.pi / 2, n_lat + 1)
    lower = np.linspace(np.pi / 2, np.pi, n_lat + 1)
    thetas = np.concatenate([upper, lower])
    shift = np.concatenate([np.full(n_lat + 1, half_length), np.full(n_lat + 1, -half_length)])
    phis = np.linspace(0.0, 2 * np.pi, n_lon, endpoint=False)
    st, ct = np.sin(thetas)[:, None], np.cos(thetas)[:, None]
    verts = np.stack([st * np.cos(phis), st * np.sin(phis), np.broadcast_to(ct, (len(thetas), n_lon))], axis=-1)
    verts = verts * np.asarray(radii, dtype=float)
    verts[..., 2] += shift[:, None]
    faces = []
    for i in range(len(thetas) - 1):
        for j in range(n_lon):
            a, b = i * n_lon + j, i * n_lon + (j + 1) % n_lon
            c, d = a + n_lon, b + n_lon
            faces += [(a, c, b), (b, c, d)]
    return verts.reshape(-1, 3), np.array(faces)


def _cylinder_mesh(radius: float, half_length: float, n: int = 32):
    """A closed cylinder along z (three.js cylinders run along y, MuJoCo's along z)."""
    phis = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    ring = np.stack([radius * np.cos(phis), radius * np.sin(phis)], axis=1)
    verts = np.vstack(
        [
            np.c_[ring, np.full(n, half_length)],
            np.c_[ring, np.full(n, -half_length)],
            [[0, 0, half_length], [0, 0, -half_length]],
        ]
    )
    top, bottom = 2 * n, 2 * n + 1
    faces = []
    for j in range(n):
        k = (j + 1) % n
        faces += [(j, j + n, k), (k, j + n, k + n), (top, j, k), (bottom, k + n, j + n)]
    return verts, np.array(faces)


def geom_shape(model: mujoco.MjModel, geom_id: int, plane_size: float = DEFAULT_PLANE_SIZE) -> Any:
    """The meshcat geometry of one MuJoCo geom (in the geom's own frame), or None. An infinite
    plane (size 0) is drawn ``plane_size`` metres each way from its centre."""
    kind, size = model.geom_type[geom_id], model.geom_size[geom_id]
    T = mujoco.mjtGeom
    if kind == T.mjGEOM_SPHERE:
        return g.Sphere(float(size[0]))
    if kind == T.mjGEOM_BOX:
        return g.Box((2 * size).tolist())
    if kind == T.mjGEOM_PLANE:
        sx = size[0] if size[0] > 0 else plane_size
        sy = size[1] if size[1] > 0 else plane_size
        verts = np.array([[-sx, -sy, 0], [sx, -sy, 0], [sx, sy, 0], [-sx, sy, 0]])
        return g.TriangularMeshGeometry(verts, np.array([[0, 1, 2], [0, 2, 3]]))
    if kind == T.mjGEOM_CAPSULE:
        return g.TriangularMeshGeometry(*_rounded_mesh([size[0]] * 3, float(size[1])))
    if kind == T.mjGEOM_ELLIPSOID:
        return g.TriangularMeshGeometry(*_rounded_mesh(size[:3]))
    if kind == T.mjGEOM_CYLINDER:
        return g.TriangularMeshGeometry(*_cylinder_mesh(float(size[0]), float(size[1])))
    if kind == T.mjGEOM_MESH:
        mesh = model.geom_dataid[geom_id]
        v0, nv = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        f0, nf = model.mesh_faceadr[mesh], model.mesh_facenum[mesh]
        return g.TriangularMeshGeometry(model.mesh_vert[v0 : v0 + nv], model.mesh_face[f0 : f0 + nf])
    return None  # height fields and SDFs are not drawn


def geom_rgba(model: mujoco.MjModel, geom_id: int) -> np.ndarray:
    """The colour MuJoCo draws a geom with: its material's when it has one, else its own."""
    mat = model.geom_matid[geom_id]
    return model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[geom_id]


def pose_matrix(pos: np.ndarray | tuple, quat: np.ndarray | tuple) -> np.ndarray:
    """4x4 homogeneous transform from a position and a (w, x, y, z) quaternion."""
    T = meshcat.transformations.quaternion_matrix(np.asarray(quat, dtype=float))
    T[:3, 3] = pos
    return T


def _body_name(model, b: int) -> str:
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b)
    return f"{b:03d}_{name}" if name else f"{b:03d}"


# ---------------------------------------------------------------------------------------
# The scene
# ---------------------------------------------------------------------------------------
class MeshcatScene:
    """A MuJoCo model drawn in meshcat: pose it, animate a recording, add markers, show it."""

    def __init__(
        self,
        model: mujoco.MjModel,
        vis: meshcat.Visualizer | None = None,
        prefix: str = "robot",
        groups=VISIBLE_GROUPS,
        data: mujoco.MjData | None = None,
        plane_size: float = DEFAULT_PLANE_SIZE,
    ):
        self.model = model
        self.vis = vis if vis is not None else static_visualizer()
        self.root = self.vis[prefix]
        self.data = mujoco.MjData(model) if data is None else data
        self.bodies: dict[int, str] = {}  # body id -> meshcat path of its node
        for geom in range(model.ngeom):
            if model.geom_group[geom] not in groups:
                continue
            rgba = geom_rgba(model, geom)
            shape = geom_shape(model, geom, plane_size)
            if shape is None or rgba[3] <= 0:
                continue
            body = int(model.geom_bodyid[geom])
            self.bodies.setdefault(body, _body_name(model, body))
            node = self.root[self.bodies[body]][f"geom{geom:03d}"]
            node.set_object(shape, g.MeshLambertMaterial(color=_hex(rgba), opacity=float(rgba[3])))
            node.set_transform(pose_matrix(model.geom_pos[geom], model.geom_quat[geom]))
        mujoco.mj_kinematics(model, self.data)
        self.set_state(self.data)
        self.look_at()

    def look_at(
        self,
        target: np.ndarray | tuple | None = None,
        distance: float | None = None,
        azimuth: float = -45.0,
        elevation: float = 25.0,
        hide_grid: bool = True,
    ) -> None:
        """Aim meshcat's camera at ``target`` (default: the model's centre) from ``distance``
        (default: twice the model's extent), ``azimuth`` and ``elevation`` in degrees."""
        target = np.asarray(self.model.stat.center if target is None else target, dtype=float)
        distance = float(2.0 * self.model.stat.extent if distance is None else distance)
        az, el = np.radians(azimuth), np.radians(elevation)
        offset = distance * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        # The camera orbits the origin of /Cameras/default; its child "rotated" is y-up (three.js),
        # so a world offset (x, y, z) reads (x, z, -y) there.
        self.vis["/Cameras/default"].set_transform(pose_matrix(target, (1, 0, 0, 0)))
        self.vis["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
        )
        if hide_grid:  # MuJoCo models bring their own floor
            self.vis["/Grid"].set_property("visible", False)
            self.vis["/Axes"].set_property("visible", False)

    # -- posing ----------------------------------------------------------------------------
    def set_state(self, data: mujoco.MjData) -> None:
        """Move every body to its pose in ``data`` (after ``mj_forward`` or ``mj_kinematics``)."""
        for b, name in self.bodies.items():
            self.root[name].set_transform(pose_matrix(data.xpos[b], data.xquat[b]))

    def set_qpos(self, qpos: np.ndarray) -> None:
        self.data.qpos[:] = self._check_qpos(qpos)
        mujoco.mj_kinematics(self.model, self.data)
        self.set_state(self.data)

    def _check_qpos(self, qpos) -> np.ndarray:
        q = np.asarray(qpos, dtype=float)
        if q.shape != (self.model.nq,):
            raise ValueError(f"qpos must have shape ({self.model.nq},) for this model, got {q.shape}")
        if not np.all(np.isfinite(q)):
            raise ValueError("qpos contains NaN or infinity")
        return q

    def body_frames(self, frames: np.ndarray | dict) -> tuple[np.ndarray, np.ndarray]:
        """Body positions (T, nbody, 3) and quaternions (T, nbody, 4) of a recording.

        ``frames`` is either a sequence of qpos vectors (T, nq), or a dict with
        ``xpos`` and ``xquat`` arrays already in that body-frame form.
        """
        if isinstance(frames, dict):
            xpos, xquat = np.asarray(frames["xpos"], float), np.asarray(frames["xquat"], float)
            nb = self.model.nbody
            if xpos.ndim != 3 or xpos.shape[1:] != (nb, 3) or xquat.shape != xpos.shape[:2] + (4,):
                raise ValueError(
                    f"xpos/xquat frames must have shapes (T, {nb}, 3) and (T, {nb}, 4), "
                    f"got {xpos.shape} and {xquat.shape}"
                )
            return xpos, xquat
        qs = np.asarray(frames, dtype=float)
        if qs.ndim != 2 or qs.shape[1] != self.model.nq or len(qs) == 0:
            raise ValueError(f"qpos frames must have shape (T, {self.model.nq}) with T >= 1, got {qs.shape}")
        xpos = np.empty((len(qs), self.model.nbody, 3))
        xquat = np.empty((len(qs), self.model.nbody, 4))
        for k, q in enumerate(qs):
            self.data.qpos[:] = self._check_qpos(q)
            mujoco.mj_kinematics(self.model, self.data)
            xpos[k], xquat[k] = self.data.xpos, self.data.xquat
        return xpos, xquat

    def animate(
        self, frames: np.ndarray | dict, fps: float = 25.0, repetitions: int = 0, play: bool = True
    ) -> Animation:
        """Play a recording (qpos frames, or xpos/xquat frames) as a meshcat animation.

        ``repetitions=0`` loops for ever. The first frame also becomes the still pose.
        """
        xpos, xquat = self.body_frames(frames)
        anim = Animation(default_framerate=fps)
        for k in range(len(xpos)):
            with anim.at_frame(self.root, k) as frame:
                for b, name in self.bodies.items():
                    if b == 0:
                        continue  # the world body never moves
                    w, x, y, z = xquat[k, b]
                    frame[name].set_property("position", "vector3", xpos[k, b].tolist())
                    frame[name].set_property("quaternion", "quaternion", [x, y, z, w])  # three.js order
        for b, name in self.bodies.items():
            self.root[name].set_transform(pose_matrix(xpos[0, b], xquat[0, b]))
        self.vis.set_animation(anim, play=play, repetitions=repetitions)
        return anim

    # -- extra objects ----------------------------------------------------------------------------
    def add_path(
        self, points: np.ndarray, name: str = "target", color: int = GOLD, closed: bool = False, linewidth: float = 3.0
    ) -> None:
        """Draw a polyline through ``points`` (N, 3), e.g. the Stewart target ring in gold."""
        pts = np.asarray(points, dtype=np.float32)
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 2:
            raise ValueError(f"a path needs points of shape (N, 3) with N >= 2, got {pts.shape}")
        if closed:
            pts = np.vstack([pts, pts[:1]])
        line = g.Line(g.PointsGeometry(pts.T), g.LineBasicMaterial(color=color, linewidth=linewidth))
        self.vis["markers"][name].set_object(line)

    def add_tube(self, points: np.ndarray, name: str = "target_tube", color: int = GOLD, radius: float = 0.003) -> None:
        """Draw a path as a row of small spheres: visible at any zoom (WebGL lines are 1 px wide)."""
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 1:
            raise ValueError(f"a tube needs points of shape (N, 3), got {pts.shape}")
        verts, faces = [], []
        ball_v, ball_f = _rounded_mesh([radius] * 3, n_lon=8, n_lat=3)
        for k, p in enumerate(pts):
            verts.append(ball_v + p)
            faces.append(ball_f + k * len(ball_v))
        mesh = g.TriangularMeshGeometry(np.vstack(verts), np.vstack(faces))
        self.vis["markers"][name].set_object(mesh, g.MeshLambertMaterial(color=color))

    def add_sphere(
        self,
        position: np.ndarray | tuple,
        name: str = "dot",
        color: int = RED,
        radius: float = 0.01,
        body: str | None = None,
    ) -> None:
        """A sphere at ``position``: in the world, or fixed to the named body (moves with it)."""
        if body is None:
            node = self.vis["markers"][name]
        else:
            b = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, body)
            if b < 0:
                raise ValueError(f"the model has no body named {body!r}")
            node = self.root[self.bodies.setdefault(b, _body_name(self.model, b))][name]
        node.set_object(g.Sphere(radius), g.MeshLambertMaterial(color=color))
        node.set_transform(pose_matrix(position, (1, 0, 0, 0)))

    # -- output ---------------------------------------------------------------------------------------
    def html(self) -> str:
        """The whole scene as one self-contained HTML page."""
        return self.vis.static_html()

    def save(self, path: str) -> str:
        with open(path, "w", encoding="utf-8") as f:
            f.write(self.html())
        return path

    def show(self, height: int = 400) -> Any:
        """Display in a notebook: an iframe holding the page inline (no server needed)."""
        from IPython.display import HTML

        return HTML(iframe(self.html(), height=height))


def stewart_scene(env: gym.Env, qpos_frames: np.ndarray, fps: float = 25.0, lift: float = 0.1) -> MeshcatScene:
    """The source's live panel as a page: the platform replaying ``qpos_frames``, the
    target trajectory as a gold ring and the platform centre as a red dot.

    Ring and dot are drawn ``lift`` metres above the platform centre, so that the
    platform and its payload do not hide them; the dot rides on the platform.
    """
    base = env.unwrapped
    scene = MeshcatScene(base.model)
    scene.look_at(target=base.home, distance=0.9, elevation=35.0)
    path = base.target_path() + np.array([0.0, 0.0, lift])
    scene.add_path(path, name="target")
    scene.add_tube(path[::5], name="target_ring", radius=0.002)
    scene.add_sphere((0.0, 0.0, lift), name="centre", body="platform", radius=0.006)
    scene.animate(qpos_frames, fps=fps)
    return scene


def travelling_scene(
    env: gym.Env, qpos_frames: np.ndarray, fps: float = 25.0, height: float = 0.8, margin: float = 2.0
) -> MeshcatScene:
    """An episode of a free-floating robot (the humanoid) as a page: the floor drawn far enough to
    hold the whole path (an infinite plane is otherwise drawn DEFAULT_PLANE_SIZE m each way, and a
    walker leaves it within seconds), the camera framing the path from start to end. A robot that
    stays put (standing) gets about the default floor, the camera on it.

    ``qpos_frames`` start with a free joint: columns 0 and 1 are the root's x and y.
    """
    q = np.asarray(qpos_frames, dtype=float)
    if q.ndim != 2 or len(q) < 1 or q.shape[1] < 2:
        raise ValueError(f"qpos_frames must be (frames, nq) with nq >= 2, got shape {q.shape}")
    xy = q[:, :2]
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    reach = float(np.abs(np.concatenate([lo, hi])).max())
    scene = MeshcatScene(env.unwrapped.model, plane_size=max(DEFAULT_PLANE_SIZE, reach + margin))
    centre = (lo + hi) / 2
    scene.look_at(target=(centre[0], centre[1], height), distance=3.0 + float(np.linalg.norm(hi - lo)))
    scene.animate(q, fps=fps)
    return scene


# ---------------------------------------------------------------------------------------
# Recording an episode, and MuJoCo's own offscreen pictures
def record_episode(
    env: gym.Env,
    policy: Any,
    seed: int | None = None,
    options: dict | None = None,
    max_steps: int | None = None,
    every: int = 1,
) -> dict:
    """Run one episode of a MuJoCo env and keep every ``every``-th ``qpos``.

    ``policy`` is a callable ``obs -> action`` or an object with ``act(obs)``. Returns
    ``qpos`` (T, nq), ``rewards``, the final ``info`` and the number of ``steps``.
    """
    act = policy.act if hasattr(policy, "act") else policy
    if hasattr(policy, "reset"):
        policy.reset()
    base = env.unwrapped
    obs, info = env.reset(seed=seed, options=options)
    frames, rewards, steps = [base.data.qpos.copy()], [], 0
    while max_steps is None or steps < max_steps:
        obs, reward, terminated, truncated, info = env.step(act(obs))
        rewards.append(float(reward))
        steps += 1
        if steps % every == 0:
            frames.append(base.data.qpos.copy())
        if terminated or truncated:
            break
    return {"qpos": np.array(frames), "rewards": np.array(rewards), "info": info, "steps": steps}


def render_rgb(
    model: mujoco.MjModel, data: mujoco.MjData, width: int = 480, height: int = 360, camera: str | int | None = None
) -> np.ndarray:
    """An RGB picture of ``data`` through MuJoCo's offscreen renderer.

    Needs an OpenGL context: on a machine without a display ``import course_lib`` sets
    ``MUJOCO_GL`` to EGL or OSMesa before MuJoCo is imported (``course_lib.rendering_backend``).
    """
    renderer = mujoco.Renderer(model, height, width)
    try:
        renderer.update_scene(data, camera=camera if camera is not None else -1)
        return renderer.render().copy()
    finally:
        renderer.close()


def render_frames(
    model: mujoco.MjModel, qpos_frames: np.ndarray, width: int = 320, height: int = 240, camera: str | int | None = None
) -> np.ndarray:
    """Offscreen pictures of a qpos recording, shape (T, height, width, 3), for a video or plot."""
    data = mujoco.MjData(model)
    renderer = mujoco.Renderer(model, height, width)
    out = []
    try:
        for q in np.asarray(qpos_frames, dtype=float):
            data.qpos[:] = q
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=camera if camera is not None else -1)
            out.append(renderer.render().copy())
    finally:
        renderer.close()
    return np.array(out)
