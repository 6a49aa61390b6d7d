"""The reference agents (DQN, PPO, PPO+SIL, SAC, TD3) and the shared pieces they are built from.

    from course_lib.agents import PPO, PPOConfig, SILConfig
    agent = PPO("CartPole-v1", PPOConfig(seed=0))            # an env id or an env instance
    log = agent.learn(total_steps=50_000, callback=None)     # progress bar; returns a TrainingLog
    agent.save("run.pt")
    policy = course_lib.load_policy("run.pt")                # or load_policy("run.pt", env) to check spaces
    action = policy.act(obs, deterministic=True)

PPO with self-imitation is ``PPO(env, PPOConfig(sil=SILConfig()))`` (``sil.py``).
Modules: ``networks``, ``buffers``, ``normalizers``, ``logs``, ``checkpoint``, ``policy``,
``base`` (shared plumbing) and one per algorithm: ``dqn``, ``ppo``, ``sil``, ``sac``, ``td3``.
"""
from course_lib.agents.base import Agent, AgentConfig, TrainingDiverged
from course_lib.agents.dqn import DQN, DQNConfig
from course_lib.agents.logs import TrainingLog
from course_lib.agents.policy import Policy, load_policy
from course_lib.agents.ppo import PPO, PPOConfig
from course_lib.agents.sac import SAC, SACConfig
from course_lib.agents.sil import SILConfig
from course_lib.agents.td3 import TD3, TD3Config

__all__ = ["Agent", "AgentConfig", "DQN", "DQNConfig", "PPO", "PPOConfig", "SAC", "SACConfig", "SILConfig",
           "TD3", "TD3Config", "TrainingDiverged", "TrainingLog", "Policy", "load_policy"]
