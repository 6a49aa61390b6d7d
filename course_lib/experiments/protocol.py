"""One evaluation protocol per cell of the matrix, held by the experiment row itself.

A row's :class:`Protocol` says how its policies are judged, the same way wherever they are judged:
while ``train`` keeps its best policy on validation episodes (``best.pt``), in
``python -m course_lib evaluate``, in the matrix and its benchmarks, and in the chapters:

- the **figure** (soft landings, success on held-out maps, RMS tracking error, the share still
  standing after 10 s of pushes, the walking speed) and which way is better;
- the **env it is measured on**: the row's env with ``eval_env_kwargs`` changed (standing is
  judged under the 100 N evaluation pushes, trained under 120 N) and the ``training_only``
  wrappers left out (walking is judged without the helping hand);
- the **episodes**: held-out test episodes from seed 1000, validation episodes (which choose
  kept policies) from seed 5000; reset options per split (the mobile robot's test and
  validation maps; the walking command);
- what else an episode must do: run its full length (Stewart: 1000 steps), stay upright (walking);
- the **aims**, on the mean over training seeds and for every seed.

``measure(exp, policy, episodes, split)`` runs it and returns the figures as a dict.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

from course_lib.settings import budget

if TYPE_CHECKING:
    from course_lib.experiments import Experiment

TEST_SEED = 1000  # the held-out episodes: episode i from seed 1000 + i
VALIDATION_SEED = 5000  # the validation episodes (kept policies are chosen on them): episode i from seed 5000 + i
SPLITS = ("test", "validation")
WALK_COMMAND = 0.5  # m/s: the walking test's command (and the speed an episode must keep to count as walked)

# The figures measure() can judge a cell by.
FIGURES = ("mean_return", "success_rate", "rms_position_mm", "survived", "mean_speed")


@dataclasses.dataclass(frozen=True)
class Protocol:
    """How a row's policies are judged (see the module docstring). The default judges the mean
    undiscounted return on the row's own env: what a new robot gets until it says more."""

    figure: str = "mean_return"
    higher_is_better: bool = True
    unit: str = ""
    aim: float | None = None  # on the mean over training seeds
    seed_aim: float | None = None  # every seed at least
    eval_env_kwargs: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    training_only: tuple[type, ...] = ()  # wrapper classes left out of the evaluation env
    full_length: int | None = None  # steps every episode must run to count (None: no such rule)
    upright_aim: float | None = None  # walking: the share of episodes upright the whole time, on the mean
    upright_seed_aim: float | None = None  # ... and for every seed
    test_options: Callable[[int], dict] | dict | None = None  # reset options of held-out episode i
    validation_options: Callable[[int], dict] | dict | None = None  # ... of validation episode i
    test_seed: int = TEST_SEED
    validation_seed: int = VALIDATION_SEED
    # Validation rounds in a training run (at periodic checkpoints, and the final policy), and episodes per
    # round; COURSE_QUICK=1 (tests, notebooks under test) makes both small, as it does every budget.
    validations: int = dataclasses.field(default_factory=lambda: budget(full=10, quick=2))
    validation_episodes: int = dataclasses.field(default_factory=lambda: budget(full=20, quick=2))
    text: str = ""  # the aim in words

    def __post_init__(self) -> None:
        if self.figure not in FIGURES:
            raise ValueError(f"Protocol.figure {self.figure!r} is not one of {', '.join(FIGURES)}")
        for name in ("validations", "validation_episodes"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"Protocol.{name} must be a positive integer, got {value!r}")

    def seed_and_options(self, split: str) -> tuple[int, Callable[[int], dict] | dict | None]:
        if split not in SPLITS:
            raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
        if split == "test":
            return self.test_seed, self.test_options
        return self.validation_seed, self.validation_options

    def make_env(self, exp: Experiment, **overrides: Any) -> gym.Env:
        """The env this protocol measures ``exp`` on: the row's env with ``eval_env_kwargs``, without
        the ``training_only`` wrappers."""
        env = gym.make(exp.env_id, **{**exp.env_kwargs, **self.eval_env_kwargs, **overrides})
        for wrap in exp.wrappers:
            if _wrapper_class(wrap) not in self.training_only:
                env = wrap(env)
        return env

    def rank(self, result: Mapping[str, Any]) -> tuple:
        """The order in which measured policies are ranked (the largest is kept): where episodes must
        run their full length, the share that did comes first; where they must stay upright, the
        share that did; then the figure (negated where lower is better); then, between policies of the
        same figure (no landing yet, say), the mean return."""
        sign = 1.0 if self.higher_is_better else -1.0
        full = result.get("full_fraction") if self.full_length else None
        upright = result.get("upright") if self.upright_aim is not None else None
        return (
            1.0 if full is None else full,
            1.0 if upright is None else upright,
            sign * float(result["figure"]),
            float(result.get("mean_return", 0.0)),
        )

    def met(self, result: Mapping[str, Any], over: str = "mean") -> bool | None:
        """Whether one result (a seed's, ``over="seed"``; or the mean over seeds, ``over="mean"``) meets the aim."""
        aim = self.aim if over == "mean" else self.seed_aim
        upright_aim = self.upright_aim if over == "mean" else self.upright_seed_aim
        figure = result.get("figure")
        if aim is None or figure is None or not math.isfinite(figure):
            return None
        ok = figure >= aim if self.higher_is_better else figure <= aim
        if self.full_length:
            ok = ok and result.get("full_fraction", 0.0) >= 1.0
        if upright_aim is not None:
            ok = ok and result.get("upright", 0.0) >= upright_aim
        return bool(ok)


def _wrapper_class(wrap: Any) -> Any:
    return getattr(wrap, "func", wrap)  # a functools.partial of a wrapper class, or the class


def measure(
    exp: Experiment,
    policy: Any,
    episodes: int,
    split: str = "test",
    seed: int | None = None,
    progress: bool = False,
) -> dict:
    """Judge ``policy`` (a checkpoint path or an object with ``act``) by ``exp``'s protocol on
    ``episodes`` episodes of ``split`` ("test": held out, from seed 1000; "validation": from seed
    5000; ``seed`` overrides the first seed). Deterministic actions. Returns ``figure`` (the row's
    figure) with ``mean_return``, ``mean_steps``, and where they count ``full_fraction`` (episodes of
    full length), ``upright`` (episodes that never fell) and ``mean_speed``."""
    from course_lib.agents import load_policy
    from course_lib.evaluate import evaluate

    if isinstance(episodes, bool) or not isinstance(episodes, (int, np.integer)) or episodes < 1:
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    protocol = exp.evaluation
    first, options = protocol.seed_and_options(split)
    first = first if seed is None else seed
    start = time.perf_counter()
    env = protocol.make_env(exp)
    try:
        if not hasattr(policy, "act"):
            policy = load_policy(policy, env)
        if protocol.figure == "mean_speed":
            walked = measure_walking(policy.act, env, episodes=int(episodes), seed=first)
            out = {
                "figure": walked["mean_speed"],
                "mean_speed": walked["mean_speed"],
                "upright": walked["upright"],
                "walked": walked["walked"],
                "mean_seconds": walked["mean_seconds"],
            }
        else:
            r = evaluate(policy, env, episodes=int(episodes), seed=first, reset_options=options, progress=progress)
            out = {"mean_return": r.mean_return, "mean_steps": r.mean_steps}
            if protocol.figure == "success_rate":
                out["figure"] = r.success_rate
            elif protocol.figure == "rms_position_mm":
                out["figure"] = 1000 * r.extra["rms_position_error"]
            elif protocol.figure == "survived":
                out["figure"] = 1.0 - r.extra["fallen"]
                out["mean_time_s"] = r.extra["time"]
            else:
                out["figure"] = r.mean_return
            if protocol.full_length:
                out["full_fraction"] = float(np.mean([n >= protocol.full_length for n in r.lengths]))
    finally:
        env.close()
    out = {k: float(v) for k, v in out.items()}
    out.update(split=split, episodes=int(episodes), seeds=f"{first}..{first + int(episodes) - 1}")
    out["eval_wall_s"] = round(time.perf_counter() - start, 1)
    return out


def measure_walking(
    act: Callable[[np.ndarray], np.ndarray],
    env: gym.Env,
    episodes: int = 3,
    seed: int = TEST_SEED,
    command: float = WALK_COMMAND,
) -> dict:
    """Play ``episodes`` walking episodes at ``command`` m/s and measure how far and how long
    the robot went: per episode the seconds it stayed up, the forward distance of the torso
    (m) and its mean speed over the full 10 s (distance / episode length, so a fall early
    scores low). An episode is *upright* when the robot never fell (the episode ran to its
    time limit); it *walks* when it is upright at a mean speed of at least ``command``."""
    base = env.unwrapped
    rows = []
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k, options={"command": command})
        x0 = float(base.data.qpos[0])
        terminated = truncated = False
        while not (terminated or truncated):
            obs, _, terminated, truncated, info = env.step(act(obs))
        distance = float(base.data.qpos[0]) - x0
        upright = bool(truncated and not terminated)
        speed = distance / base.config.episode_seconds
        rows.append(
            dict(
                seconds=info["time"],
                distance_m=distance,
                mean_speed=speed,
                upright=upright,
                walked=upright and speed >= command,
            )
        )
    return dict(
        command=command,
        episodes=rows,
        seed=seed,
        mean_seconds=sum(r["seconds"] for r in rows) / episodes,
        mean_speed=sum(r["mean_speed"] for r in rows) / episodes,
        upright=sum(r["upright"] for r in rows) / episodes,
        walked=sum(r["walked"] for r in rows) / episodes,
    )
