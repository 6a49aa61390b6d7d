"""The underwater robot rows of the experiment matrix: DQN and PPO landing softly on the flag.

Source: ``shared/seeds/003_cda46b6e70bc94c2.txt`` (table 3: PPO actor lr 3e-4, critic lr
1e-3, gamma 0.99, clip 0.2; DQN lr 0.002, gamma 0.9, epsilon 0.9). Chapters 04 (DQN) and
05 (PPO) and ``benchmarks/underwater_agents.py`` use these rows.

One change shared by every tuned row: the reward is **scaled by** :data:`REWARD_SCALE`
(:func:`scale_reward`) while training. The env's returns are hundreds (+100 per waypoint,
-200 for a crash); PPO clips the *global* gradient norm of actor and critic together, so a
value loss of order 10^4 would swallow the policy's share of every step, and DQN's Huber
loss turns into a plain L1 loss for errors that large. Scaling does not change which policy
is best. Evaluation (``evaluate_checkpoint`` and the benchmark) uses the raw env, so the
returns it reports are in the source's units.

Rows:

- ``underwater_ppo``: the source's PPO settings (:meth:`PPOConfig.underwater`) with the
  rollout shape and entropy bonus of the stable-baselines3 check that learned the task
  (``benchmarks/underwater_ppo_check.py``: 8 envs x 512 steps, minibatch 256, entropy 0.01).
- ``underwater_dqn``: DQN tuned for this robot: gamma 0.99, Double DQN, a slower step size.
- ``underwater_dqn_source``: the source's DQN preset (:meth:`DQNConfig.underwater`, lr 0.002,
  gamma 0.9, epsilon 0.9) with everything else as in the tuned row, the measured run of
  chapter 04 that shows why the source's robot "keeps parking at the starting point".
- ``underwater_dqn_source_gamma``: the source preset with only gamma raised to 0.99, to show
  which change is the fix.
- ``underwater_sac``, ``underwater_td3``: the continuous-thrust robot
  (``UnderwaterContinuous-v0``: three thrusters, each in [0, 1]) with the agents' defaults, a
  smaller replay memory, 5000 random steps first and the same reward scale. Not in the source:
  the rest of the course's robot x algorithm matrix.
"""
from __future__ import annotations

import functools

import gymnasium as gym
import numpy as np

from course_lib.agents import DQNConfig, PPOConfig, SACConfig, SILConfig, TD3Config
from course_lib.envs.wrappers import ScaleReward
from course_lib.experiments import Experiment, get, register

ENV_ID = "course_lib/Underwater-v0"
CONTINUOUS_ID = "course_lib/UnderwaterContinuous-v0"
REWARD_SCALE = 0.01  # course choice: returns of hundreds -> a few units (see the module docstring)


def scale_reward(env: gym.Env, scale: float = REWARD_SCALE) -> gym.Env:
    """The env with every reward multiplied by ``scale`` (training only): :class:`ScaleReward`."""
    return ScaleReward(env, scale)


# A named, recordable wrapper (not a lambda), so that the checkpoints record it.
SCALED = (functools.partial(ScaleReward, scale=REWARD_SCALE),)


def ppo_config(**overrides) -> PPOConfig:
    """The tuned PPO config of the underwater robot (also the SIL row's base)."""
    base = dict(seed=0, num_envs=8, n_steps=512, num_epochs=10, num_minibatches=16, gae_lambda=0.95,
                entropy_coef=0.01, lr_schedule="linear", torch_threads=1)
    return PPOConfig.underwater(**{**base, **overrides})


def dqn_config(**overrides) -> DQNConfig:
    """The tuned DQN config of the underwater robot."""
    base = dict(seed=0, learning_rate=5e-4, gamma=0.99, buffer_size=200_000, batch_size=128, learning_starts=5000,
                train_freq=4, gradient_steps=1, target_update_interval=1000, double_dqn=True,
                epsilon_start=1.0, epsilon_end=0.02, exploration_fraction=0.2, hidden=(128, 128), torch_threads=1)
    return DQNConfig(**{**base, **overrides})


def source_dqn_config(**overrides) -> DQNConfig:
    """The source's DQN preset (lr 0.002, gamma 0.9, epsilon 0.9) on the tuned row's other settings."""
    tuned = dqn_config()
    keep = {k: getattr(tuned, k) for k in ("seed", "buffer_size", "batch_size", "learning_starts", "train_freq",
                                           "gradient_steps", "target_update_interval", "double_dqn", "epsilon_end",
                                           "exploration_fraction", "hidden", "torch_threads")}
    return DQNConfig.underwater(**{**keep, **overrides})


def underwater_rows() -> list[Experiment]:
    return [
        Experiment(
            robot="underwater", algo="ppo", env_id=ENV_ID, wrappers=SCALED, config=ppo_config(), total_steps=600_000,
            notes="Source PPO settings (actor lr 3e-4, critic lr 1e-3, gamma 0.99, clip 0.2) with the rollout of the "
                  "SB3 learnability check (8 envs x 512 steps, minibatch 256, 10 epochs, entropy 0.01), a linear "
                  "learning-rate decay and rewards scaled by 0.01 while training."),
        Experiment(
            robot="underwater", algo="dqn", env_id=ENV_ID, wrappers=SCALED, config=dqn_config(), total_steps=700_000,
            notes="DQN tuned for the robot: gamma 0.99 (the landing is 200-300 steps away), Double DQN, lr 5e-4, "
                  "[128, 128], a hard target copy every 1000 steps, epsilon 1 -> 0.02 over 20% of training, "
                  "rewards scaled by 0.01 while training. The checkpoint: 400k steps, then resumed to 700k "
                  "(at 400k it landed but 20% on the flag; soft-landing success in training was still rising)."),
        Experiment(
            robot="underwater", algo="dqn", task="source", env_id=ENV_ID, wrappers=SCALED, config=source_dqn_config(),
            total_steps=150_000,
            notes="The source's DQN preset (lr 0.002, gamma 0.9, epsilon_start 0.9), all else as underwater_dqn; "
                  "150k steps (the shared machine's budget)."),
        Experiment(
            robot="underwater", algo="dqn", task="source_gamma", env_id=ENV_ID, wrappers=SCALED,
            config=source_dqn_config(gamma=0.99), total_steps=150_000,
            notes="The source's DQN preset with only gamma raised from 0.9 to 0.99; 150k steps."),
        Experiment(
            robot="underwater", algo="ppo_sil", env_id=ENV_ID, wrappers=SCALED, config=ppo_config(sil=SILConfig()),
            total_steps=600_000,
            notes="The tuned PPO row plus self-imitation with the mobile-robot source's SIL settings (002, 3.3)."),
        Experiment(
            robot="underwater", algo="sac", env_id=CONTINUOUS_ID, wrappers=SCALED, total_steps=100_000,
            config=SACConfig(seed=0, buffer_size=200_000, learning_starts=5000, torch_threads=1),
            notes="SAC defaults ([256, 256], lr 3e-4, gamma 0.99, batch 256, learned temperature) on the continuous "
                  "thrusters, 5000 random steps first, rewards scaled by 0.01 while training."),
        Experiment(
            robot="underwater", algo="td3", env_id=CONTINUOUS_ID, wrappers=SCALED, total_steps=100_000,
            config=TD3Config(seed=0, buffer_size=200_000, learning_starts=5000, torch_threads=1),
            notes="TD3 defaults ([256, 256], lr 1e-3, policy delay 2, smoothing noise 0.2) on the continuous "
                  "thrusters, 5000 random steps first, rewards scaled by 0.01 while training."),
    ]


for _row in underwater_rows():
    register(_row)


def manual_scoreboard(env, seed: int = 2000, show: bool = True):
    """Chapter 04's manual-control panel with a running score: every episode you fly is
    counted, so your own success rate can sit beside the agents' (the source's keyboard row).

    ``env`` must be made with ``render_mode="rgb_array"``. Returns the panel; its ``scores``
    list holds one ``{"success", "return", "crashed"}`` dict per finished episode, and
    ``panel.summary()`` their success rate and mean return.
    """
    from course_lib.controllers.manual import ManualPanel

    class ScoredPanel(ManualPanel):
        def __init__(self, *args, **kwargs):
            self.scores: list[dict] = []
            super().__init__(*args, **kwargs)

        def tick(self) -> None:
            was_done = self.done
            super().tick()
            if self.done and not was_done:  # an episode just ended: count it
                self.scores.append({"success": bool(self.info["success"]), "return": float(self.total),
                                    "crashed": bool(self.info["crashed"])})
                s = self.summary()
                self.status.value += (f"<br>your score: {s['episodes']} episodes, success "
                                      f"{s['success_rate']:.0%}, mean return {s['mean_return']:.1f}")

        def summary(self) -> dict:
            n = len(self.scores)
            return {"episodes": n,
                    "success_rate": sum(s["success"] for s in self.scores) / n if n else float("nan"),
                    "mean_return": sum(s["return"] for s in self.scores) / n if n else float("nan")}

    return ScoredPanel(env, seed=seed, show=show)


def episode_frames(policy, env, seed: int, every: int = 5, max_frames: int = 80,
                   deterministic: bool = True) -> tuple[list, dict]:
    """Run one episode; return every ``every``-th rendered frame and the final info."""
    obs, info = env.reset(seed=seed)
    frames, t, done = [env.render()], 0, False
    while not done:
        action = policy.act(obs, deterministic=deterministic) if hasattr(policy, "act") else policy(obs)
        obs, _, terminated, truncated, info = env.step(action)
        done, t = terminated or truncated, t + 1
        if t % every == 0 or done:
            frames.append(env.render())
    if len(frames) > max_frames:  # keep the animation small: thin evenly, keep the last frame
        keep = np.linspace(0, len(frames) - 1, max_frames).round().astype(int)
        frames = [frames[i] for i in keep]
    return frames, info


def animate(frames, interval_ms: int = 100, width_in: float = 5.0):
    """A matplotlib animation of rendered frames (``HTML(anim.to_jshtml())`` in a notebook)."""
    import matplotlib.pyplot as plt
    from matplotlib import animation

    h, w = frames[0].shape[:2]
    fig, ax = plt.subplots(figsize=(width_in, width_in * h / w), dpi=60)
    ax.set_axis_off()
    fig.subplots_adjust(0, 0, 1, 1)
    image = ax.imshow(frames[0])

    def show(i):
        image.set_data(frames[i])
        return [image]

    anim = animation.FuncAnimation(fig, show, frames=len(frames), interval=interval_ms, blit=True)
    plt.close(fig)
    return anim


def demo(out_dir, algo: str = "ppo", total_steps: int = 20_000) -> dict:
    """For the headless ``python -m course_lib demo``: load the pretrained policy of ``algo``
    (or, without one, train ``total_steps`` steps), then write its learning curve
    (``underwater_<algo>_curve.png``) and one landing (``underwater_<algo>.gif``) to ``out_dir``."""
    import matplotlib

    matplotlib.use("Agg")
    from pathlib import Path

    import matplotlib.pyplot as plt

    from course_lib.agents import load_policy
    from course_lib.agents.checkpoint import read_checkpoint
    from course_lib.viz.curves import plot_returns

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    exp = get("underwater", algo)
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
    env = gym.make(ENV_ID, render_mode="rgb_array")
    frames, info = episode_frames(policy, env, seed=1000, deterministic=algo.startswith("dqn"))
    anim = animate(frames)
    from matplotlib.animation import PillowWriter

    anim.save(out / f"underwater_{algo}.gif", writer=PillowWriter(fps=10))
    return {"policy": source, "success": bool(info["success"]), "files": [f"underwater_{algo}_curve.png",
                                                                           f"underwater_{algo}.gif"]}

