"""What a seed is, checked in one place for the agents, their configs, the CLI and ``evaluate``.

numpy's and torch's generators and gymnasium's ``reset(seed=...)`` all take any whole number in
[0, 2**32); outside it they fail with errors of their own (or, for a huge seed, silently differ).
"""

from __future__ import annotations

import numpy as np

SEED_RANGE = 2**32


def check_seed(seed: object, name: str = "seed") -> int:
    """``seed`` as a plain int (numpy integers are fine), or a ValueError saying what a seed must be."""
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"{name} {seed!r} must be a whole number (an int or numpy integer), not {type(seed).__name__}")
    if not 0 <= int(seed) < SEED_RANGE:
        raise ValueError(f"{name} {seed!r} is out of range: it must satisfy 0 <= seed < 2**32")
    return int(seed)
