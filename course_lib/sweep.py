"""Sweeps: one experiment over a grid of seeds x settings, its trials scheduled by Ray.

One idea: expand ``--seeds`` x ``--set`` into trials, and run each trial as the very
``experiments.train`` run that ``python -m course_lib train`` makes, in its own run directory
with periodic checkpoints::

    python -m course_lib sweep --robot mobilenav --algo ppo_sil --seeds 0-4 --set learning_rate=1e-4,3e-4

or from Python (a notebook, a benchmark)::

    from course_lib import experiments, sweep
    result = sweep.run(experiments.get("mobilenav", "ppo"), seeds=[0, 1, 2], settings={"learning_rate": [1e-4, 3e-4]})
    exp = experiments.get("mobilenav", "ppo")                # env settings too: the reward's threshold tau
    result = sweep.run(exp, seeds=[0, 1], settings=sweep.parse_settings(exp, ["env.tau=0.1,0.3"]))
    result = sweep.load("runs/sweeps/mobilenav_ppo")          # what the sweep wrote, read back

- ``--set`` names a field of the agent's config (``learning_rate``, nested ``sil.updates_per_rollout``)
  or, written ``env.<field>``, of the env's config dataclass (``env.tau`` is ``MobileNavConfig.tau``),
  which the trial applies to a copy of the experiment's ``env_kwargs``. Keys and values are checked
  before any trial starts.
- Trial ``<settings>-seed<k>`` trains in ``runs/sweeps/<sweep name>/<trial name>/`` (``run.pt``,
  ``policy.pt``, ``policy.json`` as ``train`` writes them, and the sweep's ``trial.json``).
- Running the same sweep again skips the finished trials and resumes the interrupted ones from
  their last periodic checkpoint (``resume=True``).
- Ray schedules the trials as plain tasks of ``cpus_per_trial`` CPUs each: on a local instance
  sized to the machine by default, on a lab's cluster with ``address="auto"`` (run on its head
  node) or ``"ray://HOST:10001"``. Without Ray installed (``pip install -e ".[cluster]"``) the
  trials run one after another in this process, and the sweep says so.
- Every trial pins torch to the threads it was given, so parallel trials do not oversubscribe.
- One result file, ``<sweep dir>/sweep.json``: every trial's record and, per setting group, the
  mean, standard deviation and 95 % t-interval over seeds of each numeric metric (:func:`load`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import itertools
import json
import math
import os
import platform
import re
import sys
import time
import types
import typing
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from course_lib.records import machine, write_json

if TYPE_CHECKING:
    import argparse

    from course_lib.experiments import Experiment

RESULT_FILE = "sweep.json"
TRIAL_FILE = "trial.json"
NOT_METRICS = {"seed", "requested_steps"}  # numeric record fields that are not outcomes
ENV_PREFIX = "env."  # --set env.tau=0.1,0.3: a field of the env's config, applied to the experiment's env_kwargs


class SweepError(ValueError):
    """A sweep asked for something that cannot run (bad --set key or value, bad seeds, ...): one line."""


# ----------------------------------------------------------------------------- the grid
def parse_seeds(text: str) -> list[int]:
    """``"0-4"`` -> [0, 1, 2, 3, 4]; ``"0,2,7"`` and ``"0-2,7"`` too."""
    seeds: list[int] = []
    for part in str(text).split(","):
        match = re.fullmatch(r"\s*(\d+)\s*(?:-\s*(\d+)\s*)?", part)
        if not match:
            raise SweepError(f"bad --seeds {text!r}: use a range like 0-4 or a list like 0,2,7")
        lo, hi = int(match[1]), int(match[2] or match[1])
        seeds.extend(range(lo, hi + 1))
    if not seeds or len(set(seeds)) != len(seeds):
        raise SweepError(f"bad --seeds {text!r}: it must name each seed once (got {seeds})")
    return seeds


def _field_types(config) -> dict[str, object]:
    return typing.get_type_hints(type(config))


def _parse_value(text: str, kind, key: str):
    """``text`` as the config field's type: int, float, bool, str, tuples written ``64x64``, or None."""
    args = typing.get_args(kind)
    if typing.get_origin(kind) in (typing.Union, types.UnionType):
        if text.lower() == "none" and type(None) in args:
            return None
        options = [a for a in args if a is not type(None)]
        for option in options:
            try:
                return _parse_value(text, option, key)
            except SweepError:
                continue
        raise SweepError(f"--set {key}={text}: expected {_type_name(kind)}")
    if typing.get_origin(kind) is tuple:
        parts = text.split("x")
        element = args[0] if args else str
        if len(args) > 1 and args[1] is not Ellipsis and len(parts) != len(args):
            raise SweepError(
                f"--set {key}={text}: expected {len(args)} values joined by 'x', e.g. " + "x".join(["1"] * len(args))
            )
        return tuple(_parse_value(p, element, key) for p in parts)
    try:
        if kind is bool:
            if text.lower() not in ("true", "false", "1", "0", "yes", "no"):
                raise ValueError
            return text.lower() in ("true", "1", "yes")
        if kind is int:
            value = float(text)  # 1e5 is an int too
            if value != int(value):
                raise ValueError
            return int(value)
        if kind is float:
            return float(text)
        if kind is str:
            return text
    except ValueError:
        raise SweepError(f"--set {key}={text}: expected {_type_name(kind)}") from None
    raise SweepError(f"--set {key}: a {_type_name(kind)} field cannot be set from the command line")


def _type_name(kind) -> str:
    return getattr(kind, "__name__", None) or str(kind).replace("typing.", "")


def _lookup(config, key: str, prefix: str = ""):
    """(the dataclass holding ``key``, its field name, its type); dotted keys reach nested configs
    (``sil.updates_per_rollout``). ``prefix`` is what the user wrote before ``key`` (``env.``, ``sil.``)."""
    head, _, rest = key.partition(".")
    fields = _field_types(config)
    if head not in fields or head in ("seed",):
        hint = "; set seeds with --seeds" if head == "seed" else ""
        valid = ", ".join(prefix + k for k in sorted(fields) if k != "seed")
        more = "" if prefix else f"; an env setting is written {ENV_PREFIX}<field>"
        raise SweepError(
            f"--set {prefix}{key}: {type(config).__name__} has no field {head!r}{hint}; valid keys: {valid}{more}"
        )
    if not rest:
        return config, head, fields[head]
    inner = getattr(config, head)
    if not dataclasses.is_dataclass(inner):
        raise SweepError(
            f"--set {prefix}{key}: {type(config).__name__}.{head} is {inner!r} in this experiment, "
            f"not a config with fields"
        )
    return _lookup(inner, rest, f"{prefix}{head}.")


def env_config(exp: Experiment) -> Any:
    """The config dataclass ``exp``'s env is built from, filled in with ``exp.env_kwargs``: the
    type that the env class's ``__init__`` takes as ``config`` (``MobileNavConfig`` for MobileNav).
    The ``env.<field>`` settings are checked against its fields and by its ``validate()``."""
    import gymnasium as gym

    spec = gym.spec(exp.env_id)
    cls: Any = spec.entry_point  # an env class, or its "module:Class" name
    if isinstance(cls, str):
        module, _, attr = cls.partition(":")
        cls = getattr(importlib.import_module(module), attr)
    hint = typing.get_type_hints(cls.__init__).get("config")
    kind = next(
        (k for k in (typing.get_args(hint) or (hint,)) if isinstance(k, type) and dataclasses.is_dataclass(k)), None
    )
    if kind is None:
        raise SweepError(
            f"--set {ENV_PREFIX}...: {exp.env_id} is not built from a config dataclass, so it has no "
            "env settings to sweep"
        )
    try:
        return kind(**{**spec.kwargs, **exp.env_kwargs})
    except TypeError as err:
        raise SweepError(f"{exp.name}'s env_kwargs do not fit {kind.__name__}: {err}") from None


def _holder(target, key: str):
    """(the config a --set key names a field of, the key inside it, the prefix the user wrote):
    ``env.<field>`` is the env's config, any other key the agent's. ``target`` is an Experiment
    or, for agent settings alone, an agent config."""
    is_exp = hasattr(target, "env_id")
    if key.startswith(ENV_PREFIX):
        if not is_exp:
            raise SweepError(f"--set {key}: env settings need the experiment, not only its agent config")
        return env_config(target), key[len(ENV_PREFIX) :], ENV_PREFIX
    return (target.config if is_exp else target), key, ""


def parse_settings(target: Any, items: Iterable[str] | None) -> dict[str, list]:
    """``["learning_rate=1e-4,3e-4", "env.tau=0.1,0.3"]`` -> ``{"learning_rate": [1e-4, 3e-4],
    "env.tau": [0.1, 0.3]}``, each value parsed to the type of its field: an agent config field of
    ``target`` (an Experiment, or an agent config alone), or with ``env.`` a field of the env's
    config (:func:`env_config`). A :class:`SweepError` names an unknown key (and the valid ones)
    or a bad value."""
    settings = {}
    for item in items or ():
        key, eq, values = item.partition("=")
        key = key.strip()
        if not eq or not key or not values:
            raise SweepError(f"bad --set {item!r}: write key=value1,value2")
        config, inner, prefix = _holder(target, key)
        _, _, kind = _lookup(config, inner, prefix)
        settings[key] = [_parse_value(v.strip(), kind, key) for v in values.split(",")]
    return settings


def with_settings(config: Any, settings: dict) -> Any:
    """A copy of ``config`` with ``settings`` applied (dataclasses.replace; dotted keys nest)."""
    updates: dict[str, Any] = {}
    nested: dict[str, dict] = {}
    for key, value in settings.items():
        head, _, rest = key.partition(".")
        if rest:
            nested.setdefault(head, {})[rest] = value
        else:
            updates[head] = value
    for head, inner in nested.items():
        updates[head] = with_settings(getattr(config, head), inner)
    return dataclasses.replace(config, **updates)


def apply(exp: Experiment, settings: dict) -> Experiment:
    """A copy of ``exp`` with one trial's settings: the agent's fields on a copy of its config, the
    ``env.<field>`` ones on a copy of its ``env_kwargs`` (the experiment itself is left alone)."""
    agent = {k: v for k, v in settings.items() if not k.startswith(ENV_PREFIX)}
    env = {k[len(ENV_PREFIX) :]: v for k, v in settings.items() if k.startswith(ENV_PREFIX)}
    changes = {"config": with_settings(exp.config, agent)}
    if env:
        changed = with_settings(env_config(exp), env)  # nested keys (env.reward.w) replace the whole inner config
        heads = {k.partition(".")[0] for k in env}
        changes["env_kwargs"] = {**exp.env_kwargs, **{h: getattr(changed, h) for h in heads}}
    return dataclasses.replace(exp, **changes)


def _format(value) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, tuple):
        return "x".join(_format(v) for v in value)
    return str(value)


def trials(seeds: Sequence[int], settings: dict | None = None) -> list[dict]:
    """Every combination of ``settings`` (a grid) for every seed -> trials, each a dict with its
    ``name`` (also its run directory), ``group`` (the settings part of the name), seed and settings."""
    settings = settings or {}
    keys = list(settings)
    out = []
    for combo in itertools.product(*(settings[k] for k in keys)):
        chosen = dict(zip(keys, combo, strict=True))
        group = "-".join(f"{k}={_format(v)}" for k, v in chosen.items()) or "default"
        for seed in seeds:
            name = f"{group}-seed{seed}" if chosen else f"seed{seed}"
            out.append({"name": name, "group": group, "seed": int(seed), "settings": chosen})
    return out


def check(exp: Experiment, grid: list[dict], cpus_per_trial: int | None = None) -> None:
    """Build every trial's agent config (and env config, where it sets env fields) and validate
    them, so that a bad value stops the sweep before any trial starts (``learning_rate=-1``,
    ``env.tau=2``)."""
    for trial in grid:
        try:
            trial_exp = apply(exp, trial["settings"])  # agent configs validate when they are built
            config = trial_exp.config
            config.validate()
            if any(k.startswith(ENV_PREFIX) for k in trial["settings"]):
                env_config(trial_exp).validate()
        except (ValueError, TypeError) as err:
            raise SweepError(f"trial {trial['name']}: {err}") from None
        if cpus_per_trial and (config.torch_threads or 0) > cpus_per_trial:
            raise SweepError(
                f"trial {trial['name']} trains with torch_threads={config.torch_threads} on "
                f"{cpus_per_trial} CPU(s): give it --cpus-per-trial {config.torch_threads} or "
                f"--set torch_threads={cpus_per_trial}"
            )


# ----------------------------------------------------------------------------- one trial
def run_trial(
    exp: Experiment,
    trial: dict,
    run_dir: str | Path,
    steps: int,
    checkpoint_every: int | None = None,
    cpus: int = 1,
    callback: Callable[[Any], Any] | None = None,
    hooks: Any = None,
) -> dict:
    """Train one trial: ``experiments.train`` with the trial's seed and settings, in ``run_dir``,
    resuming from its ``run.pt`` when an earlier attempt left one. Runs in a Ray worker or here.

    ``hooks`` (optional, picklable) may have ``start(trial, run_dir)``, called before training,
    ``callback(agent, trial, run_dir)``, called after every training iteration, and
    ``metrics(agent, trial, run_dir) -> dict``, whose numbers join the trial's record (e.g. a
    held-out success rate); keep what they measure in ``run_dir`` so that a resumed trial
    carries it on.
    """
    import torch

    from course_lib import experiments

    threads = torch.get_num_threads()
    torch.set_num_threads(cpus)  # parallel trials must not oversubscribe the CPUs
    try:
        run_dir = Path(run_dir)
        resume = (run_dir / experiments.RUN_FILE).exists()
        trial_exp = apply(exp, trial["settings"])
        on_iteration = _combine(callback, getattr(hooks, "callback", None), trial, run_dir)
        started, start = time.time(), time.perf_counter()
        if hasattr(hooks, "start"):
            hooks.start(trial, run_dir)
        agent, _ = experiments.train(
            trial_exp,
            total_steps=steps,
            seed=trial["seed"],
            run_dir=run_dir,
            checkpoint_every=checkpoint_every,
            resume=resume,
            progress=False,
            callback=on_iteration,
        )
        record = json.loads((run_dir / experiments.POLICY_FILE).with_suffix(".json").read_text())  # as train wrote it
        if hasattr(hooks, "metrics"):
            record.update(hooks.metrics(agent, trial, run_dir))
        result = {
            **trial,
            "status": "finished",
            "steps": steps,
            "resumed": resume,
            "run_dir": str(run_dir),
            "node": platform.node(),
            "pid": os.getpid(),
            "torch_threads": cpus,
            "started": started,
            "ended": time.time(),
            "trial_wall_clock_s": round(time.perf_counter() - start, 2),
            "record": record,
        }
        write_json(run_dir / TRIAL_FILE, result, indent=1)
        return result
    finally:
        torch.set_num_threads(threads)


def trials_span(trials: Iterable[dict]) -> float:
    """Seconds from the first start to the last end of the finished ``trials`` (0 if none)."""
    done = [t for t in trials if t.get("status") == "finished" and "started" in t and "ended" in t]
    return round(max(t["ended"] for t in done) - min(t["started"] for t in done), 2) if done else 0.0


def _combine(callback, hook, trial, run_dir):
    if callback is None and hook is None:
        return None

    def on_iteration(agent):
        stop = callback(agent) if callback is not None else None
        if hook is not None and hook(agent, trial, run_dir) is False:
            stop = False
        return stop

    return on_iteration


def definition(exp: Experiment) -> str:
    """A short fingerprint of what an experiment trains: its env id and settings, wrappers and agent config. A
    sweep folder keeps it, so that a rerun after the row changed does not skip its trials as finished."""

    def name(wrapper: Any) -> str:
        func = getattr(wrapper, "func", wrapper)
        return f"{getattr(func, '__qualname__', repr(func))}{sorted(getattr(wrapper, 'keywords', {}).items())}"

    text = json.dumps(
        [exp.env_id, exp.env_kwargs, [name(w) for w in exp.wrappers], exp.config.to_dict()],
        sort_keys=True,
        default=repr,
    )
    return hashlib.sha1(text.encode()).hexdigest()[:12]


def _finished(trial_dir: Path, steps: int, previous: dict | None) -> dict | None:
    """The result of a trial already finished with this budget: from its ``trial.json`` or, on a
    cluster without a shared disk, from the sweep's own result file."""
    path = trial_dir / TRIAL_FILE
    done = json.loads(path.read_text()) if path.exists() else previous
    if done and done.get("status") == "finished" and done.get("steps") == steps:
        return done
    return None


# ----------------------------------------------------------------------------- the sweep
def run(
    exp: Experiment,
    seeds: Sequence[int],
    settings: dict | None = None,
    *,
    name: str | None = None,
    steps: int | None = None,
    root: os.PathLike | None = None,
    checkpoint_every: int | None = None,
    address: str | None = None,
    cpus_per_trial: int = 1,
    use_ray: bool | None = None,
    out: os.PathLike | None = None,
    metric: str = "final_recent_return",
    progress: bool = True,
    callback: Callable[[Any], Any] | None = None,
    hooks: Any = None,
) -> dict:
    """Run every trial of ``seeds`` x ``settings`` (values already typed, see :func:`parse_settings`)
    and return the sweep's result (also written to ``<root>/<name>/sweep.json`` and to ``out``).
    ``root`` defaults to ``runs/sweeps`` (under ``$COURSE_RUNS_DIR`` when that is set).

    ``use_ray``: None uses Ray when it is installed, False runs the trials here one after another.
    ``address``: None starts a local Ray instance sized to the machine (or uses the one this
    process already started); ``"auto"`` or ``"ray://HOST:10001"`` joins a cluster.
    ``callback(agent)`` goes to every trial's training loop (raise or return False to stop it).
    """
    steps = exp.total_steps if steps is None else int(steps)
    if cpus_per_trial < 1:
        raise SweepError(f"--cpus-per-trial must be at least 1, got {cpus_per_trial}")
    grid = trials(seeds, settings)
    check(exp, grid, cpus_per_trial)
    name = name or exp.name
    if root is None:
        from course_lib.experiments import runs_dir

        root = runs_dir() / "sweeps"
    sweep_dir = (Path(root) / name).resolve()
    result_path = sweep_dir / RESULT_FILE
    spec = {
        "sweep": name,
        "experiment": exp.name,
        "robot": exp.robot,
        "algo": exp.algo,
        "task": exp.task,
        "total_steps": steps,
        "definition": definition(exp),
    }
    old = load(result_path) if result_path.exists() else {}
    clash = {k: (old[k], v) for k, v in spec.items() if k in old and old[k] != v}
    if clash:
        raise SweepError(
            f"sweep {name!r} in {sweep_dir} was run with other "
            + ", ".join(f"{k} ({a} there, {b} now)" for k, (a, b) in clash.items())
            + "; give this one another --name"
            + (" (the experiment's env, wrappers or config changed since)" if "definition" in clash else "")
        )
    ray = _import_ray() if use_ray is not False else None
    if use_ray is None and ray is None:
        if address is not None:
            raise SweepError(f'--address {address} needs Ray: pip install -e ".[cluster]"')
        print(
            f'Ray is not installed (pip install -e ".[cluster]"): running the {len(grid)} trials one after '
            f"another in this process",
            file=sys.stderr,
            flush=True,
        )
    elif use_ray and ray is None:
        raise SweepError('Ray is not installed: pip install -e ".[cluster]"')

    previous = {t["name"]: t for t in old.get("trials", [])}
    results = dict(previous)
    todo = []
    for trial in grid:
        done = _finished(sweep_dir / trial["name"], steps, previous.get(trial["name"]))
        if done:
            results[trial["name"]] = done
        else:
            todo.append(trial)
            results[trial["name"]] = {**trial, "status": "pending", "run_dir": str(sweep_dir / trial["name"])}
    sweep_dir.mkdir(parents=True, exist_ok=True)
    scheduler = "sequential (in this process)" if ray is None else f"ray ({address or 'local instance'})"
    summary = {
        **spec,
        "sweep_dir": str(sweep_dir),
        "checkpoint_every": checkpoint_every,
        "cpus_per_trial": cpus_per_trial,
        "scheduler": scheduler,
        "seeds": sorted({t["seed"] for t in results.values()}),
        "settings": {k: list(v) for k, v in (settings or {}).items()},
        "machine_at_start": machine(),
    }
    view = Progress(name, len(grid), metric, progress)
    for t in grid:
        if t not in todo:
            view.finished(results[t["name"]], skipped=True)
    start = time.perf_counter()

    def save():
        result: dict[str, Any] = {
            **summary,
            "wall_clock_s": round(time.perf_counter() - start, 2),
            # first start to last end of the finished trials, over every run of this sweep: the sweep's
            # wall-clock when this run only gathers trials an earlier one (or other processes) trained
            "trials_span_s": trials_span(results.values()),
            "machine_at_end": machine(),
            "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "trials": sorted(results.values(), key=lambda t: t["name"]),
        }
        result["groups"] = summarise(result["trials"])
        write_json(result_path, result, indent=1)
        if out is not None:
            Path(out).parent.mkdir(parents=True, exist_ok=True)
            write_json(Path(out), result, indent=1)
        return result

    args = dict(steps=steps, checkpoint_every=checkpoint_every, cpus=cpus_per_trial, callback=callback, hooks=hooks)
    try:
        if ray is None:
            for trial in todo:
                view.started(1)
                results[trial["name"]] = _attempt(exp, trial, str(sweep_dir / trial["name"]), args)
                view.finished(results[trial["name"]])
                save()
        else:
            for trial, outcome in _ray_map(ray, address, cpus_per_trial, exp, todo, sweep_dir, args, view):
                results[trial["name"]] = outcome
                view.finished(outcome)
                save()
    finally:  # also when interrupted: the file keeps what finished
        view.close()
        result = save()
    return result


def _attempt(exp, trial: dict, run_dir: str, args: dict) -> dict:
    """One trial here, a failure kept as the trial's outcome instead of ending the sweep."""
    try:
        return run_trial(exp, trial, run_dir, **args)
    except Exception as err:  # noqa: BLE001  (one trial's failure is reported; the others go on)
        return _failed(trial, run_dir, err)


def _failed(trial: dict, run_dir: str, err: BaseException) -> dict:
    cause = getattr(err, "cause", None) or err  # a Ray task error wraps the trial's own exception
    message = f"{type(cause).__name__}: {cause}".strip().splitlines()
    return {**trial, "status": "failed", "run_dir": run_dir, "error": message[-1] if message else repr(cause)}


def _import_ray():
    """Ray, or None where it is not installed (the tests simulate that by replacing this)."""
    try:
        import ray
    except ImportError:
        return None
    return ray


def _start_ray(ray, address) -> None:
    """Start (or join) Ray. A local instance takes the machine's CPUs; log_to_driver=False keeps the
    progress view clean. Ray gives its processes 30 s to come up, which a busy machine can miss:
    then it tries once more before giving up. Without an address Ray would join the cluster that
    ``ray start`` last left in /tmp/ray/ray_current_cluster, and hang where that one is gone:
    ``"local"`` starts the sweep's own instance, as documented."""
    for attempt in (1, 2):
        try:
            # A local instance listens on the loopback address only, not on the machine's network address.
            local = {"_node_ip_address": "127.0.0.1"} if address in (None, "local") else {}
            ray.init(address=address or "local", include_dashboard=False, log_to_driver=False, **local)
            return
        except Exception as err:  # noqa: BLE001  (Ray raises a bare Exception on a startup timeout)
            ray.shutdown()
            if attempt == 2 or address is not None:
                raise SweepError(
                    f"Ray did not start ({str(err).splitlines()[0]}); --no-ray runs the trials here, one after another"
                ) from None
            print(f"Ray did not start ({str(err).splitlines()[0]}); trying once more", file=sys.stderr, flush=True)


def _ray_map(ray, address, cpus_per_trial, exp, todo, sweep_dir, args, view):
    """Submit every trial as a Ray task of ``cpus_per_trial`` CPUs; yield (trial, outcome) as they end."""
    started_here = not ray.is_initialized()
    if started_here:
        _start_ray(ray, address)
    try:
        slots = max(int(ray.cluster_resources().get("CPU", 1) // cpus_per_trial), 1)
        task = ray.remote(num_cpus=cpus_per_trial, max_retries=0)(run_trial)
        pending = {task.remote(exp, trial, str(sweep_dir / trial["name"]), **args): trial for trial in todo}
        view.started(min(len(pending), slots))
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            trial = pending.pop(ready[0])
            try:
                outcome = ray.get(ready[0])
            except Exception as err:  # noqa: BLE001  (a failed trial: reported, the others go on)
                outcome = _failed(trial, str(sweep_dir / trial["name"]), err)
            view.started(min(len(pending), slots))
            yield trial, outcome
    finally:
        if started_here:
            ray.shutdown()


# ----------------------------------------------------------------------------- statistics and the file
def summarise(trial_results: list[dict]) -> dict:
    """Per setting group, for each numeric metric of the finished trials' records: the values over
    seeds, their mean, standard deviation (n - 1) and 95 % t-interval of the mean."""
    from course_lib.viz.curves import mean_band

    groups: dict[str, Any] = {}
    for t in trial_results:
        if t.get("status") != "finished":
            continue
        g = groups.setdefault(t["group"], {"settings": t["settings"], "seeds": [], "metrics": {}})
        g["seeds"].append(t["seed"])
        for key, value in t["record"].items():
            if isinstance(value, (int, float)) and not isinstance(value, bool) and key not in NOT_METRICS:
                g["metrics"].setdefault(key, []).append(float(value))
    for g in groups.values():
        for key, values in g["metrics"].items():
            if len(values) != len(g["seeds"]) or not all(math.isfinite(v) for v in values):
                g["metrics"][key] = {"values": values}  # not every seed has it: no statistics
                continue
            mean, lo, hi = (float(x[0]) for x in mean_band(np.array(values)[:, None]))
            std = float(np.std(values, ddof=1)) if len(values) > 1 else 0.0
            g["metrics"][key] = {"n": len(values), "mean": mean, "std": std, "ci95": [lo, hi], "values": values}
    return groups


def load(path: os.PathLike) -> dict:
    """A sweep's result: its ``sweep.json``, or the file in a sweep directory. ``result["groups"]``
    holds the statistics per setting group, ``result["trials"]`` each trial with its record."""
    path = Path(path)
    if path.is_dir():
        path = path / RESULT_FILE
    if not path.exists():
        raise FileNotFoundError(f"no sweep result at {path}; run the sweep first (python -m course_lib sweep ...)")
    return json.loads(path.read_text())


def table(result: dict, metric: str = "final_recent_return") -> str:
    """The groups' statistics of one metric as printable lines: mean +- std [95 % interval] (n)."""
    lines = []
    for group, g in result["groups"].items():
        m = g["metrics"].get(metric)
        if m and "mean" in m:
            lines.append(
                f"{group:40s} {metric} {m['mean']:10.2f} +- {m['std']:.2f}  "
                f"95% [{m['ci95'][0]:.2f}, {m['ci95'][1]:.2f}]  ({m['n']} seeds)"
            )
        else:
            lines.append(f"{group:40s} {metric}: {m['values'] if m else 'none'}")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- the progress view
class Progress:
    """Trials done / running / failed and the best so far: a ``tqdm.auto`` bar (a widget in a
    notebook) with a printed line whenever a trial ends."""

    def __init__(self, name: str, total: int, metric: str, enabled: bool = True):
        from tqdm.auto import tqdm

        self.metric, self.done, self.failed, self.running = metric, 0, 0, 0
        self.best: tuple[float, str] | None = None  # (value, trial name) of the best finished trial
        self.enabled = enabled
        self.bar = tqdm(total=total, desc=f"sweep {name}", unit="trial", disable=not enabled, dynamic_ncols=True)
        self._write = tqdm.write

    def started(self, running: int) -> None:
        self.running = running
        self._refresh()

    def finished(self, outcome: dict, skipped: bool = False) -> None:
        if outcome["status"] == "failed":
            self.failed += 1
            line = f"failed   {outcome['name']}: {outcome['error']}"
        else:
            self.done += 1
            value = outcome["record"].get(self.metric)
            if isinstance(value, (int, float)) and (self.best is None or value > self.best[0]):
                self.best = (value, outcome["name"])
            shown = f"{value:.2f}" if isinstance(value, (int, float)) else value
            line = f"{'skipped' if skipped else 'finished'} {outcome['name']}: {self.metric} {shown}" + (
                ""
                if skipped
                else f" ({outcome['trial_wall_clock_s']:.0f} s" + (", resumed" if outcome.get("resumed") else "") + ")"
            )
        if self.enabled:
            self._write(line)
        self.bar.set_postfix_str(self.status(), refresh=False)
        self.bar.update(1)

    def status(self) -> str:
        best = f", best {self.metric} {self.best[0]:.2f} ({self.best[1]})" if self.best else ""
        return f"done {self.done}, running {self.running}, failed {self.failed}{best}"

    def _refresh(self) -> None:
        self.bar.set_postfix_str(self.status())

    def close(self) -> None:
        self.bar.close()


# ----------------------------------------------------------------------------- the command line
def main(args: argparse.Namespace, exp: Experiment) -> int:
    """``python -m course_lib sweep ...`` on the experiment it names (the arguments are defined in
    ``course_lib/cli.py``)."""
    try:
        seeds = parse_seeds(args.seeds)
        settings = parse_settings(exp, args.set)
        result = run(
            exp,
            seeds,
            settings,
            name=args.name,
            steps=args.steps,
            root=args.root,
            checkpoint_every=args.checkpoint_every,
            address=args.address,
            cpus_per_trial=args.cpus_per_trial,
            use_ray=False if args.no_ray else None,
            out=args.out,
            metric=args.metric,
        )
    except SweepError as err:
        print(f"sweep: {err}", file=sys.stderr)
        return 2
    print(table(result, args.metric))
    path = Path(result["sweep_dir"]) / RESULT_FILE
    print(
        f"{len(result['trials'])} trials in {result['wall_clock_s']:.0f} s ({result['scheduler']}); wrote {path}"
        + (f" and {args.out}" if args.out else "")
    )
    failed = [t["name"] for t in result["trials"] if t["status"] != "finished"]
    if failed:
        print(f"not finished: {', '.join(failed)}; run the same command again to resume them", file=sys.stderr)
    return 1 if failed else 0
