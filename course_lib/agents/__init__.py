"""The reference agents (DQN, REINFORCE, PPO, PPO+SIL, SAC, TD3) and the shared pieces they are built from.

    from course_lib.agents import PPO, PPOConfig, SILConfig
    agent = PPO("CartPole-v1", PPOConfig(seed=0))            # an env id, an env instance or a factory
    log = agent.learn(total_steps=50_000, callback=None)     # progress bar; returns a TrainingLog
    agent.save("run.pt")
    policy = course_lib.load_policy("run.pt")                # load_policy("run.pt", env) also checks spaces
    action = policy.act(obs, deterministic=True)

- PPO with self-imitation: ``PPO(env, PPOConfig(sil=SILConfig()))`` (``sil.py``).
- The robots' sources' settings live with their rows (``course_lib/experiments/<robot>.py``:
  ``humanoid.SOURCE_PPO``, ``underwater.SOURCE_PPO``, ``underwater.SOURCE_DQN``); ``SACConfig()``'s
  defaults are the Stewart source's.
- Long runs: ``agent.learn(N, checkpoint="run.pt", checkpoint_every=10_000, resume=True)``
  saves atomically every 10k steps and, started again, continues from the file;
  ``PPO.load("run.pt")`` rebuilds an agent (config, step count, optimiser, normaliser, log).
- A loss or parameter that turns NaN raises ``TrainingDiverged`` naming the step and the
  quantity; the last checkpoint stays as it was.
- ``callback(agent)`` runs after every iteration (a PPO rollout, or 1000 off-policy steps);
  returning ``False`` stops training.

Modules: ``networks``, ``buffers``, ``normalizers``, ``logs``, ``checkpoint``, ``policy``,
``base`` (the shared plumbing) and one per algorithm: ``dqn``, ``reinforce`` (chapter 05's teaching
algorithm), ``ppo``, ``sil``, ``sac``, ``td3``.
Plots of the training log: ``course_lib.viz.curves``.
"""

from course_lib.agents.base import Agent, AgentConfig, TrainingDiverged
from course_lib.agents.dqn import DQN, DQNConfig
from course_lib.agents.logs import TrainingLog
from course_lib.agents.policy import Policy, load_policy
from course_lib.agents.ppo import PPO, PPOConfig
from course_lib.agents.reinforce import REINFORCE, REINFORCEConfig
from course_lib.agents.sac import SAC, SACConfig
from course_lib.agents.sil import SILConfig
from course_lib.agents.td3 import TD3, TD3Config

__all__ = [
    "Agent",
    "AgentConfig",
    "DQN",
    "DQNConfig",
    "PPO",
    "PPOConfig",
    "REINFORCE",
    "REINFORCEConfig",
    "SAC",
    "SACConfig",
    "SILConfig",
    "TD3",
    "TD3Config",
    "TrainingDiverged",
    "TrainingLog",
    "Policy",
    "load_policy",
]
