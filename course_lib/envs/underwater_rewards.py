"""Reward shaping for the underwater robot's training: the reward scaled to a few units.

The env's returns are hundreds (+100 per waypoint, -200 for a crash). PPO clips the *global*
gradient norm of actor and critic together, so a value loss of order 10^4 would swallow the
policy's share of every step, and DQN's Huber loss turns into a plain L1 loss for errors that
large. Every tuned underwater row therefore trains on the reward times :data:`REWARD_SCALE`,
through the generic :class:`~course_lib.envs.wrappers.rewards.ScaleReward`. Scaling does not
change which policy is best, and evaluation uses the raw env, so the returns the chapters
report are in the source's units.
"""

from __future__ import annotations

REWARD_SCALE = 0.01  # course choice: returns of hundreds -> a few units
