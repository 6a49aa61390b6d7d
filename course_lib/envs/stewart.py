"""Stewart platform: a 6-DOF parallel robot that tracks a moving target pose.

Source: [sources: parallel robots] ("RL for parallel robots"),
sections 3 (the MDP) and 5 (the worked example). The robot is generated from a few
geometry numbers (``StewartConfig``) as a MuJoCo model:

- a fixed base and a moving platform (a free body with a payload on top);
- six legs, each a ball joint at the base and an actuated prismatic (slide) joint;
- the chain is closed at the platform by six MuJoCo ``connect`` equality constraints
  (a ball joint at each top attachment point), the "closed-loop kinematics" that make
  parallel robots hard for classical control;
- geared actuators with strong viscous friction (a leg's speed follows its force), and
  optionally (``counterbalance=True``) preloaded leg springs that carry the payload.

Physics at 500 Hz, control at 100 Hz. Usage::

    env = gym.make("course_lib/Stewart-v0")                      # the circle (source, section 5)
    env = gym.make("course_lib/Stewart-v0", trajectory="figure_eight", counterbalance=True)
    obs, info = env.reset(seed=0, options={"trajectory": "sinusoid"})

MDP (section 3):

- **action** ``a`` in ``[-1, 1]^6``: leg force commands. Leg ``i`` pushes with
  ``a_i * F_max`` newtons (the figure's ``Δρ × F_max``); a positive command extends it.
- **observation**, 24 numbers (section 3.1): platform position, linear velocity,
  roll-pitch-yaw, angular velocity (world frame), tracking error (target minus
  current: 3 position + 3 orientation), target pose (3 position + 3 roll-pitch-yaw).
  Positions are measured from the home pose. With ``normalize_obs=True`` (the
  default) each group is divided by a typical size (``obs_*_scale``), so every entry
  is of order one (section 7.2); ``env.unscale_obs(obs)`` gives back SI units.
- **reward** (section 3.3): ``-alpha |e_pos|^2 - beta |e_ori|^2 - lam |a|^2``, plus
  ``bonus`` when the 6-D error norm is below ``bonus_tol``; errors in m and rad.
- **episode** (section 3.4): starts at a random pose near home, with a random target
  trajectory (``trajectories.py``); 1000 steps at 100 Hz (10 s); ends early, with
  ``termination_reward``, when the platform leaves the workspace or a leg reaches
  its stroke limit.

``info`` holds ``position_error`` (m) and ``orientation_error`` (rad) at every step,
and at the episode's end ``rms_position_error`` (m) and ``rms_orientation_error`` (rad)
over the steps played, ``episode_steps``, and ``success``: the episode ran its full
length and the RMS 6-D error stayed below ``bonus_tol``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces

from course_lib.envs.base import CourseEnv, make_config, wrap_angle
from course_lib.envs.trajectories import TRAJECTORIES, TrajectoryConfig, make_trajectory

SOURCE = "[sources: parallel robots]"


@dataclass
class StewartConfig:
    """Geometry, physics and MDP of the Stewart platform. Lengths in m, masses in kg."""

    # --- geometry (not given by the source: a desk-sized platform) ---------------------
    base_radius: float = 0.20  # circle of the six base attachment points
    platform_radius: float = 0.12  # circle of the six platform attachment points
    base_pair_angle: float = 20.0  # deg between the two legs of a base pair (pairs at 0, 120, 240 deg)
    platform_pair_angle: float = 20.0  # deg between the two legs of a platform pair (pairs at 60, 180, 300 deg)
    base_height: float = 0.05  # height of the base attachment plane above the floor
    home_height: float = 0.30  # platform centre above the base attachment plane at home
    leg_stroke: float = 0.16  # total travel of each prismatic joint, centred on the home length
    stroke_margin: float = 0.002  # a leg this close to either end of its stroke ends the episode
    # --- masses and actuators -------------------------------------------------------------
    platform_mass: float = 3.0
    payload_mass: float = 2.0  # a box on top of the platform
    rod_mass: float = 0.2  # moving part of each leg
    housing_mass: float = 0.5  # fixed-length part of each leg
    # F_max is named by the source (Fig. 2: "Δρ × Fmax") but not valued. 60 N is about six times
    # each leg's share of the weight: holding the payload takes |a| ~ 0.2, and a random action
    # does not slam a leg into its stroke end at once (exploration survives ~80 steps).
    f_max: float = 60.0  # N, leg force at |a| = 1
    leg_damping: float = 200.0  # N s/m, viscous friction of each (geared) prismatic actuator
    ball_damping: float = 0.02  # N m s/rad, friction in the ball joints
    gravity: float = 9.81
    # Counterbalance: a soft preloaded spring in each leg that carries the nominal payload at
    # home, as many real hexapods have (gas springs). Off by default: the source's MDP has the
    # agent hold the weight itself. On, a zero action hovers near home.
    counterbalance: bool = False
    counterbalance_stiffness: float = (
        500.0  # N/m per leg: stiff enough to centre the platform (100 N/m lets it drift off)
    )
    closure_timeconst: float = 0.004  # s, stiffness of the loop-closure constraints (MuJoCo solref; >= 2 timesteps)
    # --- simulation -------------------------------------------------------------------------
    timestep: float = 0.002  # s, physics step
    frame_skip: int = 5  # physics steps per control step: dt = 0.01 s, 100 Hz (source, section 5.1)
    max_episode_steps: int = 1000  # 10 s, one full circle (source, section 5.2)
    # --- reward (source, section 3.3 and table 5.2) ------------------------------------------
    alpha: float = 10.0  # position error weight, per m^2 (source, table 5.2)
    beta: float = 1.0  # orientation error weight, per rad^2 (named but not valued by the source)
    lam: float = 0.1  # action penalty weight (source, table 5.2)
    bonus: float = 5.0  # reward bonus inside the tolerance (source, Fig. 2: "+5 if ||e|| < 0.01")
    bonus_tol: float = 0.01  # tolerance on the 6-D error norm (source, Fig. 2)
    termination_reward: float = -100.0  # "early termination with a large negative reward" (section 3.4)
    # --- episode ----------------------------------------------------------------------------------
    trajectory: str = "circle"  # default target (source, section 5): circle, sinusoid, point_to_point, figure_eight
    trajectories: TrajectoryConfig = field(default_factory=TrajectoryConfig)
    init_pos_noise: float = 0.005  # m, start uniformly within +-this of home on each axis
    init_angle_noise: float = 0.01  # rad, same for roll, pitch, yaw
    workspace_radius: float = 0.10  # m, leaving this ball around home ends the episode
    max_angle: float = 0.35  # rad, |roll|, |pitch| or |yaw| beyond this ends the episode
    # --- observation scaling (section 7.2: "normalize observations to roughly [-1, 1]") -----------
    normalize_obs: bool = True
    obs_pos_scale: float = 0.05  # m
    obs_vel_scale: float = 0.1  # m/s
    obs_angle_scale: float = 0.1  # rad
    obs_angvel_scale: float = 1.0  # rad/s
    obs_err_pos_scale: float = 0.01  # m: 1 cm of error reads as 1.0
    obs_err_angle_scale: float = 0.02  # rad

    def validate(self) -> None:
        positive = (
            "base_radius",
            "platform_radius",
            "home_height",
            "leg_stroke",
            "platform_mass",
            "rod_mass",
            "housing_mass",
            "f_max",
            "timestep",
            "closure_timeconst",
            "workspace_radius",
            "max_angle",
            "obs_pos_scale",
            "obs_vel_scale",
            "obs_angle_scale",
            "obs_angvel_scale",
            "obs_err_pos_scale",
            "obs_err_angle_scale",
            "bonus_tol",
        )
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"StewartConfig.{name} must be a positive number, got {value!r}")
        for name in (
            "payload_mass",
            "leg_damping",
            "counterbalance_stiffness",
            "ball_damping",
            "gravity",
            "stroke_margin",
            "init_pos_noise",
            "init_angle_noise",
            "alpha",
            "beta",
            "lam",
        ):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"StewartConfig.{name} must be a non-negative number, got {value!r}")
        if not 0 < self.base_pair_angle < 120 or not 0 < self.platform_pair_angle < 120:
            raise ValueError(
                "pair angles must lie strictly between 0 and 120 degrees, got "
                f"{self.base_pair_angle} and {self.platform_pair_angle}"
            )
        if int(self.frame_skip) != self.frame_skip or self.frame_skip < 1:
            raise ValueError(f"frame_skip must be a positive integer, got {self.frame_skip!r}")
        if int(self.max_episode_steps) != self.max_episode_steps or self.max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be a positive integer, got {self.max_episode_steps!r}")
        if self.trajectory not in TRAJECTORIES:
            raise ValueError(f"unknown trajectory {self.trajectory!r}; choose one of {TRAJECTORIES}")
        if self.stroke_margin >= self.leg_stroke / 2:
            raise ValueError(f"stroke_margin {self.stroke_margin} must be below half the stroke {self.leg_stroke / 2}")
        self.trajectories.validate()

    @property
    def dt(self) -> float:
        """Control period in seconds (0.01 s by default)."""
        return self.timestep * self.frame_skip


# ---------------------------------------------------------------------------------------
# Geometry: attachment points and the closed-form inverse kinematics
# ---------------------------------------------------------------------------------------
def attachment_points(cfg: StewartConfig) -> tuple[np.ndarray, np.ndarray]:
    """Base points (world frame) and platform points (platform frame), one row per leg.

    Base legs come in pairs around 0, 120 and 240 degrees; platform pairs sit halfway
    between, at 60, 180 and 300 degrees. Leg ``i`` joins neighbouring points of the two
    circles, which gives the familiar criss-cross of a Stewart platform.
    """
    hb, hp = np.radians(cfg.base_pair_angle) / 2, np.radians(cfg.platform_pair_angle) / 2
    base, top = np.zeros((6, 3)), np.zeros((6, 3))
    for k in range(3):
        centre = np.radians(120.0 * k)
        for j, sign in enumerate((-1.0, 1.0)):
            i = 2 * k + j
            a_base = centre + sign * hb
            a_top = centre + sign * (np.radians(60.0) - hp)  # the neighbouring platform point
            base[i] = (cfg.base_radius * np.cos(a_base), cfg.base_radius * np.sin(a_base), cfg.base_height)
            top[i] = (cfg.platform_radius * np.cos(a_top), cfg.platform_radius * np.sin(a_top), 0.0)
    return base, top


def rotation_matrix(rpy: np.ndarray) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll): roll, pitch, yaw about the fixed x, y, z axes."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def quat_to_rpy(q: np.ndarray) -> tuple[float, float, float]:
    """Roll, pitch, yaw of a unit quaternion (w, x, y, z), the inverse of ``rotation_matrix``."""
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def rpy_to_quat(rpy: np.ndarray) -> np.ndarray:
    r, p, y = (0.5 * v for v in rpy)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def _quat_z_to(u: np.ndarray) -> np.ndarray:
    """Shortest rotation (w, x, y, z) taking the z-axis onto the unit vector ``u``."""
    q = np.array([1.0 + u[2], -u[1], u[0], 0.0])
    return q / np.linalg.norm(q)


def leg_vectors(position: np.ndarray, rpy: np.ndarray, base: np.ndarray, top: np.ndarray) -> tuple:
    """Closed-form inverse kinematics: leg vectors, lengths and unit directions.

    For a platform at ``position`` with orientation ``rpy``, leg ``i`` runs from its
    base point ``b_i`` to ``position + R p_i``. This is the one easy direction of a
    parallel robot: pose -> leg lengths is explicit, leg lengths -> pose is not.
    """
    R = rotation_matrix(rpy)
    arms = top @ R.T  # platform attachment points relative to the centre, world frame
    legs = np.asarray(position) + arms - base
    lengths = np.linalg.norm(legs, axis=1)
    return legs, lengths, legs / lengths[:, None], arms


class LegStatics:
    """Statics of the closed chain: the leg forces that hold the robot still against gravity.

    Built from a compiled model (its masses and centres of mass), as a designer builds it
    from the drawings. ``mass`` (platform + payload) is a plain attribute, so an
    experiment can give a controller a wrong belief about the payload.
    """

    def __init__(self, model: mujoco.MjModel, home_lengths: np.ndarray):
        platform = model.body("platform").id
        self.mass = float(model.body_subtreemass[platform])  # platform + payload
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        R = data.xmat[platform].reshape(3, 3)
        self.com = R.T @ (data.subtree_com[platform] - data.xpos[platform])  # platform frame
        # Each leg: housing (fixed length) and rod (slides), masses and centres along the leg axis.
        housing = [model.body(f"leg{i}").id for i in range(6)]
        rods = [model.body(f"rod{i}").id for i in range(6)]
        self.housing_mass, self.rod_mass = model.body_mass[housing].copy(), model.body_mass[rods].copy()
        self.housing_com, self.rod_com0 = model.body_ipos[housing, 2].copy(), model.body_ipos[rods, 2].copy()
        self.home_lengths = np.asarray(home_lengths, dtype=float)
        self.g = -float(model.opt.gravity[2])

    def forces(self, rpy: np.ndarray, lengths: np.ndarray, dirs: np.ndarray, arms: np.ndarray) -> np.ndarray:
        """Axial leg forces (N, positive = push) that hold the robot still at this pose.

        Each leg hangs from its base ball joint, so the platform must hold the leg's top end
        up with a push across the leg; the six axial forces ``s`` then balance the weight of
        the platform and these pushes (``A s = -load``, column ``i`` of ``A`` the wrench of
        a unit push along leg ``i``); each rod's own weight along its axis adds to its
        actuator's force. ``lengths, dirs, arms`` come from :func:`leg_vectors`.
        """
        g_vec = np.array([0.0, 0.0, -self.g])
        rod_com = self.rod_com0 + (lengths - self.home_lengths)
        lever = self.housing_mass * self.housing_com + self.rod_mass * rod_com  # sum of m d along the axis
        torque = np.cross(lever[:, None] * dirs, g_vec)  # each leg's weight about its base pivot
        on_platform = -np.cross(dirs, torque) / lengths[:, None]  # reaction of the push holding it
        r_com = rotation_matrix(rpy) @ self.com
        weight = self.mass * g_vec
        load = np.concatenate(
            [weight + on_platform.sum(axis=0), np.cross(r_com, weight) + np.cross(arms, on_platform).sum(axis=0)]
        )
        A = np.vstack([dirs.T, np.cross(arms, dirs).T])
        return np.linalg.solve(A, -load) - self.rod_mass * (dirs @ g_vec)


# ---------------------------------------------------------------------------------------
# The MuJoCo model, generated from the geometry
# ---------------------------------------------------------------------------------------
def _f(v) -> str:
    return " ".join(f"{x:.6g}" for x in np.atleast_1d(v))


def build_mjcf(cfg: StewartConfig, spring_forces: np.ndarray | None = None) -> str:
    """The MJCF text of the platform at its home pose (where every constraint holds).

    ``spring_forces``: with a counterbalance, each leg's spring force at home (N); the
    slide joint then gets ``stiffness`` and a ``springref`` that gives that force there.
    """
    base, top = attachment_points(cfg)
    home = np.array([0.0, 0.0, cfg.base_height + cfg.home_height])
    _, lengths, dirs, _ = leg_vectors(home, np.zeros(3), base, top)
    half = cfg.leg_stroke / 2
    housing_len = 0.55 * (lengths.min() - half)  # the rod slides out of a fixed housing
    legs, eqs, motors = [], [], []
    for i in range(6):
        L0 = lengths[i]
        spring = ""
        if spring_forces is not None:
            k = cfg.counterbalance_stiffness
            spring = f' stiffness="{k:.6g}" springref="{spring_forces[i] / k:.6g}"'
        legs.append(f"""
    <body name="leg{i}" pos="{_f(base[i])}" quat="{_f(_quat_z_to(dirs[i]))}">
      <joint name="ball{i}" type="ball" damping="{cfg.ball_damping}" armature="0.001"/>
      <geom name="housing{i}" type="cylinder" fromto="0 0 0 0 0 {housing_len:.6g}" size="0.018"
            mass="{cfg.housing_mass}" rgba="0.35 0.37 0.42 1"/>
      <body name="rod{i}">
        <joint name="slide{i}" type="slide" axis="0 0 1" limited="true" range="{-half:.6g} {half:.6g}"
               damping="{cfg.leg_damping}"{spring}/>
        <geom name="rod{i}" type="capsule" fromto="0 0 {0.3 * housing_len:.6g} 0 0 {L0:.6g}" size="0.01"
              mass="{cfg.rod_mass}" rgba="0.80 0.80 0.82 1"/>
        <site name="tip{i}" pos="0 0 {L0:.6g}" size="0.012"/>
      </body>
    </body>""")
        eqs.append(
            f'    <connect name="close{i}" site1="tip{i}" site2="attach{i}" '
            f'solref="{cfg.closure_timeconst:.6g} 1" solimp="0.95 0.99 0.001"/>'
        )
        motors.append(
            f'    <motor name="leg{i}" joint="slide{i}" gear="{cfg.f_max}" ctrlrange="-1 1" ctrllimited="true"/>'
        )
    sites = "\n".join(
        f'      <site name="attach{i}" pos="{_f(top[i])}" size="0.012" rgba="0.9 0.7 0.1 1"/>' for i in range(6)
    )
    r_plat = cfg.platform_radius + 0.025
    payload = ""
    if cfg.payload_mass > 0:
        payload = (
            f'      <geom name="payload" type="box" pos="0 0 0.045" size="0.05 0.05 0.035" '
            f'mass="{cfg.payload_mass}" rgba="0.20 0.45 0.85 1"/>'
        )
    return f"""<mujoco model="stewart_platform">
  <!-- Generated by course_lib.envs.stewart.build_mjcf from StewartConfig. -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{cfg.timestep}" gravity="0 0 {-cfg.gravity}" integrator="implicitfast"/>
  <default><geom contype="0" conaffinity="0"/></default>
  <visual><global offwidth="1280" offheight="960"/></visual>
  <worldbody>
    <light pos="0.3 -0.3 1.5" dir="-0.2 0.2 -1" directional="true"/>
    <geom name="floor" type="plane" size="0.6 0.6 0.01" rgba="0.92 0.92 0.92 1"/>
    <geom name="base" type="cylinder" pos="0 0 {cfg.base_height / 2:.6g}" size="{cfg.base_radius + 0.04:.6g} {cfg.base_height / 2:.6g}"
          rgba="0.25 0.27 0.32 1"/>
    <camera name="side" pos="0.9 -0.9 0.75" xyaxes="0.707 0.707 0 -0.3 0.3 0.9"/>
    <body name="platform" pos="{_f(home)}">
      <freejoint name="platform"/>
      <geom name="platform" type="cylinder" size="{r_plat:.6g} 0.01" mass="{cfg.platform_mass}" rgba="0.85 0.20 0.15 1"/>
{payload}
{sites}
    </body>{"".join(legs)}
  </worldbody>
  <equality>
{chr(10).join(eqs)}
  </equality>
  <actuator>
{chr(10).join(motors)}
  </actuator>
</mujoco>
"""


# ---------------------------------------------------------------------------------------
# The environment
# ---------------------------------------------------------------------------------------
class StewartEnv(CourseEnv):
    """Track a moving target pose with a 6-leg Stewart platform (see the module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100}
    env_name = "Stewart-v0"
    reset_options = ("trajectory",)
    action_meaning = "one force command per leg, scaled by F_max"

    def __init__(
        self,
        config: StewartConfig | None = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
        **overrides,
    ):
        self.config = cfg = make_config(StewartConfig, config, overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode, self._size = render_mode, (height, width)
        self._renderer: mujoco.Renderer | None = None
        self.metadata = dict(self.metadata, render_fps=int(round(1.0 / cfg.dt)))

        self.base_points, self.platform_points = attachment_points(cfg)
        self.home = np.array([0.0, 0.0, cfg.base_height + cfg.home_height])
        _, self.home_lengths, home_dirs, home_arms = leg_vectors(
            self.home, np.zeros(3), self.base_points, self.platform_points
        )
        self.mjcf = build_mjcf(cfg)
        self.model = mujoco.MjModel.from_xml_string(self.mjcf)
        if cfg.counterbalance:  # size each leg's spring to the static load at home, then rebuild
            statics = LegStatics(self.model, self.home_lengths)
            self.mjcf = build_mjcf(cfg, statics.forces(np.zeros(3), self.home_lengths, home_dirs, home_arms))
            self.model = mujoco.MjModel.from_xml_string(self.mjcf)
        self.data = mujoco.MjData(self.model)
        self._leg_quat0 = self.model.body_quat[[self.model.body(f"leg{i}").id for i in range(6)]].copy()
        self._ball_adr = [self.model.jnt_qposadr[self.model.joint(f"ball{i}").id] for i in range(6)]
        self._slide_adr = np.array([self.model.jnt_qposadr[self.model.joint(f"slide{i}").id] for i in range(6)])
        self._platform_body = self.model.body("platform").id
        self._stroke_limit = cfg.leg_stroke / 2 - cfg.stroke_margin

        # Observation layout and its scaling: one scale per 3-number group.
        scales = (
            cfg.obs_pos_scale,
            cfg.obs_vel_scale,
            cfg.obs_angle_scale,
            cfg.obs_angvel_scale,
            cfg.obs_err_pos_scale,
            cfg.obs_err_angle_scale,
            cfg.obs_pos_scale,
            cfg.obs_angle_scale,
        )
        self.obs_scale = np.repeat(scales, 3) if cfg.normalize_obs else np.ones(24)
        self._inv_scale = 1.0 / self.obs_scale
        self._raw, self._omega = np.zeros(24), np.zeros(3)
        # The slide joints sit at evenly spaced qpos addresses: a strided view reads them fastest.
        stride = int(self._slide_adr[1] - self._slide_adr[0])
        evenly = np.all(np.diff(self._slide_adr) == stride)
        self._slide_view = (
            slice(int(self._slide_adr[0]), int(self._slide_adr[-1]) + 1, stride) if evenly else self._slide_adr
        )
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(24,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(6,), dtype=np.float32)

        self.trajectory_name = cfg.trajectory
        self.targets = np.zeros((cfg.max_episode_steps + 1, 6))
        self.t = 0
        self._sq_pos = self._sq_ori = 0.0

    # -- helpers a controller or a plot may use ---------------------------------------------
    def platform_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Platform position relative to home (m) and roll-pitch-yaw (rad)."""
        qpos = self.data.qpos
        return qpos[0:3] - self.home, np.array(quat_to_rpy(qpos[3:7]))

    def leg_lengths(self) -> np.ndarray:
        """Current leg lengths (m), read from the prismatic joints."""
        return self.home_lengths + self.data.qpos[self._slide_adr]

    def target_path(self) -> np.ndarray:
        """The whole target trajectory of this episode in world coordinates, shape (T+1, 3)."""
        return self.targets[:, :3] + self.home

    def unscale_obs(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        """The observation in SI units, by name (positions relative to home)."""
        x = np.asarray(obs, dtype=float) * self.obs_scale
        names = (
            "position",
            "velocity",
            "rpy",
            "angular_velocity",
            "error_position",
            "error_rpy",
            "target_position",
            "target_rpy",
        )
        return {n: x[3 * k : 3 * k + 3] for k, n in enumerate(names)}

    def set_pose(self, position: np.ndarray, rpy: np.ndarray) -> None:
        """Put the platform at ``position`` (relative to home) and ``rpy``, at rest, legs closed.

        Closed-form inverse kinematics gives each leg's direction and length, so all six
        loop-closure constraints hold exactly.
        """
        pos = self.home + np.asarray(position, dtype=float)
        _, lengths, dirs, _ = leg_vectors(pos, rpy, self.base_points, self.platform_points)
        qpos = self.model.qpos0.copy()
        qpos[0:3], qpos[3:7] = pos, rpy_to_quat(rpy)
        for i in range(6):
            # Direction of leg i in its base frame, then the ball rotation that points it there.
            q_inv = self._leg_quat0[i] * np.array([1, -1, -1, -1])
            local = np.zeros(3)
            mujoco.mju_rotVecQuat(local, dirs[i], q_inv)
            qpos[self._ball_adr[i] : self._ball_adr[i] + 4] = _quat_z_to(local)
        qpos[self._slide_adr] = lengths - self.home_lengths
        self.data.qpos[:], self.data.qvel[:], self.data.ctrl[:] = qpos, 0.0, 0.0
        mujoco.mj_forward(self.model, self.data)

    # -- the gymnasium interface -------------------------------------------------------------
    # reset() and step() (course_lib.envs.base.CourseEnv) check the options and the action, then call these.
    def _reset(self, options: dict):
        cfg = self.config
        name = options.get("trajectory", cfg.trajectory)
        if name not in TRAJECTORIES:
            raise ValueError(f"unknown trajectory {name!r}; choose one of {TRAJECTORIES}")
        self.trajectory_name = name
        mujoco.mj_resetData(self.model, self.data)
        rng = self.np_random
        self.set_pose(
            rng.uniform(-cfg.init_pos_noise, cfg.init_pos_noise, 3),
            rng.uniform(-cfg.init_angle_noise, cfg.init_angle_noise, 3),
        )
        times = np.arange(cfg.max_episode_steps + 1) * cfg.dt
        self.targets = make_trajectory(name, times, rng, cfg.trajectories)
        self.t = 0
        self._sq_pos = self._sq_ori = 0.0
        obs, e_pos, e_ori = self._observe()
        return obs, {"position_error": e_pos, "orientation_error": e_ori, "trajectory": name}

    def _observe(self):
        """Observation, and the position and orientation error norms behind it.

        Written for speed (this runs every step): plain floats for the angles and one
        preallocated buffer, so the env costs little more than the physics.
        """
        d, raw = self.data, self._raw
        qpos = d.qpos
        raw[0:3] = qpos[0:3]
        raw[0:3] -= self.home
        raw[3:6] = d.qvel[0:3]
        rpy = quat_to_rpy(qpos[3:7].tolist())
        raw[6:9] = rpy
        # Free-joint angular velocity is in the body frame: rotate it to the world frame.
        mujoco.mju_rotVecQuat(self._omega, d.qvel[3:6], qpos[3:7])
        raw[9:12] = self._omega
        target = self.targets[self.t]
        raw[12:15] = target[:3]
        raw[12:15] -= raw[0:3]
        tr, tp, ty = target[3:].tolist()
        err_ori = (wrap_angle(tr - rpy[0]), wrap_angle(tp - rpy[1]), wrap_angle(ty - rpy[2]))
        raw[15:18] = err_ori
        raw[18:24] = target
        e = raw[12:15]
        e_pos = math.sqrt(e @ e)
        e_ori = math.sqrt(err_ori[0] ** 2 + err_ori[1] ** 2 + err_ori[2] ** 2)
        self._rpy = rpy
        return (raw * self._inv_scale).astype(np.float32), e_pos, e_ori

    def _step(self, a: np.ndarray):
        cfg = self.config
        self.data.ctrl[:] = a
        mujoco.mj_step(self.model, self.data, nstep=cfg.frame_skip)
        self.t += 1
        obs, e_pos, e_ori = self._observe()
        self._sq_pos += e_pos * e_pos
        self._sq_ori += e_ori * e_ori

        reward = -cfg.alpha * e_pos**2 - cfg.beta * e_ori**2 - cfg.lam * float(a @ a)
        if e_pos * e_pos + e_ori * e_ori < cfg.bonus_tol**2:
            reward += cfg.bonus
        terminated = self._unsafe()
        if terminated:
            reward += cfg.termination_reward
        truncated = self.t >= cfg.max_episode_steps
        info = {"position_error": e_pos, "orientation_error": e_ori}
        if terminated or truncated:
            info["rms_position_error"] = rms_pos = math.sqrt(self._sq_pos / self.t)
            info["rms_orientation_error"] = rms_ori = math.sqrt(self._sq_ori / self.t)
            info["episode_steps"] = self.t
            # Success: the whole episode played, tracked within the bonus tolerance on average.
            info["success"] = bool(truncated and not terminated and math.hypot(rms_pos, rms_ori) < cfg.bonus_tol)
        return obs, float(reward), terminated, truncated, info

    def _unsafe(self) -> bool:
        """Left the workspace, tilted too far, hit a stroke end, or the physics blew up."""
        cfg = self.config
        pos = self._raw[0:3]
        if pos @ pos > cfg.workspace_radius**2 or max(map(abs, self._rpy)) > cfg.max_angle:
            return True
        limit = self._stroke_limit
        if not all(-limit <= q <= limit for q in self.data.qpos[self._slide_view].tolist()):
            return True
        return not math.isfinite(self._raw.sum())

    # -- pictures ----------------------------------------------------------------------------------
    def render(self) -> Any:
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, *self._size)  # headless: import course_lib set MUJOCO_GL
        self._renderer.update_scene(self.data, camera="side")
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
