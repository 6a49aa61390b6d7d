"""The reference agents (DQN, PPO, PPO+SIL, SAC, TD3) and the shared pieces they are built from."""
