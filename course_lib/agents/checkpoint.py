"""Checkpoint files: what an agent writes with ``save`` and what ``load_policy`` reads.

A checkpoint is a ``torch.save`` of plain data (numbers, strings, lists, dicts, tensors),
so it loads with ``torch.load(weights_only=True)`` and no pickled code runs. It holds:

- ``format``, ``algo``, ``env_id``, ``observation_space``, ``action_space`` (as dicts),
  ``config`` (the agent's config as a dict), ``step``, ``versions``, ``saved_at``;
- ``env_kwargs`` and ``wrappers``: the settings the env was made with and the wrappers put on
  it (:mod:`course_lib.envs.wrappers.stack`), so that ``load_policy(path).make_env()`` builds
  the env the policy knows (files written before these were recorded lack them);
- ``actor``: the acting network's weights, all ``load_policy`` needs with ``obs_rms``;
- ``state``: every network's and optimiser's state, the random generators, the training
  log, and optionally the replay memory, all that ``learn`` needs to resume.

Writes are atomic: the file is written beside the target (``.tmp-<name>-<random>.pt``) and
renamed over it, so a kill during a save leaves the previous checkpoint whole. The next save of
the same target removes such leftovers once they are a minute old (a younger one may be another
process's save in progress). Files are written with the usual permissions (0644 under the
default umask, readable by others), not ``mkstemp``'s private 0600.

Loading refuses a file whose weights or normaliser statistics hold NaN or infinity, naming the
tensor and the file.
"""

from __future__ import annotations

import datetime as _dt
import glob
import math
import os
import platform
import tempfile
import time

import gymnasium as gym
import numpy as np
import torch

FORMAT = "course_lib.agents/1"
STALE_TEMP_S = 60.0  # a temporary file of a save this much older than now was left by a killed save


def space_to_dict(space: gym.Space) -> dict:
    if isinstance(space, gym.spaces.Discrete):
        return {"type": "Discrete", "n": int(space.n), "start": int(space.start)}
    if isinstance(space, gym.spaces.MultiDiscrete) and len(space.shape) == 1:
        return {"type": "MultiDiscrete", "nvec": space.nvec.tolist(), "start": space.start.tolist()}
    if isinstance(space, gym.spaces.Box):
        return {
            "type": "Box",
            "shape": list(space.shape),
            "dtype": str(space.dtype),
            "low": space.low.astype(float).ravel().tolist(),
            "high": space.high.astype(float).ravel().tolist(),
        }
    raise ValueError(
        f"cannot store a {type(space).__name__} space in a checkpoint; only Box, Discrete and flat MultiDiscrete"
    )


def space_from_dict(d: dict) -> gym.Space:
    if d["type"] == "Discrete":
        return gym.spaces.Discrete(d["n"], start=d["start"])
    if d["type"] == "MultiDiscrete":
        return gym.spaces.MultiDiscrete(d["nvec"], start=d["start"])
    shape, dtype = tuple(d["shape"]), np.dtype(d["dtype"])
    return gym.spaces.Box(
        np.reshape(d["low"], shape).astype(dtype), np.reshape(d["high"], shape).astype(dtype), shape, dtype
    )


def versions() -> dict:
    import course_lib

    return {
        "course_lib": course_lib.__version__,
        "torch": str(torch.__version__),
        "gymnasium": str(gym.__version__),
        "numpy": str(np.__version__),
        "python": platform.python_version(),
    }


def now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def write_checkpoint(data: dict, path: str | os.PathLike) -> None:
    """Write ``data`` to ``path`` atomically (temporary file in the same folder, then rename)."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    remove_stale_temps(path)
    fd, tmp = tempfile.mkstemp(prefix=f".tmp-{os.path.basename(path)}-", suffix=".pt", dir=folder)
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save(data, f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # what open() would have given; mkstemp makes it 0600
        os.replace(tmp, path)  # atomic on POSIX and Windows
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def temp_files(path: str | os.PathLike) -> list[str]:
    """The temporary files a save of ``path`` writes (or a killed save left)."""
    path = os.fspath(path)
    folder, name = os.path.dirname(os.path.abspath(path)), os.path.basename(path)
    return glob.glob(os.path.join(glob.escape(folder), f".tmp-{glob.escape(name)}-*.pt"))


def remove_stale_temps(path: str | os.PathLike, older_than_s: float = STALE_TEMP_S) -> list[str]:
    """Remove the temporary files of ``path`` that killed saves left (last written over
    ``older_than_s`` ago). Returns the removed paths."""
    removed, now_s = [], time.time()
    for tmp in temp_files(path):
        try:
            if now_s - os.path.getmtime(tmp) > older_than_s:
                os.remove(tmp)
                removed.append(tmp)
        except FileNotFoundError:  # another process cleaned it up first
            pass
    return removed


def _umask() -> int:
    mask = os.umask(0)  # the only way to read it is to set it: put it straight back
    os.umask(mask)
    return mask


def check_finite(tensors: dict, path: str | os.PathLike, where: str) -> None:
    """Refuse NaN or infinity anywhere in ``tensors`` (a state dict: tensors, numbers, lists,
    nested dicts), naming the first bad entry ``where.<key>`` and the file."""
    for key, value in tensors.items():
        name = f"{where}.{key}"
        if isinstance(value, dict):
            check_finite(value, path, name)
            continue
        if isinstance(value, torch.Tensor):
            bad = value.is_floating_point() and not bool(torch.isfinite(value).all())
        elif isinstance(value, (float, list, np.ndarray)):
            bad = not bool(np.all(np.isfinite(np.asarray(value, dtype=np.float64))))
        else:
            bad = isinstance(value, (int, np.number)) and not math.isfinite(value)
        if bad:
            raise ValueError(
                f"checkpoint {os.fspath(path)!r} holds NaN or infinite values in {name}; "
                "it cannot be used (the run that wrote it had diverged, or the file was altered)"
            )


def read_checkpoint(path: str | os.PathLike) -> dict:
    """Read and sanity-check a checkpoint; a missing, corrupt or foreign file is a ValueError."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"no checkpoint at {path!r}")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # truncated zip, random bytes, pickled code, ...
        raise ValueError(f"{path!r} is not a readable course_lib checkpoint (corrupt or truncated?): {e}") from e
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        found = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise ValueError(f"{path!r} is not a course_lib agent checkpoint (format {found!r}, expected {FORMAT!r})")
    return data


def flat_dim(space: gym.Space) -> int:
    """The length of a flat (one-axis) space, as agents observe and act through. gymnasium types
    ``Space.shape`` as optional (None for spaces without a fixed shape); such a space is refused here."""
    if space.shape is None or len(space.shape) != 1:
        raise ValueError(f"expected a flat space with one axis, got {space}")
    return space.shape[0]


def check_compatible(
    data: dict,
    observation_space: gym.Space,
    action_space: gym.Space,
    env_id: str,
    path: str | os.PathLike = "",
    env: gym.Env | None = None,
) -> None:
    """Refuse a checkpoint made for spaces other than the given environment's. With ``env`` and a
    checkpoint that records its wrappers, the message says which wrappers the env lacks."""
    for name, space in (("observation", observation_space), ("action", action_space)):
        saved, here = data[f"{name}_space"], space_to_dict(space)
        if saved != here:
            mine, theirs = _short(space_from_dict(saved)), _short(space)
            if mine == theirs:  # same shape and dtype: the bounds differ, show them
                mine, theirs = str(space_from_dict(saved)), str(space)
            where = f"checkpoint {os.fspath(path)!r}" if path else "this policy"
            wrappers = ""
            # the same env id with other wrappers: say which
            if env is not None and data.get("wrappers") is not None and env_id == data["env_id"]:
                from course_lib.envs.wrappers.stack import stack_difference

                wrappers = f": {stack_difference(data['wrappers'], env)}"
            raise ValueError(
                f"{where} was made for env {data['env_id']!r} whose {name} space is "
                f"{mine}, but this env ({env_id!r}) has {name} space {theirs}{wrappers}. "
                "Load it with the environment it was trained on: policy.make_env() builds it, and "
                "course_lib.evaluate(policy, env_id) does so when given the bare env id"
            )


def _short(space: gym.Space) -> str:
    """A space in a few words: ``Box(12,) float32`` or ``Discrete(9)`` (bounds left out)."""
    if isinstance(space, gym.spaces.Box):
        return f"Box{space.shape} {space.dtype}"
    return str(space)
