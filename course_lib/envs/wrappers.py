"""Wrappers that change how an agent meets a robot, one idea each.

- ``DiscretizeAction``: a continuous robot for a discrete agent (DQN), as a fixed menu of actions.
- ``ActionLowPass``: a first-order low-pass filter on the commands (smooth motors).
- ``ActionRatePenalty``: a reward penalty on the change of action per step.
- ``ActionDelay``: the command reaches the actuators 1..k steps late, as over a real bus.
- ``ObservationNoise``: Gaussian sensor noise.
- ``PreviousAction``: the last action appended to the observation, a one-step memory.
- ``DomainRandomization``: for MuJoCo robots, masses, inertias and friction drawn per episode.
- ``RandomPushes``: for MuJoCo robots, random external forces on a body.
- ``FixedPerturbation``: for MuJoCo robots, one fixed change of the physics (a heavier body,
  less friction or damping): the "real robot" that a simulated policy meets.
- ``ActionRecorder``: keeps the actions that reach the robot, to measure smoothness.
- ``domain_randomized``: the source's full randomisation recipe (7.5) as one stack of the above.
- ``ObservationNormalization``: running mean/std of the observation, frozen for deployment.
- ``TrajectoryCurriculum``: the Stewart platform's three phases (7.4): hold a point, a slow
  trajectory, full speed with noise.
- ``ProgressCurriculum``: drives any ``set_curriculum_progress`` (the humanoid's walking
  reward, ``TrajectoryCurriculum``, ``AssistForce``) from the number of steps played.
- ``GaitClock``: a walking rhythm for a legged robot: the phase of a clock in the observation,
  and a reward for lifting each foot in its half of the cycle.
- ``AssistForce``: a helping hand that pushes a MuJoCo robot forward while it is slower than
  its command, withdrawn as training goes on (a curriculum on the dynamics, not the reward).
- ``SafetyLayer``: clips the force command and hands control to a safe fallback near the
  workspace limits (section 8: "safety layers ... override the RL policy").

Each one draws its randomness from the wrapped env's seeded generator, so ``reset(seed=...)``
still makes a run reproducible.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass
from collections import deque

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import RecordConstructorArgs


def _check_box(env, who):
    if not isinstance(env.action_space, spaces.Box):
        raise ValueError(f"{who} needs a continuous (Box) action space, got {env.action_space}")


class DiscretizeAction(gym.ActionWrapper, RecordConstructorArgs):
    """Turn a Box action space into ``Discrete(n)``: action ``i`` is the i-th vector of a menu.

    - ``mode="grid"``: every combination of ``bins`` evenly spaced values per dimension
      (``bins ** dims`` actions; fine for a few dimensions).
    - ``mode="axes"``: the centre of the box, plus one dimension at a time pushed to each of
      its ``bins - 1`` other levels (``1 + dims * (bins - 1)`` actions; scales to a humanoid,
      but can only move one joint at a time, which is why DQN is a poor fit there).
    """

    def __init__(self, env, bins: int = 3, mode: str = "grid", max_actions: int = 4096):
        RecordConstructorArgs.__init__(self, bins=bins, mode=mode, max_actions=max_actions)
        super().__init__(env)
        _check_box(env, "DiscretizeAction")
        if bins < 2:
            raise ValueError(f"bins must be at least 2, got {bins}")
        low, high = env.action_space.low.astype(np.float64), env.action_space.high.astype(np.float64)
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
            raise ValueError("DiscretizeAction needs a bounded action space")
        levels = np.linspace(low, high, bins)  # (bins, dims)
        dims = low.shape[0]
        if mode == "grid":
            count = bins ** dims
            if count > max_actions:
                raise ValueError(f"a grid of {bins} bins over {dims} dimensions is {count} actions "
                                 f"(more than max_actions={max_actions}); use mode='axes' or fewer bins")
            menu = np.array(list(itertools.product(*[levels[:, d] for d in range(dims)])))
        elif mode == "axes":
            centre = (low + high) / 2
            menu = [centre]
            for d in range(dims):
                for level in levels[:, d]:
                    if not np.isclose(level, centre[d]):
                        a = centre.copy()
                        a[d] = level
                        menu.append(a)
            menu = np.array(menu)
        else:
            raise ValueError(f"mode must be 'grid' or 'axes', got {mode!r}")
        self.menu = menu.astype(env.action_space.dtype)
        self.action_space = spaces.Discrete(len(self.menu))

    def action(self, action):
        try:
            index = int(action)
        except (TypeError, ValueError):
            raise ValueError(f"discretised action must be an integer index, got {action!r}") from None
        if not 0 <= index < len(self.menu) or index != action:
            raise ValueError(f"discretised action must be an integer in 0..{len(self.menu) - 1}, got {action!r}")
        return self.menu[index]


class ActionLowPass(gym.ActionWrapper, RecordConstructorArgs):
    """a_sent = alpha * a_sent_prev + (1 - alpha) * a_policy: alpha 0 is no filter, near 1 is sluggish.

    The source (001, 7.3) writes the same filter with its alpha on the *new* action,
    ``a_applied = alpha_src * a_policy + (1 - alpha_src) * a_prev``: ``alpha = 1 - alpha_src``.
    """

    def __init__(self, env, alpha: float = 0.5):
        RecordConstructorArgs.__init__(self, alpha=alpha)
        super().__init__(env)
        _check_box(env, "ActionLowPass")
        if not 0.0 <= alpha < 1.0:
            raise ValueError(f"alpha must be in [0, 1), got {alpha}")
        self.alpha = alpha
        self._previous = None

    def reset(self, **kwargs):
        self._previous = None
        return self.env.reset(**kwargs)

    def action(self, action):
        action = np.asarray(action, dtype=np.float64)
        if self._previous is None:
            self._previous = action
        self._previous = self.alpha * self._previous + (1.0 - self.alpha) * action
        return self._previous.astype(self.env.action_space.dtype)


class ActionRatePenalty(gym.Wrapper, RecordConstructorArgs):
    """reward -= weight * |a_t - a_{t-1}|^2, and ``info["action_rate"]`` = |a_t - a_{t-1}|."""

    def __init__(self, env, weight: float = 0.1):
        RecordConstructorArgs.__init__(self, weight=weight)
        super().__init__(env)
        _check_box(env, "ActionRatePenalty")
        if weight < 0:
            raise ValueError(f"weight must be non-negative, got {weight}")
        self.weight = weight
        self._previous = None

    def reset(self, **kwargs):
        self._previous = None
        return self.env.reset(**kwargs)

    def step(self, action):
        action = np.asarray(action, dtype=np.float64)
        change = np.zeros_like(action) if self._previous is None else action - self._previous
        self._previous = action
        obs, reward, terminated, truncated, info = self.env.step(action.astype(self.env.action_space.dtype))
        rate = float(np.linalg.norm(change))
        info = dict(info, action_rate=rate)
        return obs, reward - self.weight * rate ** 2, terminated, truncated, info


class ActionDelay(gym.Wrapper, RecordConstructorArgs):
    """The robot receives each command ``delay`` steps late; with ``delay=(lo, hi)`` the delay
    is drawn per episode. Until the first command arrives, the robot gets ``hold_action``
    (default: the centre of the action space)."""

    def __init__(self, env, delay=1, hold_action=None):
        RecordConstructorArgs.__init__(self, delay=delay, hold_action=hold_action)
        super().__init__(env)
        lo, hi = (delay, delay) if np.isscalar(delay) else delay
        if not 0 <= lo <= hi:
            raise ValueError(f"delay must be a non-negative step count or a (min, max) pair, got {delay}")
        self.delay_range = (int(lo), int(hi))
        space = env.action_space
        if hold_action is None:
            hold_action = (space.low + space.high) / 2 if isinstance(space, spaces.Box) else 0
        self.hold_action = hold_action
        self.delay = int(lo)
        self._queue = deque()

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        lo, hi = self.delay_range
        self.delay = int(self.env.unwrapped.np_random.integers(lo, hi + 1))
        self._queue = deque([self.hold_action] * self.delay)
        return obs, dict(info, action_delay=self.delay)

    def step(self, action):
        self._queue.append(action)
        return self.env.step(self._queue.popleft())


class ObservationNoise(gym.ObservationWrapper, RecordConstructorArgs):
    """obs + N(0, std^2), per dimension (``std`` a number or an array)."""

    def __init__(self, env, std=0.01):
        RecordConstructorArgs.__init__(self, std=std)
        super().__init__(env)
        self.std = np.asarray(std, dtype=np.float64)
        if np.any(self.std < 0):
            raise ValueError(f"noise std must be non-negative, got {std}")

    def observation(self, observation):
        noise = self.env.unwrapped.np_random.normal(size=np.shape(observation)) * self.std
        return (observation + noise).astype(self.observation_space.dtype)


class PreviousAction(gym.Wrapper, RecordConstructorArgs):
    """The observation with the previous action (clipped to the action bounds) appended; zeros
    after a reset.

    A one-step memory for a reactive policy. Why it helps on the mobile robot: facing an
    obstacle with the goal behind it, "turn away" and "turn back to the goal" balance, and a
    deterministic policy that sees only the present stops there. Knowing which way it was
    turning lets it keep going, like the hysteresis of a wall-following rule.
    """

    def __init__(self, env):
        RecordConstructorArgs.__init__(self)
        super().__init__(env)
        _check_box(env, "PreviousAction")
        obs_space, act_space = env.observation_space, env.action_space
        if not isinstance(obs_space, spaces.Box) or len(obs_space.shape) != 1:
            raise ValueError(f"PreviousAction needs a flat Box observation, got {obs_space}")
        self.observation_space = spaces.Box(np.concatenate([obs_space.low, act_space.low]).astype(np.float32),
                                            np.concatenate([obs_space.high, act_space.high]).astype(np.float32),
                                            dtype=np.float32)
        self._last = np.zeros(act_space.shape, np.float32)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._last = np.zeros_like(self._last)
        return self._join(obs), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        space = self.env.action_space
        self._last = np.clip(np.asarray(action, np.float32).reshape(space.shape), space.low, space.high)
        return self._join(obs), reward, terminated, truncated, info

    def _join(self, obs):
        return np.concatenate([np.asarray(obs, np.float32), self._last])


def _mujoco_parts(env, who):
    base = env.unwrapped
    model, data = getattr(base, "model", None), getattr(base, "data", None)
    if model is None or data is None or not hasattr(model, "body_mass"):
        raise ValueError(f"{who} needs a MuJoCo environment exposing .model and .data, got {type(base).__name__}")
    return model, data


class DomainRandomization(gym.Wrapper, RecordConstructorArgs):
    """On every reset, scale each body's mass and inertia by U(1 - mass_range, 1 + mass_range)
    and each geom's sliding friction by U(friction_low, friction_high), around the nominal model.

    The drawn scales are in ``info["randomization"]`` at reset, so an evaluation can report them.
    """

    def __init__(self, env, mass_range: float = 0.2, friction_range=(0.7, 1.3)):
        RecordConstructorArgs.__init__(self, mass_range=mass_range, friction_range=friction_range)
        super().__init__(env)
        if not 0 <= mass_range < 1:
            raise ValueError(f"mass_range must be in [0, 1), got {mass_range}")
        if not 0 < friction_range[0] <= friction_range[1]:
            raise ValueError(f"friction_range must be 0 < low <= high, got {friction_range}")
        self.mass_range, self.friction_range = mass_range, tuple(friction_range)
        model, _ = _mujoco_parts(env, "DomainRandomization")
        self._nominal = (model.body_mass.copy(), model.body_inertia.copy(), model.geom_friction.copy())

    def reset(self, **kwargs):
        # Reset first (which seeds the generator), then draw this episode's physics. The
        # reset pose does not depend on masses or friction; the dynamics from here on do.
        obs, info = self.env.reset(**kwargs)
        model, _ = _mujoco_parts(self.env, "DomainRandomization")
        rng = self.env.unwrapped.np_random
        mass, inertia, friction = self._nominal
        scale = rng.uniform(1 - self.mass_range, 1 + self.mass_range, size=mass.shape)
        f_scale = rng.uniform(*self.friction_range)
        model.body_mass[:] = mass * scale
        model.body_inertia[:] = inertia * scale[:, None]
        model.geom_friction[:, 0] = friction[:, 0] * f_scale
        return obs, dict(info, randomization={"mass_scale": scale, "friction_scale": f_scale})


class RandomPushes(gym.Wrapper, RecordConstructorArgs):
    """Every ``interval`` steps (on average), push ``body`` with a horizontal force of
    ``force`` newtons in a random direction for ``duration`` steps."""

    def __init__(self, env, body: str | int = 1, force: float = 50.0, interval: int = 100, duration: int = 5):
        RecordConstructorArgs.__init__(self, body=body, force=force, interval=interval, duration=duration)
        super().__init__(env)
        model, _ = _mujoco_parts(env, "RandomPushes")
        if isinstance(body, str):
            import mujoco

            body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
            if body_id < 0:
                raise ValueError(f"RandomPushes: the model has no body named {body!r}")
            body = body_id
        if not 0 < body < model.nbody:
            raise ValueError(f"RandomPushes: body index must be in 1..{model.nbody - 1}, got {body}")
        if interval < 1 or duration < 1 or force < 0:
            raise ValueError("RandomPushes needs interval >= 1, duration >= 1 and force >= 0")
        self.body, self.force, self.interval, self.duration = body, force, interval, duration
        self._left = 0
        self.pushes = 0

    def reset(self, **kwargs):
        _, data = _mujoco_parts(self.env, "RandomPushes")
        data.xfrc_applied[self.body] = 0.0
        self._left, self.pushes = 0, 0
        return self.env.reset(**kwargs)

    def step(self, action):
        _, data = _mujoco_parts(self.env, "RandomPushes")
        rng = self.env.unwrapped.np_random
        if self._left == 0 and rng.random() < 1.0 / self.interval:
            angle = rng.uniform(0, 2 * np.pi)
            data.xfrc_applied[self.body, :3] = self.force * np.array([np.cos(angle), np.sin(angle), 0.0])
            self._left, self.pushes = self.duration, self.pushes + 1
        result = self.env.step(action)
        if self._left > 0:
            self._left -= 1
            if self._left == 0:
                data.xfrc_applied[self.body] = 0.0
        obs, reward, terminated, truncated, info = result
        return obs, reward, terminated, truncated, dict(info, pushing=self._left > 0, pushes=self.pushes)


class ActionRecorder(gym.Wrapper):
    """Records the actions of the current episode as they reach the wrapped env; wrap it
    *inside* a filter or delay to see what the robot receives."""

    def __init__(self, env):
        super().__init__(env)
        self.actions = []

    def reset(self, **kwargs):
        self.actions = []
        return self.env.reset(**kwargs)

    def step(self, action):
        self.actions.append(np.array(action, dtype=np.float64))
        return self.env.step(action)

    def mean_action_change(self) -> float:
        """Mean |a_t - a_{t-1}| per action dimension and step (0 for fewer than two steps)."""
        if len(self.actions) < 2:
            return 0.0
        return float(np.abs(np.diff(np.array(self.actions), axis=0)).mean())


class FixedPerturbation(gym.Wrapper, RecordConstructorArgs):
    """A fixed change of a MuJoCo robot's physics, for evaluating a policy off its training
    model: ``mass_scale`` maps body names to factors on mass and inertia (a heavier torso or
    payload), ``friction_scale`` multiplies every geom's sliding friction and
    ``damping_scale`` every joint's damping (the Stewart platform's leg friction)."""

    def __init__(self, env, mass_scale: dict | None = None, friction_scale: float = 1.0, damping_scale: float = 1.0):
        RecordConstructorArgs.__init__(self, mass_scale=mass_scale, friction_scale=friction_scale,
                                       damping_scale=damping_scale)
        super().__init__(env)
        model, _ = _mujoco_parts(env, "FixedPerturbation")
        if not (friction_scale > 0 and damping_scale >= 0):
            raise ValueError(f"friction_scale must be > 0 and damping_scale >= 0, got {friction_scale}, {damping_scale}")
        for name, factor in (mass_scale or {}).items():
            body = model.body(name).id if name in [model.body(i).name for i in range(model.nbody)] else -1
            if body < 0:
                raise ValueError(f"FixedPerturbation: the model has no body named {name!r}")
            if not factor > 0:
                raise ValueError(f"mass scale of {name!r} must be positive, got {factor}")
            model.body_mass[body] *= factor
            model.body_inertia[body] *= factor
        model.geom_friction[:, 0] *= friction_scale
        model.dof_damping[:] *= damping_scale
        self.perturbation = {"mass_scale": dict(mass_scale or {}), "friction_scale": friction_scale,
                             "damping_scale": damping_scale}


# ----------------------------------------------------------------------------- the source's recipe
@dataclass
class RandomizationConfig:
    """Domain randomisation as the Stewart source lists it (001, section 7.5).

    The source names the quantities and gives two numbers (mass and inertia +-20%, delay
    1-3 steps); the rest are the course's choices, in the units of the robot's observation
    and in newtons.
    """

    mass_range: float = 0.2  # source 7.5: "Mass & inertia: +-20% variation"
    friction_range: tuple[float, float] = (0.7, 1.3)  # source: "random friction coefficients" (no values given)
    obs_noise_std: float = 0.01  # source: "Gaussian noise on position/velocity readings" (no value given)
    delay_steps: tuple[int, int] = (1, 3)  # source 7.5: "Random 1-3 step delay in action execution"
    push_force: float = 0.0  # N; source: "Random perturbations during trajectory" (0: no pushes)
    push_interval: int = 100  # mean steps between pushes
    push_duration: int = 5  # steps each push lasts

    def validate(self) -> None:
        if not 0 <= self.mass_range < 1:
            raise ValueError(f"mass_range must be in [0, 1), got {self.mass_range}")
        lo, hi = self.delay_steps
        if not 0 <= lo <= hi:
            raise ValueError(f"delay_steps must be (min, max) with 0 <= min <= max, got {self.delay_steps}")
        if self.obs_noise_std < 0 or self.push_force < 0:
            raise ValueError("obs_noise_std and push_force must be non-negative")


def domain_randomized(env, config: RandomizationConfig | None = None, push_body: str | int = 1) -> gym.Env:
    """``env`` wrapped in the full recipe: physics drawn per episode, pushes on ``push_body``,
    a random 1-3 step delay, then sensor noise (outermost: the agent sees noisy readings)."""
    c = config or RandomizationConfig()
    c.validate()
    env = DomainRandomization(env, mass_range=c.mass_range, friction_range=c.friction_range)
    if c.push_force > 0:
        env = RandomPushes(env, body=push_body, force=c.push_force, interval=c.push_interval,
                           duration=c.push_duration)
    if c.delay_steps[1] > 0:
        env = ActionDelay(env, delay=tuple(c.delay_steps))
    if c.obs_noise_std > 0:
        env = ObservationNoise(env, std=c.obs_noise_std)
    return env


# ----------------------------------------------------------------------------- normalisation
class ObservationNormalization(gym.ObservationWrapper, RecordConstructorArgs):
    """(obs - mean) / std, clipped, with a running mean and variance (source 001, 7.2).

    While ``update`` is true every observation refines the statistics; ``freeze()`` stops
    that, which is what a deployed policy needs: a real robot's controller must not drift
    with what it happens to see. (The course's agents normalise inside themselves, see
    ``course_lib.agents.normalizers``; this wrapper is for any other learner or a controller.)
    """

    def __init__(self, env, clip: float = 10.0, update: bool = True):
        RecordConstructorArgs.__init__(self, clip=clip, update=update)
        super().__init__(env)
        if not isinstance(env.observation_space, spaces.Box):
            raise ValueError(f"ObservationNormalization needs a Box observation space, got {env.observation_space}")
        if not clip > 0:
            raise ValueError(f"clip must be positive, got {clip}")
        from course_lib.agents.normalizers import RunningMeanStd

        self.rms = RunningMeanStd(env.observation_space.shape, clip=clip)
        self.update = update
        self.observation_space = spaces.Box(-clip, clip, env.observation_space.shape, np.float32)

    def freeze(self) -> None:
        self.update = False

    def observation(self, observation):
        obs = np.asarray(observation, dtype=np.float64)
        if self.update:
            self.rms.update(obs[None])
        return self.rms.normalize(obs)


# ----------------------------------------------------------------------------- curriculum
@dataclass(frozen=True)
class CurriculumStage:
    """One phase of a trajectory curriculum.

    ``speed``: the target's mean speed in m/s; 0 holds the start point, ``None`` plays the
    trajectory at its own speed. ``obs_noise_std``: sensor noise in observation units.
    """

    name: str
    speed: float | None
    obs_noise_std: float = 0.0


# The source's three phases (001, section 7.4): "Point stabilization", "Slow trajectory ...
# at low speed (0.01 m/s)", "Full speed + noise ... disturbances and observation noise".
STEWART_STAGES = (CurriculumStage("hold", 0.0),
                  CurriculumStage("slow", 0.01),  # source 7.4: 0.01 m/s
                  CurriculumStage("full", None, obs_noise_std=0.05))  # noise: course's choice (0.5 mm of error)


class TrajectoryCurriculum(gym.Wrapper, RecordConstructorArgs):
    """Stage the Stewart platform's target trajectory from easy to hard.

    After the env draws an episode's trajectory, this wrapper re-times it: stage "hold"
    freezes the target at its start, "slow" stretches time so that the target moves at
    ``speed`` m/s on average (never faster than the original), "full" keeps it and adds
    sensor noise. With ``promote_below`` (m), the stage advances by itself once the RMS
    position error of the last ``window`` episodes averages below it; ``set_stage`` and
    ``set_curriculum_progress`` set it by hand. ``info["curriculum_stage"]`` names the stage.
    """

    def __init__(self, env, stages=STEWART_STAGES, stage: int = 0, promote_below: float | None = 0.005,
                 window: int = 10):
        RecordConstructorArgs.__init__(self, stages=stages, stage=stage, promote_below=promote_below, window=window)
        super().__init__(env)
        base = env.unwrapped
        if not hasattr(base, "targets") or not hasattr(base, "config") or not hasattr(base.config, "dt"):
            raise ValueError(f"TrajectoryCurriculum needs a target-tracking env like Stewart-v0, got {type(base).__name__}")
        if len(stages) == 0:
            raise ValueError("TrajectoryCurriculum needs at least one stage")
        if window < 1:
            raise ValueError(f"window must be at least 1, got {window}")
        self.stages = tuple(stages)
        self.promote_below, self.window = promote_below, window
        self.set_stage(stage)

    def set_stage(self, stage: int) -> None:
        if not 0 <= stage < len(self.stages):
            raise ValueError(f"stage must be in 0..{len(self.stages) - 1}, got {stage}")
        self.stage = int(stage)
        self._errors = deque(maxlen=self.window)

    def set_curriculum_progress(self, progress: float) -> None:
        """Progress in [0, 1] -> stage: the stages share the range equally."""
        if not 0.0 <= progress <= 1.0:
            raise ValueError(f"curriculum progress must be in [0, 1], got {progress}")
        self.set_stage(min(int(progress * len(self.stages)), len(self.stages) - 1))

    def _retime(self) -> None:
        base, stage = self.env.unwrapped, self.stages[self.stage]
        targets = base.targets
        if stage.speed is None:
            return
        if stage.speed == 0.0:
            targets[:] = targets[0]
            return
        steps = np.linalg.norm(np.diff(targets[:, :3], axis=0), axis=1)
        own_speed = steps.mean() / base.config.dt
        if own_speed <= stage.speed:
            return
        # Sample the same path at a slower clock: step t of the episode shows time t * factor.
        t = np.arange(len(targets)) * (stage.speed / own_speed)
        index = np.arange(len(targets))
        targets[:] = np.stack([np.interp(t, index, targets[:, k]) for k in range(targets.shape[1])], axis=1)

    def _noisy(self, obs):
        std = self.stages[self.stage].obs_noise_std
        if std == 0.0:
            return obs
        noise = self.env.unwrapped.np_random.normal(size=np.shape(obs)) * std
        return (obs + noise).astype(self.observation_space.dtype)

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._sq_error, self._steps = 0.0, 0
        self._retime()  # step 0's target is unchanged, so the first observation stays valid
        return self._noisy(obs), dict(info, curriculum_stage=self.stages[self.stage].name)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        info = dict(info, curriculum_stage=self.stages[self.stage].name)
        self._sq_error += info["position_error"] ** 2
        self._steps += 1
        if terminated or truncated:
            # A fall counts as a failure whatever its error so far.
            self._errors.append(np.inf if terminated else float(np.sqrt(self._sq_error / self._steps)))
            if (self.promote_below is not None and len(self._errors) == self.window
                    and np.mean(self._errors) < self.promote_below and self.stage < len(self.stages) - 1):
                self.set_stage(self.stage + 1)
        return self._noisy(obs), reward, terminated, truncated, info


class ProgressCurriculum(gym.Wrapper, RecordConstructorArgs):
    """At every reset, set the curriculum to ``min(1, steps played / steps)`` through the
    ``set_curriculum_progress`` of the wrapped env (or of a curriculum wrapper inside it).

    Each env copy counts its own steps: with ``num_envs`` copies, pass ``steps = total / num_envs``.
    A resumed training run sets the count back with :meth:`resume_at` (``experiments.train`` does).
    """

    def __init__(self, env, steps: int):
        RecordConstructorArgs.__init__(self, steps=steps)
        super().__init__(env)
        if not steps >= 1:
            raise ValueError(f"steps must be at least 1, got {steps}")
        try:
            self._setter = env.get_wrapper_attr("set_curriculum_progress")
        except AttributeError:
            raise ValueError(f"ProgressCurriculum needs an env with set_curriculum_progress, got {env}") from None
        self.steps, self.played = int(steps), 0

    @property
    def progress(self) -> float:
        return min(1.0, self.played / self.steps)

    def resume_at(self, played: int) -> None:
        """Continue the curriculum from ``played`` steps of this env copy (a resumed run)."""
        if played < 0:
            raise ValueError(f"played must be >= 0, got {played}")
        self.played = int(played)

    def reset(self, **kwargs):
        self._setter(self.progress)
        obs, info = self.env.reset(**kwargs)
        return obs, dict(info, curriculum_progress=self.progress)

    def step(self, action):
        self.played += 1
        return self.env.step(action)


class GaitClock(gym.Wrapper, RecordConstructorArgs):
    """A clock that tells a biped when to step (periodic reward composition, Siekmann et al., 2021).

    The phase runs ``phi = (t / period_s) mod 1`` from 0 at reset; ``(sin 2 pi phi, cos 2 pi phi)``
    is appended to the observation. In the first half of the cycle the left foot should swing
    and the right foot stand, in the second half the other way round. The gait reward scores
    each foot: a swinging foot should carry no weight, ``exp(-F / (W force_sigma))`` (W the
    robot's weight), and a standing foot should not slide, ``exp(-|v_xy| / speed_sigma)``; their
    mean, times ``weight``, is added to the env's reward (``info["gait_reward"]``).

    Why: a robot that stands still keeps both feet loaded, so the swinging foot's term stays low;
    shifting the weight onto the standing foot is already rewarded, then lifting the other,
    then stepping. The path from standing to stepping is paid all along, which a forward
    velocity term alone does not do (chapter 09). Needs an env whose ``info`` has
    ``foot_forces`` (N) and ``foot_speeds`` (m/s), left first, and a ``weight`` (N) and ``dt``.

    ``reference`` (e.g. ``dict(lift=0.3, sweep=0.15)``): also play a stepping gait under the
    policy (the humanoid's ``stepping_offsets`` at the clock's phase, set as its
    ``reference_offset``), so the policy's action is a correction on top of a gait, not the
    whole gait (a "trajectory generator" as in Iscen et al., 2018). The humanoid's pose term
    then rewards staying near the gait's pose instead of the standing pose.
    """

    def __init__(self, env, period_s: float = 0.8, weight: float = 0.5, force_sigma: float = 0.2,
                 speed_sigma: float = 0.3, reference: dict | None = None):
        RecordConstructorArgs.__init__(self, period_s=period_s, weight=weight, force_sigma=force_sigma,
                                       speed_sigma=speed_sigma, reference=reference)
        super().__init__(env)
        base = env.unwrapped
        if reference is not None and not hasattr(base, "stepping_offsets"):
            raise ValueError(f"GaitClock(reference=...) needs an env with stepping_offsets, got {type(base).__name__}")
        self.reference = None if reference is None else dict(reference)
        if not (hasattr(base, "weight") and hasattr(base, "dt")):
            raise ValueError(f"GaitClock needs a legged env with .weight (N) and .dt (s), got {type(base).__name__}")
        if not (period_s > 0 and weight >= 0 and force_sigma > 0 and speed_sigma > 0):
            raise ValueError("GaitClock needs period_s > 0, weight >= 0, force_sigma > 0 and speed_sigma > 0")
        self.period_s, self.weight = float(period_s), float(weight)
        self.force_sigma, self.speed_sigma = float(force_sigma), float(speed_sigma)
        box = env.observation_space
        self.observation_space = spaces.Box(np.append(box.low, [-1.0, -1.0]).astype(box.dtype),
                                            np.append(box.high, [1.0, 1.0]).astype(box.dtype), dtype=box.dtype)
        self.steps = 0

    @property
    def phase(self) -> float:
        return (self.steps * self.env.unwrapped.dt / self.period_s) % 1.0

    def _clock(self, obs):
        angle = 2.0 * np.pi * self.phase
        return np.append(obs, [np.sin(angle), np.cos(angle)]).astype(self.observation_space.dtype)

    def gait_reward(self, foot_forces, foot_speeds, phase: float) -> float:
        """Mean over the feet of the swing or stance score (left swings in the first half)."""
        swinging = (phase < 0.5, phase >= 0.5)
        weight = self.env.unwrapped.weight
        scores = [np.exp(-force / (weight * self.force_sigma)) if swing else np.exp(-speed / self.speed_sigma)
                  for force, speed, swing in zip(foot_forces, foot_speeds, swinging)]
        return float(np.mean(scores))

    def _set_reference(self) -> None:
        if self.reference is not None:
            base = self.env.unwrapped
            base.reference_offset = base.stepping_offsets(self.phase, **self.reference)

    def reset(self, **kwargs):
        self.steps = 0
        obs, info = self.env.reset(**kwargs)
        self._set_reference()
        return self._clock(obs), info

    def step(self, action):
        phase = self.phase  # the half of the cycle this action is meant for
        self._set_reference()
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.steps += 1
        gait = 0.0 if terminated else self.gait_reward(info["foot_forces"], info["foot_speeds"], phase)
        return self._clock(obs), reward + self.weight * gait, terminated, truncated, dict(info, gait_reward=gait)


class AssistForce(gym.Wrapper, RecordConstructorArgs):
    """A "virtual assistant" (Yu, Turk and Liu, 2018): while the robot moves forward slower
    than ``env.unwrapped.command``, push ``body`` forward with ``gain * (command - v)``
    newtons, at most ``force``; the push is scaled by ``1 - progress / fade`` and gone once the
    curriculum progress reaches ``fade``.

    Why: a standing robot that must learn to walk from its own exploration noise rarely finds
    a step forward that does not end in a fall, so standing still wins (chapter 09). Pushed,
    it must step to stay up, and the velocity reward pays from the first episode; as the hand
    withdraws, the policy takes over the propulsion. Progress comes from
    ``set_curriculum_progress`` (``ProgressCurriculum``), which is passed on to the wrapped env.
    It owns the forward component of ``body``'s applied force: do not combine it with other
    pushes on the same body (the humanoid's own ``push_*`` settings or ``RandomPushes``).
    """

    def __init__(self, env, body: str = "torso", force: float = 50.0, gain: float = 200.0, fade: float = 0.7):
        RecordConstructorArgs.__init__(self, body=body, force=force, gain=gain, fade=fade)
        super().__init__(env)
        model, _ = _mujoco_parts(env, "AssistForce")
        import mujoco

        self.body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
        if self.body < 0:
            raise ValueError(f"AssistForce: the model has no body named {body!r}")
        if not (force >= 0 and gain >= 0 and 0 < fade <= 1):
            raise ValueError(f"AssistForce needs force >= 0, gain >= 0 and 0 < fade <= 1, got {force}, {gain}, {fade}")
        if not hasattr(env.unwrapped, "command"):
            raise ValueError("AssistForce needs an env with a forward-velocity command (env.unwrapped.command)")
        self.force, self.gain, self.fade = float(force), float(gain), float(fade)
        self.scale = 1.0
        try:
            self._inner_progress = env.get_wrapper_attr("set_curriculum_progress")
        except AttributeError:
            self._inner_progress = None

    def set_curriculum_progress(self, progress: float) -> None:
        self.scale = max(0.0, 1.0 - progress / self.fade)
        if self._inner_progress is not None:
            self._inner_progress(progress)

    def step(self, action):
        base = self.env.unwrapped
        _, data = _mujoco_parts(self.env, "AssistForce")
        shortfall = max(0.0, base.command - float(data.qvel[0]))
        push = self.scale * min(self.force, self.gain * shortfall)
        data.xfrc_applied[self.body, 0] = push  # forward (world x); set again before every step
        obs, reward, terminated, truncated, info = self.env.step(action)
        data.xfrc_applied[self.body, 0] = 0.0
        return obs, reward, terminated, truncated, dict(info, assist_force=push)


# ----------------------------------------------------------------------------- safety
class SafetyLayer(gym.Wrapper, RecordConstructorArgs):
    """Guards between the policy and the robot (source 001, section 8: "workspace limits and
    force constraints that override the RL policy when necessary").

    1. **Force limit**: each command is clipped to ``[-max_action, max_action]``.
    2. **Workspace guard**: when ``monitor(env.unwrapped)`` says the robot is near a limit,
       the ``fallback`` controller (anything with ``act(obs)``) drives instead of the
       policy, until the monitor says it is clear again.

    ``info["safety_override"]`` says whether the fallback drove this step and
    ``info["safety_clipped"]`` whether the force limit cut the command; ``overrides`` and
    ``clips`` count them over the episode.
    """

    def __init__(self, env, max_action: float = 1.0, monitor=None, fallback=None):
        RecordConstructorArgs.__init__(self, max_action=max_action)
        super().__init__(env)
        _check_box(env, "SafetyLayer")
        if not max_action > 0:
            raise ValueError(f"max_action must be positive, got {max_action}")
        if (monitor is None) != (fallback is None):
            raise ValueError("SafetyLayer needs both a monitor and a fallback controller, or neither")
        self.max_action, self.monitor, self.fallback = float(max_action), monitor, fallback
        self._obs = None
        self.overrides = self.clips = 0

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._obs, self.overrides, self.clips = obs, 0, 0
        if hasattr(self.fallback, "reset"):
            self.fallback.reset()
        return obs, info

    def step(self, action):
        action = np.asarray(action, dtype=np.float64)
        if action.shape != self.action_space.shape or not np.all(np.isfinite(action)):
            raise ValueError(f"SafetyLayer: action must be finite with shape {self.action_space.shape}, got {action}")
        override = self.monitor is not None and bool(self.monitor(self.env.unwrapped))
        if override:
            action = np.asarray(self.fallback.act(self._obs), dtype=np.float64)
            self.overrides += 1
        elif hasattr(self.fallback, "act"):
            self.fallback.act(self._obs)  # keep a stateful fallback (e.g. a D term) up to date
        limited = np.clip(action, -self.max_action, self.max_action)
        clipped = bool(np.any(limited != action))
        self.clips += clipped
        obs, reward, terminated, truncated, info = self.env.step(limited.astype(self.env.action_space.dtype))
        self._obs = obs
        return obs, reward, terminated, truncated, dict(info, safety_override=override, safety_clipped=clipped)


def stewart_near_limits(margin: float = 0.8, lookahead_s: float = 0.05):
    """A monitor for the Stewart platform: true when the platform, extrapolated
    ``lookahead_s`` ahead at its current velocity, is beyond ``margin`` of the workspace
    radius or the tilt limit, or a leg is beyond ``margin`` of its stroke. (Tilting is
    fast: without the look-ahead the guard wakes too late to catch a tipping platform.)"""
    if not 0 < margin <= 1:
        raise ValueError(f"margin must be in (0, 1], got {margin}")
    if not lookahead_s >= 0:
        raise ValueError(f"lookahead_s must be >= 0, got {lookahead_s}")

    def near(base) -> bool:
        cfg = base.config
        position, rpy = base.platform_pose()
        # Body-frame angular velocity ~ rpy rates for the small angles the workspace allows.
        position = position + lookahead_s * base.data.qvel[0:3]
        rpy = rpy + lookahead_s * base.data.qvel[3:6]
        stroke = base.leg_lengths() - base.home_lengths  # each leg's travel from home
        stroke_limit = cfg.leg_stroke / 2 - cfg.stroke_margin  # where the env ends the episode
        return bool(np.linalg.norm(position) > margin * cfg.workspace_radius
                    or np.abs(rpy).max() > margin * cfg.max_angle
                    or np.abs(stroke).max() > margin * stroke_limit)

    return near


def stewart_safety_layer(env, max_force: float = 0.8, margin: float = 0.8, lookahead_s: float = 0.05) -> SafetyLayer:
    """The Stewart platform behind a safety layer: leg forces capped at ``max_force * F_max``;
    near the workspace limits the IK+PD controller (a well-understood classical loop)
    takes over and tracks the same target until the platform is clear."""
    from course_lib.controllers.ik_pd import IKPDController

    return SafetyLayer(env, max_action=max_force, monitor=stewart_near_limits(margin, lookahead_s),
                       fallback=IKPDController(env))
