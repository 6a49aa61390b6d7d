"""A short, visible piece of the course for a machine without a browser: ``python -m course_lib demo``.

:func:`run` prints value iteration on the GridWorld and draws it, then (unless
``skip_robots``) lands the underwater robot with the scripted controller and the pretrained
PPO policy (:func:`underwater_landing`), draws the underwater PPO's learning curve and one
landing as a GIF (:func:`underwater_agent`), and drives the mobile robot's pretrained
policies on held-out maps beside the potential field (:func:`mobilenav_paths`). Everything
is written to PNG and GIF files under ``out_dir``; nothing here trains for long.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import course_lib  # noqa: F401  (registers the environments)


def _agg():
    """matplotlib's pyplot on the file-only backend (the demo runs headless)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def format_grid(grid: np.ndarray) -> str:
    """A grid of values as text, walls (NaN) as ``####``."""
    return "\n".join(" ".join("  ####" if v != v else f"{v:6.2f}" for v in row) for row in grid)


def gridworld(out: Path, gamma: float = 0.95) -> Path:
    """Value iteration on the GridWorld, printed, and V* with its greedy policy drawn to a PNG."""
    from course_lib.tabular import value_iteration
    from course_lib.viz.value_maps import plot_convergence, plot_value_map

    plt = _agg()
    env = gym.make("course_lib/GridWorld-v0").unwrapped
    print(f"GridWorld: {env.n_states} states, {env.n_actions} actions, slip {env.config.slip}, gamma {gamma}")
    print(env.render_text(), "\n")
    result = value_iteration(env.P, env.R, gamma=gamma, progress=True)
    print(f"\nValue iteration converged in {result.iterations} sweeps.\nValues:")
    print(format_grid(env.to_grid(result.V)))
    print("\nGreedy policy:")
    print(env.render_text(result.policy))

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    plot_value_map(env, result.V, result.policy, ax=axes[0], title=f"V* and greedy policy (gamma={gamma})")
    plot_convergence(result.deltas, ax=axes[1])
    fig.tight_layout()
    path = out / "gridworld_value_iteration.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"\nWrote {path.resolve()}")
    return path


def underwater_landing(out: Path) -> Path:
    """The underwater robot: one landing by the scripted controller (and by the pretrained PPO
    policy when its checkpoint is there), drawn as a strip of frames, then a short evaluation."""
    from course_lib.controllers.underwater_scripted import UnderwaterScriptedController
    from course_lib.evaluate import evaluate
    from course_lib.experiments import CHECKPOINT_DIR

    plt = _agg()
    env_id = "course_lib/Underwater-v0"
    pilots: dict[str, Any] = {"scripted controller": UnderwaterScriptedController()}
    checkpoint = CHECKPOINT_DIR / "underwater_ppo.pt"
    if checkpoint.exists():
        from course_lib.agents import load_policy

        pilots["PPO (pretrained checkpoint)"] = load_policy(checkpoint, env_id)
    print("\nUnderwater robot: land softly on the flag (seed 0)")
    fig, axes = plt.subplots(len(pilots), 6, figsize=(15, 2.3 * len(pilots)), squeeze=False)
    for row, (name, pilot) in enumerate(pilots.items()):
        env = gym.make(env_id, render_mode="rgb_array")
        obs, info = env.reset(seed=0)
        frames, done, total = [env.render()], False, 0.0
        while not done:
            obs, reward, terminated, truncated, info = env.step(pilot.act(obs))
            total += float(reward)
            done = terminated or truncated
            frames.append(env.render())
        env.close()
        picks = [round(i * (len(frames) - 1) / 5) for i in range(6)]
        for ax, k in zip(axes[row], picks, strict=True):
            ax.imshow(frames[k])
            ax.set_title(f"{name}\nstep {k}" if k == 0 else f"step {k}", fontsize=9)
            ax.axis("off")
        outcome = "soft landing on the flag" if info.get("success") else "no soft landing"
        print(f"  {name}: {outcome}, return {total:.1f}, {len(frames) - 1} steps")
        result = evaluate(pilot, env_id, episodes=10, seed=1000, progress=True, name=name)
        print(
            f"  {name} over 10 test episodes: success {result.success_rate:.0%}, mean return {result.mean_return:.1f}"
        )
    fig.tight_layout()
    path = out / "underwater_landing.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    print(f"Wrote {path.resolve()}")
    return path


def underwater_agent(out: Path, algo: str = "ppo", total_steps: int = 20_000) -> dict:
    """Load the pretrained underwater policy of ``algo`` (or, without one, train ``total_steps``
    steps), then write its learning curve (``underwater_<algo>_curve.png``) and one landing
    (``underwater_<algo>.gif``) to ``out``."""
    from matplotlib.animation import PillowWriter

    from course_lib import experiments
    from course_lib.agents import load_policy
    from course_lib.agents.checkpoint import read_checkpoint
    from course_lib.envs.underwater_rewards import REWARD_SCALE
    from course_lib.viz.animation import animate, episode_frames
    from course_lib.viz.curves import plot_returns

    plt = _agg()
    exp = experiments.get("underwater", algo)
    if exp.checkpoint.exists():
        policy, log, source = load_policy(exp.checkpoint), read_checkpoint(exp.checkpoint)["log"], "pretrained"
    else:
        agent = exp.agent_class()(exp.make_env, exp.config)
        log, source = agent.learn(total_steps, progress=False).to_dict(), f"trained {total_steps} steps"
        policy = agent.policy()
    ax = plot_returns(log, window=50, label=f"{exp.name} ({source})")
    ax.set_ylabel(f"episode return x {REWARD_SCALE} (training reward)")
    ax.figure.savefig(out / f"underwater_{algo}_curve.png", dpi=90)
    plt.close(ax.figure)
    env = gym.make(exp.env_id, render_mode="rgb_array")
    frames, info = episode_frames(policy, env, seed=1000, deterministic=algo.startswith("dqn"))
    animate(frames).save(out / f"underwater_{algo}.gif", writer=PillowWriter(fps=10))
    return {
        "policy": source,
        "success": bool(info["success"]),
        "files": [f"underwater_{algo}_curve.png", f"underwater_{algo}.gif"],
    }


def mobilenav_paths(out: Path, algos: tuple[str, ...] = ("ppo", "ppo_sil"), maps: tuple[int, ...] = (0, 1, 2)) -> dict:
    """The pretrained ``mobilenav_<algo>`` policies that exist driving on held-out test maps beside
    the APF, drawn as the source's Figure 2 (APF blue, PPO orange, PPO+SIL green;
    ``mobilenav_paths.png`` in ``out``). Returns the outcome of each drive."""
    from course_lib import experiments
    from course_lib.agents import load_policy
    from course_lib.controllers.apf import APFController
    from course_lib.envs.nav_maps import plot_map
    from course_lib.evaluate import make_actor
    from course_lib.experiments.mobilenav import ENV_ID, SOURCE_REWARD, test_map_options

    plt = _agg()
    drivers: dict[str, tuple[Any, gym.Env]] = {"APF": (APFController(), gym.make(ENV_ID))}
    for algo in algos:
        exp = experiments.get("mobilenav", algo)
        if not exp.checkpoint.exists():
            continue
        env = exp.make_env(**SOURCE_REWARD)
        try:
            drivers[algo.upper().replace("_", "+")] = (load_policy(exp.checkpoint, env), env)
        except ValueError as err:  # a checkpoint of an older recipe: leave it out, say why
            print(f"  skipping {exp.checkpoint.name}: {err}")
            env.close()
    fig, axes = plt.subplots(1, len(maps), figsize=(5 * len(maps), 3.4), squeeze=False)
    outcomes = {}
    for ax, index in zip(axes[0], maps, strict=True):
        for name, (driver, env) in drivers.items():
            color = {"APF": "C0", "PPO": "C1", "PPO+SIL": "C2"}.get(name, "C3")
            act = make_actor(driver)
            obs, info = env.reset(seed=index, options=test_map_options(index))
            if hasattr(driver, "reset"):
                driver.reset()
            path, done = [info["pose"][:2]], False
            while not done:
                obs, _, terminated, truncated, info = env.step(act(obs, info))
                path.append(info["pose"][:2])
                done = terminated or truncated
            xs, ys = zip(*path, strict=True)
            ax.plot(xs, ys, color=color, label=name)
            if info["collision"]:
                ax.plot(xs[-1], ys[-1], "rx", ms=10)
            outcomes[f"{name} map {index}"] = (
                "success" if info["success"] else "collision" if info["collision"] else "time limit"
            )
        plot_map(env.unwrapped.nav_map, ax=ax)
        ax.set_title(f"held-out map {index}")
        ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    fig.savefig(out / "mobilenav_paths.png", dpi=90)
    plt.close(fig)
    for _, env in drivers.values():
        env.close()
    return {"outcomes": outcomes, "files": ["mobilenav_paths.png"]}


def run(out_dir: str | os.PathLike = "outputs/demo", gamma: float = 0.95, skip_robots: bool = False) -> int:
    """The whole demo (see the module docstring); returns the exit code, 0."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    gridworld(out, gamma)
    if skip_robots:
        return 0
    underwater_landing(out)
    print("\nUnderwater PPO: learning curve and one landing")
    result = underwater_agent(out, "ppo")
    print(f"  {result['policy']} policy: {'soft landing' if result['success'] else 'no soft landing'}")
    files = list(result["files"])
    print("Mobile robot on held-out maps: APF, PPO and PPO+SIL")
    result = mobilenav_paths(out)
    for name, outcome in result["outcomes"].items():
        print(f"  {name}: {outcome}")
    for name in files + result["files"]:
        print(f"Wrote {(out / name).resolve()}")
    return 0
