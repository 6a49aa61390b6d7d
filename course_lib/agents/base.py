"""The plumbing every agent shares, so that each algorithm module holds only the algorithm.

``Agent`` owns:

- the environments: an env id, instance or factory becomes a ``gymnasium.vector.SyncVectorEnv``
  of ``config.num_envs`` copies (same-step autoreset: the true final observation of an
  episode is kept, so a time-limit cut can be bootstrapped);
- seeding: one ``numpy`` and one ``torch`` generator per agent, seeded from ``config.seed``,
  and the networks initialised under that seed, so the same seed gives the same log;
- the device (``config.device``): networks, sampled batches and updates live there, the
  environments and their numpy arrays on the CPU; checkpoints are always written on the CPU;
- episode bookkeeping (return, length, success from ``info``) into a ``TrainingLog``;
- the outer training loop ``learn``: a ``tqdm.auto`` progress bar with the recent return, the
  user's callback, periodic atomic checkpoints, resuming, and the NaN guard;
- ``save`` / ``load`` / ``act`` / ``policy``.

An algorithm subclass provides ``build`` (networks and optimisers), ``iteration`` (collect
some experience and learn from it), ``make_actor`` (the acting network, for
``load_policy``) and, for off-policy agents, ``explore`` and ``update``.
"""

from __future__ import annotations

import dataclasses
import os
import types
import typing
from collections import defaultdict
from collections.abc import Callable
from typing import Any, Self

import gymnasium as gym
import numpy as np
import torch
from tqdm.auto import tqdm

from course_lib.agents.buffers import NStepReturns, ReplayBuffer
from course_lib.agents.checkpoint import (
    FORMAT,
    check_compatible,
    check_finite,
    flat_dim,
    now,
    read_checkpoint,
    space_to_dict,
    versions,
    write_checkpoint,
)
from course_lib.agents.logs import TrainingLog
from course_lib.agents.normalizers import RunningMeanStd
from course_lib.agents.policy import ActionMap, Policy
from course_lib.envs.wrappers.stack import env_settings, wrapper_stack
from course_lib.seeds import check_seed


class TrainingDiverged(FloatingPointError):
    """A loss or a parameter became NaN or infinite; the message names the step and the quantity."""


# ----------------------------------------------------------------------------- configs
def check_field_types(config: Any) -> None:
    """Check every field of a config dataclass against its annotation, one rule for all configs:
    ``int`` takes Python or numpy integers (not bools, not 2.5), ``float`` any real number, ``bool``
    only True/False, ``tuple[int, ...]`` a tuple or list of such, ``X | None`` also None. Numpy
    scalars and lists are stored back as plain Python values (so the config saves as JSON).
    Raises a ValueError naming the field, its value and the type it needs."""
    hints = typing.get_type_hints(type(config))
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        ok, clean = _conform(value, hints[f.name])
        if not ok:
            raise ValueError(
                f"{type(config).__name__}.{f.name} = {value!r} is invalid: it must be {_describe(hints[f.name])}"
            )
        setattr(config, f.name, clean)


def _conform(value, hint) -> tuple[bool, object]:
    """(does ``value`` fit the annotation ``hint``, the value as stored)."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None:
            return type(None) in args, None
        for arg in args:
            ok, clean = _conform(value, arg)
            if arg is not type(None) and ok:
                return True, clean
        return False, value
    if origin is tuple:
        if not isinstance(value, (tuple, list)) or (args[-1] is not Ellipsis and len(value) != len(args)):
            return False, value
        kinds = [args[0]] * len(value) if args[-1] is Ellipsis else list(args)
        items = [_conform(v, a) for v, a in zip(value, kinds, strict=True)]
        return all(ok for ok, _ in items), tuple(clean for _, clean in items)
    if hint is bool:
        return isinstance(value, (bool, np.bool_)), bool(value) if isinstance(value, (bool, np.bool_)) else value
    if isinstance(value, (bool, np.bool_)):
        return hint is object, value  # True is an int to Python, never a number of steps here
    if hint is int:
        return isinstance(value, (int, np.integer)), int(value) if isinstance(value, (int, np.integer)) else value
    if hint is float:
        real = isinstance(value, (int, float, np.integer, np.floating))
        return real, float(value) if real else value
    if hint is str:
        return isinstance(value, str), value
    if isinstance(hint, type):
        return isinstance(value, hint), value
    return True, value  # an annotation the rule does not know: not checked


def _describe(hint) -> str:
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        return " or ".join("None" if a is type(None) else _describe(a) for a in args)
    if origin is tuple:
        if args[-1] is Ellipsis:
            return f"a tuple of {_describe(args[0]).split(' ', 1)[1]}s"
        return f"a tuple of {len(args)} ({', '.join(_describe(a) for a in args)})"
    return {int: "an integer", float: "a number", bool: "True or False", str: "a string"}.get(
        hint, f"a {getattr(hint, '__name__', hint)}"
    )


DEVICES = ("cpu", "cuda", "auto")


def resolve_device(config: AgentConfig, supported: bool = True) -> torch.device:
    """The torch device of ``config.device``: "auto" is cuda when torch sees a GPU (and the agent
    can use one, ``supported``), else cpu. Raises a ValueError naming the field when "cuda" is
    asked for and no GPU is there, or the agent runs on the CPU only."""
    name = type(config).__name__
    if config.device == "cuda" and not supported:
        raise ValueError(f"{name}.device = 'cuda' is invalid: this agent runs on the CPU only; use 'cpu'")
    if config.device == "cuda" and not torch.cuda.is_available():
        raise ValueError(
            f"{name}.device = 'cuda' is invalid: torch sees no CUDA GPU here "
            f"(torch {torch.__version__}); use 'cpu' or 'auto'"
        )
    if config.device == "auto":
        return torch.device("cuda" if supported and torch.cuda.is_available() else "cpu")
    return torch.device(config.device)


def to_cpu(obj: Any) -> Any:
    """A (nested) state dict with every tensor copied to the CPU, so a checkpoint written on a GPU
    loads on any machine."""
    if isinstance(obj, torch.Tensor):
        return obj.detach().cpu()
    if isinstance(obj, dict):
        return {k: to_cpu(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return type(obj)(to_cpu(v) for v in obj)
    return obj


@dataclasses.dataclass
class AgentConfig:
    """Settings every agent has. Algorithm configs extend it."""

    seed: int = 0  # seeds the networks, the exploration noise and the environments
    num_envs: int = 1  # environment copies stepped together (gymnasium.vector.SyncVectorEnv)
    normalize_obs: bool = False  # running mean/std normaliser ([sources: parallel robots], 7.2)
    obs_clip: float = 10.0  # normalised observations are clipped to +-obs_clip (as in sb3 VecNormalize)
    # torch threads while learning (restored afterwards). One is fastest for the small networks
    # of robot control, and much faster on a busy machine; None leaves torch's setting alone.
    torch_threads: int | None = 1
    # where the networks and the updates run: "cpu" (the tested default), "cuda", or "auto" (cuda
    # if torch sees a GPU, else cpu). The environments always step on the CPU. The off-policy
    # agents (DQN, SAC, TD3) run on either; the on-policy ones (PPO, REINFORCE) on the CPU only.
    device: str = "cpu"

    def __post_init__(self):
        self.validate()  # a bad setting fails where it is written, not later in training

    def validate(self) -> None:
        """Raise ValueError naming the first invalid field and what to change (the Agent calls it
        again, in case a field was changed after construction)."""
        check_field_types(self)
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, float) and not np.isfinite(value):
                self._fail(f.name, "must be a finite number")
        try:
            check_seed(self.seed)
        except ValueError as err:
            raise ValueError(f"{type(self).__name__}.seed: {err}") from None
        self._require("num_envs", self.num_envs >= 1, "must be at least 1")
        self._require("obs_clip", self.obs_clip > 0, "must be positive")
        self._require("torch_threads", self.torch_threads is None or self.torch_threads >= 1, "must be None or >= 1")
        self._require("device", self.device in DEVICES, f"must be one of {DEVICES}")

    def _require(self, name: str, ok: bool, what: str) -> None:
        if not ok:
            self._fail(name, what)

    def _fail(self, name, what):
        raise ValueError(f"{type(self).__name__}.{name} = {getattr(self, name)!r} is invalid: it {what}")

    def _positive(self, *names: str) -> None:
        for n in names:
            self._require(n, getattr(self, n) > 0, "must be positive")

    def _probability(self, *names: str) -> None:
        for n in names:
            self._require(n, 0.0 <= getattr(self, n) <= 1.0, "must lie in [0, 1]")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> Self:
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"{cls.__name__} has no fields {sorted(unknown)}")
        values: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}
        return cls(**values)


# ----------------------------------------------------------------------------- envs
def make_vector_env(env: str | gym.Env | Callable[[], gym.Env], num_envs: int) -> tuple[gym.vector.VectorEnv, str]:
    """An env id, instance or zero-argument factory -> (SyncVectorEnv, env id)."""
    env_id: str | None
    if isinstance(env, str):
        name = env
        fns, env_id = [lambda: gym.make(name)] * num_envs, env
    elif isinstance(env, gym.Env):
        instance, spec = env, env.spec
        env_id = spec.id if spec is not None else type(env.unwrapped).__name__
        fns = [lambda: instance]
        if num_envs > 1:
            if spec is None:
                raise ValueError(
                    "num_envs > 1 needs an env id or factory to make copies; this env instance has no spec"
                )
            copy_of = spec
            fns += [lambda: gym.make(copy_of)] * (num_envs - 1)
    elif callable(env):
        fns, env_id = [env] * num_envs, None
    else:
        raise ValueError(f"env must be a gymnasium env id, an env instance or a factory, got {type(env).__name__}")
    envs = gym.vector.SyncVectorEnv(fns, autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
    if env_id is None:
        spec = envs.envs[0].spec
        env_id = spec.id if spec is not None else type(envs.envs[0].unwrapped).__name__
    return envs, env_id


def _success(infos: dict, i: int | np.integer) -> bool | None:
    for key in ("is_success", "success"):
        if key in infos and infos.get("_" + key, np.ones(i + 1, bool))[i]:
            return bool(infos[key][i])
    return None


# ----------------------------------------------------------------------------- the agent
class Agent:
    Config = AgentConfig
    algo = "agent"
    action_spaces: tuple[type, ...] = (gym.spaces.Discrete, gym.spaces.Box)
    wrong_action_space = ""  # what to do instead, for the error message
    supports_device = False  # True: networks and updates may run on a GPU (config.device)

    def __init__(self, env, config: AgentConfig | None = None):
        config = self.Config() if config is None else config
        if not isinstance(config, self.Config):
            raise ValueError(f"{type(self).__name__} needs a {self.Config.__name__}, got {type(config).__name__}")
        config.validate()
        self.config = config
        self.envs, self.env_id = make_vector_env(env, config.num_envs)
        self.num_envs = config.num_envs
        self.observation_space = self.envs.single_observation_space
        self.action_space = self.envs.single_action_space
        self._check_spaces()
        obs_space, act_space = self.observation_space, self.action_space
        assert isinstance(obs_space, gym.spaces.Box)  # _check_spaces refused any other observation space
        self.obs_dim: int = obs_space.shape[0]
        self.discrete = isinstance(act_space, gym.spaces.Discrete)
        self.branched = isinstance(act_space, gym.spaces.MultiDiscrete)  # one choice per branch (DQN)
        self.n_actions = int(act_space.n) if isinstance(act_space, gym.spaces.Discrete) else None
        self.act_dim: int | None = None
        self.action_shape: tuple[int, ...] = ()
        self.action_dtype: type[np.generic] = np.int64
        if isinstance(act_space, (gym.spaces.Box, gym.spaces.MultiDiscrete)):
            self.act_dim = act_space.shape[0]
            self.action_shape, self.action_dtype = (self.act_dim,), np.int64 if self.branched else np.float32
        self.action_map = ActionMap(self.action_space)

        self.device = resolve_device(config, self.supports_device)
        self.rng = np.random.default_rng(config.seed)
        self.generator = torch.Generator(self.device).manual_seed(config.seed)  # all torch sampling, on the device
        self.obs_rms = RunningMeanStd(obs_space.shape, config.obs_clip) if config.normalize_obs else None
        self.step, self.total_steps = 0, 0
        self.log = TrainingLog()
        self._losses: dict[str, list] = defaultdict(list)
        self._ep_return = np.zeros(self.num_envs)
        self._ep_length = np.zeros(self.num_envs, int)
        self.last_success = np.zeros(self.num_envs, bool)  # did each env's last finished episode succeed?
        self._last_checkpoint: tuple[str, int] | None = None
        self.networks: dict[str, torch.nn.Module] = {}
        self.optimizers: dict[str, torch.optim.Optimizer] = {}
        devices = [self.device] if self.device.type == "cuda" else []
        with torch.random.fork_rng(devices):  # seed the initial weights without touching the caller's RNG
            torch.manual_seed(config.seed)
            with self.device:  # new tensors and modules are made on the device
                self.build()
        self.raw_obs = self._check_obs(self.envs.reset(seed=config.seed)[0])
        if self.obs_rms is not None:
            self.obs_rms.update(self.raw_obs)

    def _check_spaces(self) -> None:
        name = type(self).__name__
        obs = self.observation_space
        if not isinstance(obs, gym.spaces.Box) or len(obs.shape) != 1:
            raise ValueError(
                f"{name} needs a flat Box observation space, but {self.env_id!r} has {obs}; "
                "wrap it with gymnasium.wrappers.FlattenObservation"
            )
        act = self.action_space
        if not isinstance(act, self.action_spaces) or (
            isinstance(act, (gym.spaces.Box, gym.spaces.MultiDiscrete)) and len(act.shape) != 1
        ):
            kinds = " or ".join(f"flat {k.__name__}" for k in self.action_spaces)
            raise ValueError(
                f"{name} needs a {kinds} action space, but {self.env_id!r} has {act}. {self.wrong_action_space}"
            )

    # --- to be provided by each algorithm
    def build(self) -> None:
        raise NotImplementedError

    def iteration(self, max_steps: int) -> None:
        raise NotImplementedError

    @classmethod
    def make_actor(cls, config: Any, observation_space: gym.Space, action_space: gym.Space) -> torch.nn.Module:
        raise NotImplementedError

    @property
    def actor(self) -> torch.nn.Module:
        return self.networks["actor"]

    def extra_state(self, include_buffer: bool) -> dict:
        return {}

    def load_extra_state(self, state: dict) -> None:
        pass

    # --- helpers for the algorithms
    def normalize(self, raw_obs: np.ndarray) -> np.ndarray:
        return raw_obs if self.obs_rms is None else self.obs_rms.normalize(raw_obs)

    def obs_tensor(self, raw_obs: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(self.normalize(raw_obs)).to(self.device)

    def record(self, name: str, value: torch.Tensor) -> None:
        """Note a loss (a 0-d tensor); its mean over the iteration goes into the log."""
        self._losses[name].append(value.detach())

    def _check_obs(self, obs) -> np.ndarray:
        obs = np.asarray(obs, np.float32)
        if not np.isfinite(obs).all():  # (the array method: np.all adds a Python wrapper per call)
            raise ValueError(f"env {self.env_id!r} returned a NaN or infinite observation at step {self.step}")
        return obs

    def env_step(self, actions: np.ndarray) -> tuple:
        """Step every env with *normalised* actions. Returns (next raw obs, rewards, terminated,
        truncated, final raw obs) where the final obs is the true next state of an episode
        that just ended (the next obs is already the first of the new episode)."""
        obs, rewards, terminated, truncated, infos = self.envs.step(self.action_map(actions))
        obs, rewards = self._check_obs(obs), rewards.astype(np.float32)
        if not np.isfinite(rewards).all():
            raise ValueError(f"env {self.env_id!r} returned a NaN or infinite reward at step {self.step}")
        self.step += self.num_envs
        self._ep_return += rewards
        self._ep_length += 1
        final = obs
        done = terminated | truncated
        if done.any():
            final = obs.copy()
            final_info = infos.get("final_info", {})
            for i in np.flatnonzero(done):
                final[i] = infos["final_obs"][i]
                success = _success(final_info, i)
                self.last_success[i] = bool(success)
                self.log.add_episode(self.step, self._ep_return[i], self._ep_length[i], success)
                self._ep_return[i], self._ep_length[i] = 0.0, 0
        if self.obs_rms is not None:
            self.obs_rms.update(obs)
        self.raw_obs = obs
        return obs, rewards, terminated, truncated, final

    # --- the training loop
    def learn(
        self,
        total_steps: int,
        callback: Any = None,
        checkpoint: str | os.PathLike | None = None,
        checkpoint_every: int | None = None,
        resume: bool = False,
        progress: bool = True,
    ) -> TrainingLog:
        """Train until the agent has taken ``total_steps`` environment steps in all (a resumed
        agent continues from its step count). Returns the training log.

        - ``callback(agent)`` runs after every iteration; returning ``False`` stops training;
        - ``checkpoint``: a path; the agent saves there every ``checkpoint_every`` steps
          (atomically, with the replay memory) and at the end;
        - ``resume=True``: first load ``checkpoint`` if it exists (same env and config),
          continuing its step count, optimiser state, normaliser and log.
        """
        if isinstance(total_steps, bool) or not isinstance(total_steps, (int, np.integer)) or total_steps < 0:
            raise ValueError(f"total_steps must be a non-negative integer, got {total_steps!r}")
        if checkpoint_every is not None and (checkpoint is None or checkpoint_every <= 0):
            raise ValueError("checkpoint_every needs a checkpoint path and a positive number of steps")
        if resume and checkpoint is not None and os.path.exists(checkpoint):
            self.load_state(checkpoint)
        threads = torch.get_num_threads()
        if self.config.torch_threads is not None:
            torch.set_num_threads(self.config.torch_threads)
        self.total_steps = int(total_steps)
        last_save = self.step
        bar = tqdm(
            total=self.total_steps,
            initial=min(self.step, self.total_steps),
            unit="step",
            desc=type(self).__name__,
            disable=not progress,
            dynamic_ncols=True,
        )
        try:
            while self.step < self.total_steps:
                before = self.step
                self.iteration(self.total_steps - self.step)
                self._end_iteration()
                if checkpoint is not None and checkpoint_every and self.step - last_save >= checkpoint_every:
                    self.save(checkpoint, include_buffer=True)
                    last_save = self.step
                bar.update(min(self.step, self.total_steps) - min(before, self.total_steps))
                bar.set_postfix(recent_return=f"{self.log.recent_return():.1f}", refresh=False)
                if callback is not None and callback(self) is False:
                    break
        finally:
            bar.close()
            torch.set_num_threads(threads)
        if checkpoint is not None:
            self.save(checkpoint, include_buffer=True)
        return self.log

    def _end_iteration(self) -> None:
        """Log the iteration's mean losses, after checking them and every parameter (NaN guard)."""
        means = {k: torch.stack(v).float().mean().item() for k, v in self._losses.items()}
        self._losses.clear()
        where = (
            f"; the last good checkpoint is {self._last_checkpoint[0]!r} (step {self._last_checkpoint[1]})"
            if self._last_checkpoint
            else "; no checkpoint was written yet"
        )
        for name, value in means.items():
            if not np.isfinite(value):
                raise TrainingDiverged(
                    f"{type(self).__name__}: loss {name!r} became {value} at step {self.step}{where}"
                )
        for net_name, net in self.networks.items():
            for p_name, p in net.named_parameters():
                if not torch.isfinite(p).all():
                    raise TrainingDiverged(
                        f"{type(self).__name__}: parameter {net_name}.{p_name} became NaN "
                        f"or infinite at step {self.step}{where}"
                    )
        self.log.add_losses(self.step, means)

    # --- acting, saving, loading
    def policy(self) -> Policy:
        """The current acting network as a ``Policy`` (it shares the live weights and normaliser)."""
        if getattr(self, "_policy", None) is None:
            self._policy = Policy(
                self.actor,
                self.observation_space,
                self.action_space,
                self.obs_rms,
                {"algo": self.algo, "env_id": self.env_id, **self.env_record()},
                self.config.seed,
            )
        self._policy.metadata["step"] = self.step
        return self._policy

    def act(self, obs: np.ndarray, deterministic: bool = False) -> Any:
        """An environment action for one observation (or a batch), as the env gives it."""
        return self.policy().act(obs, deterministic)

    def env_record(self) -> dict:
        """The settings and wrapper stack of the env copies (what ``policy.make_env()`` rebuilds)."""
        env = self.envs.envs[0]
        return {"env_kwargs": env_settings(env)[1], "wrappers": wrapper_stack(env)}

    def save(self, path: str | os.PathLike, include_buffer: bool = False) -> None:
        """Write a checkpoint (atomically). ``include_buffer`` adds the replay memory, for resuming."""
        write_checkpoint(self._checkpoint_data(include_buffer), path)
        self._last_checkpoint = (os.fspath(path), self.step)

    def save_policy(self, path: str | os.PathLike) -> None:
        """Write the policy-only file that ``load_policy`` reads (no optimisers, no replay memory; a
        few hundred kB), e.g. a snapshot along training to choose a kept policy from later."""
        write_checkpoint(self._checkpoint_data(include_buffer=False, resumable=False), path)

    @property
    def last_checkpoint(self) -> tuple[str, int] | None:
        """(path, step) of the last full checkpoint this agent wrote, or None."""
        return self._last_checkpoint

    def _checkpoint_data(self, include_buffer: bool, resumable: bool = True) -> dict:
        return {
            "format": FORMAT,
            "algo": self.algo,
            "env_id": self.env_id,
            "observation_space": space_to_dict(self.observation_space),
            "action_space": space_to_dict(self.action_space),
            "config": self.config.to_dict(),
            "step": self.step,
            "versions": versions(),
            "saved_at": now(),
            **self.env_record(),
            "actor": to_cpu(self.actor.state_dict()),
            "obs_rms": None if self.obs_rms is None else self.obs_rms.state_dict(),
            "log": self.log.to_dict(),
            "state": to_cpu(
                {
                    "networks": {k: m.state_dict() for k, m in self.networks.items()},
                    "optimizers": {k: o.state_dict() for k, o in self.optimizers.items()},
                    "rng": {"numpy": self.rng.bit_generator.state, "torch": self.generator.get_state()},
                    "extra": self.extra_state(include_buffer),
                }
            )
            if resumable
            else None,
        }

    def load_state(self, path: str | os.PathLike) -> None:
        """Restore a checkpoint of this algorithm, env and config into this agent."""
        data = read_checkpoint(path)
        if data["algo"] != self.algo:
            raise ValueError(f"checkpoint {path!r} holds a {data['algo']} agent, not {self.algo}")
        check_compatible(data, self.observation_space, self.action_space, self.env_id, path, env=self.envs.envs[0])
        # The checkpoint's config with today's defaults for fields added since it was written (a run started
        # before a new option existed still resumes, as long as this agent leaves that option at its default).
        mine, theirs = self.config.to_dict(), type(self.config).from_dict(data["config"]).to_dict()
        # The device may differ (a run trained on a GPU resumes on a CPU): only the results' rounding does.
        diff = sorted(k for k in set(mine) | set(theirs) if mine.get(k) != theirs.get(k) and k != "device")
        if diff:
            raise ValueError(
                f"checkpoint {path!r} was trained with a different config (fields {diff}); "
                f"use {type(self).__name__}.load({os.fspath(path)!r}) to take its config"
            )
        state = data["state"]
        if state is None:
            raise ValueError(
                f"{os.fspath(path)!r} is a policy-only export (no optimiser or replay state) and "
                "cannot be resumed; resume from the run's full checkpoint (run.pt), or act with load_policy"
            )
        check_finite(state["networks"], path, "networks")
        if data.get("obs_rms") is not None:
            check_finite(data["obs_rms"], path, "obs_rms")
        for k, m in self.networks.items():
            m.load_state_dict(state["networks"][k])
        for k, o in self.optimizers.items():
            o.load_state_dict(state["optimizers"][k])
        self.rng.bit_generator.state = state["rng"]["numpy"]
        if theirs["device"] == mine["device"]:
            self.generator.set_state(state["rng"]["torch"])
        # else: a CPU and a CUDA generator have different states; this run continues from the
        # generator seeded by config.seed on its own device (its noise stream differs from the saved run's)
        if self.obs_rms is not None:
            self.obs_rms.load_state_dict(data["obs_rms"])  # in place: a cached Policy sees it
        self.load_extra_state(state["extra"])
        self.log = TrainingLog.from_dict(data["log"])
        self.step = int(data["step"])
        self._last_checkpoint = (os.fspath(path), self.step)

    @classmethod
    def load(cls, path: str | os.PathLike, env: gym.Env | None = None, device: str | None = None) -> Self:
        """An agent rebuilt from a checkpoint, with its config, on ``env`` (default: its env id);
        ``device`` (e.g. "cpu" for a run trained on a GPU) replaces the config's device."""
        data = read_checkpoint(path)
        if data["algo"] != cls.algo:
            raise ValueError(f"checkpoint {path!r} holds a {data['algo']} agent; load it with {data['algo']}.load")
        config = cls.Config.from_dict(data["config"])
        if device is not None:
            config.device = device
        agent = cls(data["env_id"] if env is None else env, config)
        agent.load_state(path)
        return agent

    def close(self) -> None:
        self.envs.close()


# ----------------------------------------------------------------------------- off-policy loop
@dataclasses.dataclass
class OffPolicyConfig(AgentConfig):
    """Settings of the replay loop shared by DQN, SAC and TD3."""

    buffer_size: int = 1_000_000  # transitions kept in the replay memory
    batch_size: int = 256  # transitions per gradient step
    learning_starts: int = 100  # steps of pure exploration before the first update
    train_freq: int = 1  # update every train_freq (vector) env steps ...
    gradient_steps: int = 1  # ... with this many gradient steps
    gamma: float = 0.99  # discount factor
    n_step: int = 1  # rewards summed before bootstrapping (NStepReturns); 1: the one-step target

    def validate(self) -> None:
        super().validate()
        self._positive("buffer_size", "batch_size", "train_freq", "gradient_steps", "n_step")
        self._require(
            "batch_size",
            self.batch_size <= self.buffer_size,
            f"must not exceed buffer_size = {self.buffer_size} (a batch is drawn from the replay memory)",
        )
        self._require("learning_starts", self.learning_starts >= 0, "must be >= 0")
        self._require("gamma", 0.0 <= self.gamma <= 1.0, "must lie in [0, 1]")


class OffPolicyAgent(Agent):
    """Act, store the transition, and every ``train_freq`` steps take ``gradient_steps`` updates."""

    Config = OffPolicyConfig
    config: OffPolicyConfig
    chunk_steps = 1000  # env steps per iteration (progress bar, callback, NaN guard, checkpoints)
    supports_device = True

    def build_replay(self) -> None:
        c = self.config
        self.replay = ReplayBuffer(
            c.buffer_size, self.observation_space.shape, self.action_shape, self.action_dtype, self.device
        )
        self.one_step_discounts = np.full(self.num_envs, c.gamma, np.float32)
        self.n_step_returns = NStepReturns(c.n_step, c.gamma, self.num_envs) if c.n_step > 1 else None

    def explore(self, raw_obs: np.ndarray) -> np.ndarray:
        """Normalised actions to take while training. For a continuous actor (SAC, TD3):
        uniform random actions until ``learning_starts``, then the actor's exploring action
        (its sample, or its output plus noise). DQN overrides this with epsilon-greedy."""
        if self.step < self.config.learning_starts:
            return self.rng.uniform(-1.0, 1.0, (self.num_envs, flat_dim(self.action_space))).astype("float32")
        with torch.inference_mode():  # acting: no autograd bookkeeping at all (cheaper than no_grad per op)
            return self.actor.act(self.obs_tensor(raw_obs), generator=self.generator).cpu().numpy()

    def update(self) -> None:
        """One gradient step on a replay batch."""
        raise NotImplementedError

    def after_step(self) -> None:
        """Per-step bookkeeping (e.g. a hard target-network copy)."""

    def sample(self) -> Any:
        """A replay batch (obs, actions, rewards, next_obs, terminated, discounts) as tensors: the
        target is ``rewards + discounts * (1 - terminated) * value(next_obs)``, discounts gamma (or
        gamma^k for k-step returns, ``n_step``)."""
        norm = None if self.obs_rms is None else self.obs_rms.normalize
        return self.replay.sample(self.config.batch_size, self.rng, norm)

    def iteration(self, max_steps: int) -> None:
        c = self.config
        for _ in range(max(1, min(max_steps, self.chunk_steps) // self.num_envs)):
            obs = self.raw_obs
            actions = self.explore(obs)
            _, rewards, terminated, truncated, final_obs = self.env_step(actions)
            if self.n_step_returns is None:
                self.replay.add(obs, actions, rewards, final_obs, terminated, self.one_step_discounts)
            else:
                ready = self.n_step_returns.add(obs, actions, rewards, final_obs, terminated, terminated | truncated)
                if ready:
                    self.replay.add(*ready)
            self.after_step()
            if self.step >= c.learning_starts and (self.step // self.num_envs) % c.train_freq == 0:
                for _ in range(c.gradient_steps):
                    self.update()

    def extra_state(self, include_buffer: bool) -> dict:
        return {"replay": self.replay.state_dict()} if include_buffer else {}

    def load_extra_state(self, state: dict) -> None:
        if "replay" in state:
            self.replay.load_state_dict(state["replay"], gamma=self.config.gamma)
