"""The humanoid: stand, then walk forward, through PD-controlled joints.

Source: [sources: humanoid] (reward shaping for humanoid PPO).

The robot (``assets/humanoid.xml``, written for the course) is a compact humanoid,
1.4 m and 45 kg, with 18 actuated joints: six per leg (hip yaw, roll, pitch; knee;
ankle pitch, roll) and three per arm (shoulder pitch, roll; elbow). Each joint is driven
the way a real robot's servo is: the policy sends a *joint position target*, and a PD
loop in the actuator (a MuJoCo ``position`` actuator with stiffness ``kp``, damping
``kv`` and a torque limit) turns it into torque at the physics rate, 200 Hz. The policy
acts at 50 Hz (``frame_skip`` 4 physics steps of 5 ms).

**Action**: 18 numbers in [-1, 1]; joint target = standing pose + ``action_scale`` *
action, clipped to the joint's range. Zero action therefore commands the standing pose
(the keyframe ``stand``, the source's "URDF default").

**Observation** (61 numbers, the layout in :attr:`HumanoidEnv.obs_slices`):

===================  ====  ============================================================
joint positions       18   q - q_stand (rad)
joint velocities      18   qdot * ``joint_velocity_obs_scale``
gravity               3    unit gravity direction in the torso frame ((0, 0, -1) upright)
angular velocity      3    torso angular velocity in the torso frame * ``angular_velocity_obs_scale``
previous action       18   the action of the previous step
command               1    commanded forward velocity (m/s); 0 for standing
===================  ====  ============================================================

Both tasks share this layout, so a standing policy can start walking training. The
observation holds what a real robot measures (encoders and an IMU), not the torso's
height or world position.

**Reward**: the source's terms, in :mod:`course_lib.envs.humanoid_rewards`. The task
``"stand"`` rewards the standing terms only; ``"walk"`` mixes in the walking terms with
the curriculum weight ``stand_weight`` (0.8 at the start, the source's 80%), which a
training loop lowers with :meth:`HumanoidEnv.set_stand_weight`.

**Episode**: ends (terminated) when the torso drops below ``min_torso_height`` or tilts
past ``max_tilt``; is cut (truncated) after ``episode_seconds`` (10 s = 500 steps).

**Pushes**: with ``push_interval_s > 0``, every interval a horizontal force of
``push_force`` newtons in a random direction acts on the torso for ``push_duration_s``
(the standing benchmark and the sim-to-real chapter use them).

``info`` holds every reward term (``info["reward_terms"]``), the forward velocity, the
torso height, the tilt, the foot forces and horizontal foot speeds, the command, and a
``fallen`` flag.

Usage::

    import gymnasium as gym, course_lib
    from course_lib.controllers.pd_stand import PDStandController

    env = gym.make("course_lib/HumanoidStand-v0")          # or HumanoidWalk-v0, Humanoid-v0
    env = gym.make("course_lib/HumanoidStand-v0", push_interval_s=2.0, push_force=75.0)
    controller = PDStandController(env)
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(controller.act(obs))
    env.unwrapped.set_curriculum_progress(0.5)             # walking: shift weight toward walking
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces

from course_lib.envs import humanoid_rewards as rw
from course_lib.envs.base import CourseEnv, make_config

MODEL_PATH = str(Path(__file__).parent / "assets" / "humanoid.xml")
TASKS = ("stand", "walk")


@dataclass
class HumanoidConfig:
    """Everything that defines the humanoid tasks (the model itself is in the XML)."""

    task: str = "stand"  # "stand" or "walk"
    model_path: str = MODEL_PATH
    frame_skip: int = 4  # physics steps (5 ms each) per action: control at 50 Hz
    episode_seconds: float = 10.0  # episode length before truncation
    action_scale: float = 0.25  # rad of joint target per unit of action (usual in legged-robot RL)
    reset_joint_noise: float = 0.02  # rad, uniform noise on the joints at reset
    joint_velocity_obs_scale: float = 0.05  # brings joint velocities (rad/s) near unit size
    angular_velocity_obs_scale: float = 0.25  # same for the torso's angular velocity
    min_torso_height: float = 0.55  # m: below this the robot has fallen (0.76 standing)
    max_tilt: float = 0.8  # rad: torso tilt beyond which the robot has fallen
    command_range: tuple[float, float] = (0.3, 0.8)  # m/s, walking command drawn per episode
    stand_weight: float | None = None  # share of the standing terms; None: 1.0 (stand) or
    #                                   reward.stand_weight_start = 0.8 (walk, the source's 80%)
    push_interval_s: float = 0.0  # seconds between pushes; 0 turns pushes off
    push_force: float = 0.0  # N, magnitude of each push (direction random, horizontal)
    push_duration_s: float = 0.1  # s, how long each push lasts
    render_width: int = 480
    render_height: int = 360
    reward: rw.RewardConfig = field(default_factory=rw.RewardConfig)

    def validate(self) -> None:
        if self.task not in TASKS:
            raise ValueError(f"humanoid task must be one of {TASKS}, got {self.task!r}")
        if not (isinstance(self.frame_skip, (int, np.integer)) and self.frame_skip >= 1):
            raise ValueError(f"frame_skip must be an integer >= 1, got {self.frame_skip!r}")
        for name in ("episode_seconds", "action_scale", "min_torso_height", "max_tilt", "push_duration_s"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        for name in (
            "reset_joint_noise",
            "joint_velocity_obs_scale",
            "angular_velocity_obs_scale",
            "push_interval_s",
            "push_force",
        ):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.max_tilt > math.pi:
            raise ValueError(f"max_tilt must be at most pi rad, got {self.max_tilt}")
        lo, hi = self.command_range
        if not lo <= hi:
            raise ValueError(f"command_range must be (low, high) with low <= high, got {self.command_range}")
        if self.stand_weight is not None and not 0.0 <= self.stand_weight <= 1.0:
            raise ValueError(f"stand_weight must be in [0, 1] or None, got {self.stand_weight}")
        if self.render_width < 1 or self.render_height < 1:
            raise ValueError(f"render size must be positive, got {self.render_width}x{self.render_height}")
        self.reward.validate()


class HumanoidEnv(CourseEnv):
    """Stand or walk forward with an 18-joint humanoid driven by PD position targets."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}
    env_name = "Humanoid-v0"
    reset_options = ("command", "stand_weight")
    action_meaning = "joint targets around the standing pose, scaled by action_scale"

    def __init__(self, config: HumanoidConfig | None = None, render_mode: str | None = None, **overrides):
        self.config = make_config(HumanoidConfig, config, overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        cfg = self.config

        self.model = mujoco.MjModel.from_xml_path(cfg.model_path)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.dt = m.opt.timestep * cfg.frame_skip  # seconds per env step (0.02 s)
        self.max_steps = int(round(cfg.episode_seconds / self.dt))
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.dt))}

        # The robot's parts, looked up once by name.
        self._key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "stand")
        self._torso = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "torso")
        self._soles = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, n) for n in ("left_sole", "right_sole")]
        self._touch = [m.sensor(f"{s}_sole_force").adr[0] for s in ("left", "right")]
        self._foot_vel = [m.sensor(f"{s}_foot_vel").adr[0] for s in ("left", "right")]
        self.joint_names = tuple(m.joint(m.actuator_trnid[i, 0]).name for i in range(m.nu))
        self.n_joints = m.nu
        # Actuator i drives joint i, whose position is qpos[7 + i] and velocity qvel[6 + i].
        qadr = [m.jnt_qposadr[m.actuator_trnid[i, 0]] for i in range(m.nu)]
        if qadr != list(range(7, 7 + m.nu)):
            raise ValueError("humanoid model: actuators must follow the joint order after the free joint")
        self.standing_pose = m.key_qpos[self._key, 7:].copy()
        self.joint_low, self.joint_high = m.actuator_ctrlrange[:, 0].copy(), m.actuator_ctrlrange[:, 1].copy()
        self.weight = float(m.body_subtreemass[self._torso] * -m.opt.gravity[2])  # N

        n = self.n_joints
        sizes = {"joint_pos": n, "joint_vel": n, "gravity": 3, "angular_velocity": 3, "prev_action": n, "command": 1}
        self.obs_slices, start = {}, 0
        for name, size in sizes.items():
            self.obs_slices[name] = slice(start, start + size)
            start += size
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(start,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)

        self.set_stand_weight(
            cfg.stand_weight
            if cfg.stand_weight is not None
            else 1.0
            if cfg.task == "stand"
            else cfg.reward.stand_weight_start
        )
        self._renderer: mujoco.Renderer | None = None
        self._push_every = self._push_steps = self._push_left = 0
        self.command = 0.0
        self.prev_action = np.zeros(n)
        self.steps = 0
        # Added to the standing pose before the action: a gait reference (``GaitClock``) moves it
        # every step; the pose term then measures the distance to it. Zero: plain standing.
        self.reference_offset = np.zeros(n)
        self._leg = {name: i for i, name in enumerate(self.joint_names)}

    # -- the action mapping -----------------------------------------------------------
    def action_to_targets(self, action: Any) -> np.ndarray:
        """Joint targets (rad) that an action in [-1, 1]^18 commands."""
        action = np.asarray(action, dtype=np.float64)
        return np.clip(
            self.standing_pose + self.reference_offset + self.config.action_scale * action,
            self.joint_low,
            self.joint_high,
        )

    def targets_to_action(self, targets: np.ndarray) -> np.ndarray:
        """The action that commands joint ``targets`` (rad), clipped to [-1, 1]."""
        targets = np.asarray(targets, dtype=np.float64)
        if targets.shape != (self.n_joints,):
            raise ValueError(f"joint targets must have shape ({self.n_joints},), got {targets.shape}")
        return np.clip(
            (targets - self.standing_pose - self.reference_offset) / self.config.action_scale, -1.0, 1.0
        ).astype(np.float32)

    def stepping_offsets(self, phase: float, lift: float = 0.3, sweep: float = 0.15) -> np.ndarray:
        """Joint offsets (rad) of a simple stepping gait at ``phase`` in [0, 1): the left leg swings
        in the first half, the right in the second. A swinging leg bends its knee by up to
        ``lift`` and swings its hip from ``sweep`` behind to ``sweep`` in front; the standing leg's
        hip sweeps back, which moves the body forward over it; each ankle keeps its sole level.
        Open loop, it falls within about 2 s: balance is left to the policy on top."""
        off = np.zeros(self.n_joints)
        for side, start in (("left", 0.0), ("right", 0.5)):
            s = (phase - start) % 1.0
            if s < 0.5:  # swing
                knee = lift * math.sin(2.0 * math.pi * s)
                hip = -0.5 * knee + sweep * math.cos(2.0 * math.pi * s)
            else:  # stance
                knee, hip = 0.0, -sweep * math.cos(2.0 * math.pi * (s - 0.5))
            off[self._leg[f"{side}_hip_pitch"]] = hip
            off[self._leg[f"{side}_knee"]] = knee
            off[self._leg[f"{side}_ankle_pitch"]] = -(hip + knee)
        return off

    def set_stand_weight(self, weight: float) -> None:
        """Set the curriculum weight: the share of the standing terms in the reward."""
        if not 0.0 <= weight <= 1.0:
            raise ValueError(f"stand_weight must be in [0, 1], got {weight}")
        self.stand_weight = float(weight)
        self.term_weights = rw.term_weights(self.config.reward, self.stand_weight)

    def set_curriculum_progress(self, progress: float) -> None:
        """Set the curriculum weight from training progress in [0, 1]: 0.8 at 0 (the
        source's 80% for standing), ``reward.stand_weight_end`` at 1."""
        self.set_stand_weight(rw.curriculum_stand_weight(progress, self.config.reward))

    # -- measurements -------------------------------------------------------------------
    def _gravity_body(self) -> tuple:
        """Unit gravity direction in the torso frame, from the torso's quaternion.

        It is minus the third row of the torso's rotation matrix: what an IMU's
        accelerometer reads when the robot is still.
        """
        w, x, y, z = self.data.qpos[3:7].tolist()  # plain floats: faster than numpy scalars
        return (-2.0 * (x * z - w * y), -2.0 * (y * z + w * x), -(1.0 - 2.0 * (x * x + y * y)))

    def _observation(self, gravity) -> np.ndarray:
        cfg, d = self.config, self.data
        return np.concatenate(
            (
                d.qpos[7:] - self.standing_pose,
                d.qvel[6:] * cfg.joint_velocity_obs_scale,
                gravity,
                d.qvel[3:6] * cfg.angular_velocity_obs_scale,  # a free joint's angular velocity is in the body frame
                self.prev_action,
                (self.command,),
            ),
            dtype=np.float32,
        )

    # -- the gymnasium interface ------------------------------------------------------
    # reset() and step() (course_lib.envs.base.CourseEnv) check the options and the action, then call these.
    def _reset(self, options: dict):
        cfg, m, d = self.config, self.model, self.data
        cfg.validate()  # the config may have been edited since the last episode (e.g. pushes)
        mujoco.mj_resetDataKeyframe(m, d, self._key)
        noise = cfg.reset_joint_noise
        if noise > 0:
            d.qpos[7:] = np.clip(
                d.qpos[7:] + self.np_random.uniform(-noise, noise, self.n_joints), self.joint_low, self.joint_high
            )
        d.ctrl[:] = self.standing_pose
        self.reference_offset = np.zeros(self.n_joints)
        mujoco.mj_forward(m, d)

        if "command" in options:
            command = float(options["command"])
            if not math.isfinite(command):
                raise ValueError(f"command must be a finite forward velocity in m/s, got {options['command']!r}")
            self.command = command
        elif cfg.task == "walk":
            self.command = float(self.np_random.uniform(*cfg.command_range))
        else:
            self.command = 0.0
        if "stand_weight" in options:
            self.set_stand_weight(float(options["stand_weight"]))
        self.prev_action = np.zeros(self.n_joints)
        self.steps = 0
        # Pushes are read from the config here, so a change to it applies from the next episode.
        self._push_every = int(round(cfg.push_interval_s / self.dt)) if cfg.push_interval_s > 0 else 0
        self._push_steps = max(1, int(round(cfg.push_duration_s / self.dt)))
        self._push_left = 0
        gravity = self._gravity_body()
        info = {"command": self.command, "torso_height": float(d.qpos[2]), "stand_weight": self.stand_weight}
        return self._observation(gravity), info

    def _push(self) -> None:
        """Start, hold or end a push on the torso (a horizontal force of fixed size)."""
        if self._push_left > 0:
            self._push_left -= 1
            if self._push_left == 0:
                self.data.xfrc_applied[self._torso, :3] = 0.0
        elif self.steps > 0 and self.steps % self._push_every == 0:
            angle = self.np_random.uniform(0.0, 2.0 * math.pi)
            f = self.config.push_force
            self.data.xfrc_applied[self._torso, :3] = (f * math.cos(angle), f * math.sin(angle), 0.0)
            self._push_left = self._push_steps

    def _step(self, a: np.ndarray):
        cfg, m, d, rc = self.config, self.model, self.data, self.config.reward
        # The PD loop lives in the actuators: we only set the targets (clipped to the joint ranges).
        targets = self.standing_pose + self.reference_offset + cfg.action_scale * a
        d.ctrl[:] = np.minimum(np.maximum(targets, self.joint_low, out=targets), self.joint_high, out=targets)
        if self._push_every:
            self._push()
        mujoco.mj_step(m, d, cfg.frame_skip)
        self.steps += 1

        gravity = self._gravity_body()
        height = float(d.qpos[2])
        tilt = math.acos(min(1.0, max(-1.0, -gravity[2])))
        fallen = height < cfg.min_torso_height or tilt > cfg.max_tilt
        # Foot sensors, from the last physics substep (5 ms old, enough for the reward).
        # Two feet: plain Python floats are faster than tiny numpy arrays.
        sensors = d.sensordata.tolist()
        forces = [sensors[i] / self.weight for i in self._touch]  # body weights
        speeds = [math.hypot(sensors[i], sensors[i + 1]) for i in self._foot_vel]  # horizontal, m/s
        heights = [d.site_xpos[i, 2] for i in self._soles]  # sole heights, m
        velocity = float(d.qvel[0])
        joint_pos = d.qpos[7:]

        terms = {
            "pose": rw.pose_reward(joint_pos, self.standing_pose + self.reference_offset, rc.pose_sigma),
            "upright": rw.upright_reward(gravity, rc.upright_sigma),
            "alive": rw.alive_reward(fallen),
            "forward_velocity": rw.forward_velocity_reward(
                velocity, self.command, rc.velocity_sigma, rc.velocity_kernel
            ),
            "feet_clearance": rw.feet_clearance_reward(heights, speeds, rc.clearance_height, rc.clearance_sigma),
            "contact_forces": rw.contact_forces_reward(forces, rc.max_contact_force, rc.contact_force_sigma),
            "action_smoothness": rw.action_smoothness_reward(a, self.prev_action, rc.smoothness_sigma),
        }
        reward = rw.total_reward(terms, self.term_weights)
        self.prev_action = a
        obs = self._observation(gravity)
        truncated = self.steps >= self.max_steps and not fallen
        info = {
            "reward_terms": terms,
            "forward_velocity": velocity,
            "torso_height": height,
            "tilt": tilt,
            "foot_forces": tuple(f * self.weight for f in forces),  # N
            "foot_speeds": tuple(speeds),  # m/s, horizontal
            "command": self.command,
            "stand_weight": self.stand_weight,
            "fallen": fallen,
            "time": self.steps * self.dt,
        }
        return obs, float(reward), fallen, truncated, info

    # -- pictures ---------------------------------------------------------------------
    def render(self) -> Any:
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            # Needs an OpenGL context: headless, import course_lib set MUJOCO_GL to egl or osmesa.
            self._renderer = mujoco.Renderer(self.model, self.config.render_height, self.config.render_width)
        self._renderer.update_scene(self.data, camera="track")
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class HumanoidStandEnv(HumanoidEnv):
    """``course_lib/HumanoidStand-v0``: stay standing; the reward has the standing terms only."""

    env_name = "HumanoidStand-v0"

    def __init__(self, config: HumanoidConfig | None = None, render_mode: str | None = None, **overrides):
        _set_task(config, overrides, "stand")
        super().__init__(config, render_mode, **overrides)


class HumanoidWalkEnv(HumanoidEnv):
    """``course_lib/HumanoidWalk-v0``: walk forward at a commanded speed, standing terms at 80%."""

    env_name = "HumanoidWalk-v0"

    def __init__(self, config: HumanoidConfig | None = None, render_mode: str | None = None, **overrides):
        _set_task(config, overrides, "walk")
        super().__init__(config, render_mode, **overrides)


def _set_task(config, overrides, task):
    if config is not None:
        if config.task != task:
            raise ValueError(f"this environment is the {task!r} task, but the config says task={config.task!r}")
    elif overrides.setdefault("task", task) != task:
        raise ValueError(f"this environment is the {task!r} task, got task={overrides['task']!r}")
