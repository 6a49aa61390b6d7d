"""A trained policy on its own: ``policy = course_lib.load_policy("run.pt")``.

``policy.act(obs, deterministic=True)`` takes one observation (or a batch) exactly as the
environment gives it and returns an action the environment accepts: the observation is
normalised with the statistics frozen at save time, the network acts in its normalised
action space, and the action is mapped back to the environment's (Box bounds, or the
Discrete space's ``start``). Controllers in ``course_lib.controllers`` have the same
``act``, so ``course_lib.evaluate`` treats both alike.
"""

from __future__ import annotations

import os
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from course_lib.agents.checkpoint import (
    check_compatible,
    check_finite,
    flat_dim,
    read_checkpoint,
    space_from_dict,
    space_to_dict,
)
from course_lib.agents.normalizers import RunningMeanStd
from course_lib.agents.registry import agent_for_checkpoint


class ActionMap:
    """Normalised policy actions -> environment actions.

    Box with finite bounds: [-1, 1] maps linearly onto [low, high] (so a non-symmetric box
    such as [0, 1]^3 works); unbounded Box: passed through; Discrete: index + ``start``;
    MultiDiscrete (one choice per branch, e.g. per joint): indices + ``start``.
    """

    def __init__(self, space: gym.Space):
        self.space = space
        self.discrete = isinstance(space, gym.spaces.Discrete)
        self.branched = isinstance(space, gym.spaces.MultiDiscrete)
        if not (self.discrete or self.branched):
            self.bounded = bool(np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high)))
            self.low, self.high = space.low.astype(np.float64), space.high.astype(np.float64)

    def __call__(self, a: np.ndarray) -> np.ndarray:
        if self.discrete:
            return a.astype(np.int64) + int(self.space.start)
        if self.branched:
            return a.astype(np.int64) + self.space.start.astype(np.int64)
        if self.bounded:
            a = self.low + 0.5 * (np.clip(a, -1.0, 1.0) + 1.0) * (self.high - self.low)
        return a.astype(self.space.dtype)


class Policy:
    """An acting network with its observation normaliser and action map."""

    def __init__(
        self,
        actor: torch.nn.Module,
        observation_space: gym.Space,
        action_space: gym.Space,
        obs_rms: RunningMeanStd | None = None,
        metadata: dict | None = None,
        seed: int = 0,
    ):
        self.actor, self.obs_rms = actor, obs_rms
        self.observation_space, self.action_space = observation_space, action_space
        self.action_map = ActionMap(action_space)
        self.metadata = metadata or {}
        # the actor's device (an agent's live policy may sit on a GPU; a loaded one is on the CPU)
        self.device = next(actor.parameters()).device
        self.generator = torch.Generator(self.device).manual_seed(seed)

    def act(self, obs: np.ndarray, deterministic: bool = True) -> Any:
        obs = np.asarray(obs, dtype=np.float32)
        shape = self.observation_space.shape
        single = obs.shape == shape
        if not single and obs.shape[1:] != shape:
            raise ValueError(f"observation has shape {obs.shape}; expected {shape} or (batch, *{shape})")
        if not np.all(np.isfinite(obs)):
            raise ValueError("observation contains NaN or infinity")
        batch = obs[None] if single else obs
        if self.obs_rms is not None:
            batch = self.obs_rms.normalize(batch)
        with torch.inference_mode():
            a = self.actor.act(torch.from_numpy(batch).to(self.device), deterministic, self.generator).cpu().numpy()
        a = self.action_map(a)
        if single:
            return int(a[0]) if self.action_map.discrete else a[0]
        return a

    __call__ = act

    @property
    def env_id(self) -> str | None:
        return self.metadata.get("env_id")

    @property
    def wrappers(self) -> list[dict] | None:
        """The wrapper stack it was trained with, innermost first (None: not recorded)."""
        return self.metadata.get("wrappers")

    def make_env(self, interface_only: bool = False, **env_kwargs: Any) -> gym.Env:
        """The env this policy was trained in: its env id and settings (``env_kwargs`` override
        them) under its wrapper stack; ``interface_only``: only the wrappers that change the
        observation or action space (no reward shaping, curricula or perturbations)."""
        from course_lib.envs.wrappers.stack import build_env

        if self.wrappers is None or self.metadata.get("env_kwargs") is None or self.env_id is None:
            raise ValueError(
                f"{self!r} does not know its wrappers or env settings (its file was saved before "
                "checkpoints recorded them); build its env by hand, e.g. with its experiment's make_env()"
            )
        return build_env(self.env_id, self.metadata["env_kwargs"], self.wrappers, interface_only, **env_kwargs)

    def check_env(self, env: gym.Env) -> None:
        """Refuse an env whose observation or action space is not this policy's, saying which of
        its training wrappers the env lacks."""
        spec = getattr(env, "spec", None)
        data = {
            "observation_space": space_to_dict(self.observation_space),
            "action_space": space_to_dict(self.action_space),
            "env_id": self.env_id,
            "wrappers": self.wrappers,
        }
        check_compatible(
            data,
            env.observation_space,
            env.action_space,
            spec.id if spec is not None else type(env.unwrapped).__name__,
            env=env,
        )

    def __repr__(self) -> str:
        m = self.metadata
        return f"Policy({m.get('algo', '?')} for {m.get('env_id', '?')}, trained {m.get('step', '?')} steps)"


def load_policy(path: str | os.PathLike, env: gym.Env | str | None = None) -> Policy:
    """Load the policy of a checkpoint written by ``agent.save``. With ``env`` (an instance or
    an id), refuse a checkpoint made for other observation or action spaces."""
    data = read_checkpoint(path)
    obs_space, act_space = space_from_dict(data["observation_space"]), space_from_dict(data["action_space"])
    if env is not None:
        if isinstance(env, str) and env == data["env_id"] and data.get("wrappers") is not None:
            from course_lib.envs.wrappers.stack import build_env

            env_obj = build_env(env, data.get("env_kwargs") or {}, data["wrappers"], interface_only=True)
        else:
            env_obj = gym.make(env) if isinstance(env, str) else env
        check_compatible(
            data,
            env_obj.observation_space,
            env_obj.action_space,
            getattr(env_obj.spec, "id", type(env_obj).__name__),
            path,
            env=env_obj,
        )
        if isinstance(env, str):
            env_obj.close()
    check_finite(data["actor"], path, "actor")
    if data.get("obs_rms") is not None:
        check_finite(data["obs_rms"], path, "obs_rms")
    cls = agent_for_checkpoint(data["algo"])  # the agent class that knows how to rebuild its actor
    config = cls.Config.from_dict(data["config"])
    actor = cls.make_actor(config, obs_space, act_space)
    actor.load_state_dict(data["actor"])
    actor.eval()
    obs_rms = None
    if data.get("obs_rms") is not None:
        obs_rms = RunningMeanStd((flat_dim(obs_space),))
        obs_rms.load_state_dict(data["obs_rms"])
    meta = {k: data[k] for k in ("algo", "env_id", "step", "versions", "saved_at")}
    meta.update(env_kwargs=data.get("env_kwargs"), wrappers=data.get("wrappers"), path=os.fspath(path))
    return Policy(actor, obs_space, act_space, obs_rms, meta, seed=config.seed)
