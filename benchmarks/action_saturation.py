"""How often a continuous policy acts at the bounds of its action space: a diagnosis of a stuck run.

A deterministic actor that ends in tanh can learn to push every action component to -1 or +1
(bang-bang control): the critic's gradient keeps pointing outward, and nothing pulls it back. SAC's
entropy term does pull back; TD3 has only its exploration noise. This benchmark plays each policy
deterministically in one cell's env (the episodes from the validation seeds, 5000 on, so the test
seeds stay unseen) and reports the mean |action| and the share of components at the bounds::

    python benchmarks/action_saturation.py --cell humanoid:td3:stand --steps 500 --out humanoid_td3_saturation \\
        --run "TD3, 100k=runs/sweeps/matrix/humanoid_td3_stand-200000/seed0/snapshots/step100000.pt" \\
        --run "SAC, 100k=runs/sweeps/matrix/humanoid_sac_stand-200000/seed0/snapshots/step100000.pt"

writes ``benchmarks/results/<out>.json``: per policy, ``mean_abs_action`` and
``share_at_bounds`` (components with |a| > ``AT_BOUNDS``, in the normalised [-1, 1] actions), that
share per action component, and for TD3's actor the range of its output before the tanh
(``preactivation``: per component mean, min and max over the steps played).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from course_lib import experiments
from course_lib.agents import load_policy
from course_lib.analysis.every_robot import VALIDATION_SEED
from course_lib.records import result_header, write_result

AT_BOUNDS = 0.95  # |a| above this counts as at the bound


def saturation(policy, env, steps: int, seed: int = VALIDATION_SEED) -> dict:
    """Play ``steps`` deterministic steps (a new episode, from the next seed, after each end) and
    measure the actions, normalised to [-1, 1] by the action space's bounds: overall and per action
    component, and, for an actor with an output before its tanh (TD3's), that output's range per
    component: far past +-3 the tanh is flat and the component no longer learns."""
    low, high = env.action_space.low, env.action_space.high
    obs, _ = env.reset(seed=seed)
    actions, observations, episodes = [], [], 1
    for _ in range(steps):
        observations.append(np.asarray(obs, dtype=np.float32))
        action = np.asarray(policy.act(obs, deterministic=True), dtype=np.float64)
        actions.append(2.0 * (action - low) / (high - low) - 1.0)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            obs, _ = env.reset(seed=seed + episodes)
            episodes += 1
    normalised = np.abs(np.array(actions))
    out = {
        "steps": steps,
        "episodes_begun": episodes,
        "mean_abs_action": round(float(normalised.mean()), 4),
        "share_at_bounds": round(float((normalised > AT_BOUNDS).mean()), 4),
        "share_at_bounds_per_component": np.round((normalised > AT_BOUNDS).mean(axis=0), 4).tolist(),
    }
    pre = preactivations(policy, np.array(observations))
    if pre is not None:
        out["preactivation"] = {
            "mean": np.round(pre.mean(axis=0), 2).tolist(),
            "min": np.round(pre.min(axis=0), 2).tolist(),
            "max": np.round(pre.max(axis=0), 2).tolist(),
        }
    return out


def preactivations(policy, observations: np.ndarray) -> np.ndarray | None:
    """The actor's output before its tanh on these observations (normalised as the policy
    normalises them), or None where the actor has none to show (SAC's, a stub)."""
    actor = getattr(policy, "actor", None)
    if not hasattr(actor, "preactivation"):
        return None
    import torch

    if getattr(policy, "obs_rms", None) is not None:
        observations = policy.obs_rms.normalize(observations)
    with torch.no_grad():
        return actor.preactivation(torch.from_numpy(observations.astype(np.float32))).numpy().astype(np.float64)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cell", required=True, help="robot:algo[:task] whose env the policies play in")
    parser.add_argument("--run", action="append", required=True, help="LABEL=PATH of a policy or checkpoint")
    parser.add_argument("--steps", type=int, default=500, help="steps played per policy (default 500)")
    parser.add_argument("--out", required=True, help="result file name in benchmarks/results")
    args = parser.parse_args(argv)
    exp = experiments.get(*args.cell.split(":"))
    runs = {}
    for item in args.run:
        label, sep, path = item.partition("=")
        if not sep or not Path(path).exists():
            parser.error(f"--run wants LABEL=PATH of an existing policy, got {item!r}")
        env = exp.make_env()
        try:
            if not hasattr(env.action_space, "low"):
                parser.error(f"{exp.name} has a discrete action space: nothing saturates")
            runs[label] = {"path": path, **saturation(load_policy(path, env), env, args.steps)}
        finally:
            env.close()
        r = runs[label]
        shares = " / ".join(f"{v:.0%}" for v in r["share_at_bounds_per_component"])
        pre = (
            f"; before the tanh {r['preactivation']['min']} .. {r['preactivation']['max']}"
            if "preactivation" in r
            else ""
        )
        print(
            f"{label}: mean |a| {r['mean_abs_action']:.3f}, at the bounds {r['share_at_bounds']:.1%} ({shares}){pre}",
            flush=True,
        )
    header = result_header("action_saturation", budget={"steps": args.steps}, seeds=f"{VALIDATION_SEED}..")
    write_result(args.out, {**header, "cell": exp.name, "at_bounds": AT_BOUNDS, "runs": runs})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
