"""A running mean/std observation normaliser.

Source [sources: parallel robots] section 7.2: "Always normalize observations to roughly
[-1, 1] or zero mean with unit variance ... Use a running mean/std normalizer". Positions in
metres and velocities in m/s have very different scales; the network sees
``clip((obs - mean) / sqrt(var + eps), -clip, clip)`` instead.

The statistics are updated from every observation the agent collects while training
(Chan et al.'s parallel algorithm, so a batch of environments updates them at once),
saved in the checkpoint, and frozen in a loaded policy.

The class lives with the observation wrappers (:mod:`course_lib.envs.wrappers.observation`),
so that the envs' ``ObservationNormalization`` uses the same statistics without importing the agents.
"""

from __future__ import annotations

from course_lib.envs.wrappers.observation import RunningMeanStd

__all__ = ["RunningMeanStd"]
