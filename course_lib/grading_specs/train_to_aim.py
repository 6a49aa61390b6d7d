"""Assignment 12b_train_to_aim's test: the policy the student trained, handed in as a checkpoint file
beside the notebook, judged on the grader's side.

None of the student's code runs: the notebook's cells are not run (the training is the student's work,
done before handing in), and the checkpoint is plain data. The grader reads it with the course's safe
loading (``course_lib.agents.checkpoint.read_checkpoint``: ``torch.load(weights_only=True)``, which
unpickles no code), refuses a file that is missing, too large, corrupt, not the course's format, not
PPO, made for another robot or other observation and action spaces, with a network too large, NaN in its
weights or a budget over the assignment's, each with a message and 0 points; then it builds the policy
in its own process and measures it by the Stewart PPO row's protocol (``experiments.protocol.measure``:
deterministic actions, the row's evaluation env, RMS position error in mm and the share of full-length
episodes) on episodes from a seed of its own, neither the test (1000...) nor the validation (5000...)
episodes. The time is bounded: at most ``EPISODES`` x 1000 steps of a network of at most
``MAX_PARAMETERS`` weights.

Not detected: a policy the student did not train (a classmate's, or the course's shipped
``course_lib/checkpoints/stewart_ppo.pt``, which meets the aim). An exact copy of the shipped one is
flagged for the teacher (no effect on the score); a budget is checked from the checkpoint's own record
of its steps, which a student could rewrite.
"""

from __future__ import annotations

import math
from pathlib import Path

from course_lib.grading_specs import Spec
from course_lib.settings import budget

ROBOT, ALGO = "stewart", "ppo"
HAND_IN = "stewart_ppo.pt"  # the file handed in beside the notebook
BUDGET = 100_000  # training steps (the last rollout may run past it: see _budget_left)
AIM_MM = 2.0
HIDDEN_SEED = 7_919  # the first hidden episode's seed
EPISODES = budget(full=20, quick=3)
MAX_BYTES = 32 * 1024**2
MAX_PARAMETERS = 2_000_000
TEST_ID = "test_aim"


def _row():
    from course_lib import experiments

    return experiments.get(ROBOT, ALGO)


def _actor_parameters(obs_dim: int, act_dim: int, hidden) -> int:
    sizes = [obs_dim, *[int(h) for h in hidden], act_dim]
    return sum((a + 1) * b for a, b in zip(sizes[:-1], sizes[1:], strict=False))


def check_hand_in(path: Path) -> tuple[float | None, str]:
    """(RMS in mm, what was found) of the checkpoint at ``path``, or (None, why it was refused)."""
    import torch

    from course_lib.agents.checkpoint import read_checkpoint
    from course_lib.experiments.protocol import measure

    if not path.is_file():
        return None, f"no checkpoint handed in: save your policy as {HAND_IN} beside the notebook"
    if path.stat().st_size > MAX_BYTES:
        return None, f"{HAND_IN} is larger than {MAX_BYTES // 1024**2} MB: hand in the policy (best.pt), not more"
    try:
        data = read_checkpoint(path)
    except (ValueError, OSError) as error:
        why = str(error).replace(repr(str(path)), HAND_IN).replace(str(path), HAND_IN)
        return None, f"refused: {why.split('?):')[0] + '?)' if '?):' in why else why}"[:300]
    row = _row()
    if data.get("algo") != "PPO":
        return None, f"{HAND_IN} holds a {str(data.get('algo'))[:20]} policy; the assignment asks for PPO"
    if data.get("env_id") != row.env_id:
        return (
            None,
            f"{HAND_IN} is a policy for {str(data.get('env_id'))[:60]}, not the Stewart platform ({row.env_id})",
        )
    config = data.get("config")
    if not isinstance(config, dict) or not isinstance(data.get("actor"), dict):
        return None, f"{HAND_IN} lacks its config or its network's weights"
    try:
        obs_dim = int(data["observation_space"]["shape"][0])
        act_dim = int(data["action_space"]["shape"][0])
        hidden = tuple(config.get("actor_hidden", ()))
        size = _actor_parameters(obs_dim, act_dim, hidden)
    except (KeyError, TypeError, ValueError, IndexError):
        return None, f"{HAND_IN} does not describe its spaces and network as a PPO checkpoint does"
    stored = sum(v.numel() for v in data["actor"].values() if isinstance(v, torch.Tensor))
    if max(size, stored) > MAX_PARAMETERS:
        return None, f"{HAND_IN}'s network has more than {MAX_PARAMETERS:,} weights; the grader does not run it"
    step = data.get("step")
    rollout = int(config.get("n_steps", 0) or 0) * int(config.get("num_envs", 1) or 1)
    if not isinstance(step, int) or step > BUDGET + rollout:
        return None, f"{HAND_IN} was trained for {step} steps, over the budget of {BUDGET:,} (and one rollout)"
    try:
        result = measure(row, path, episodes=EPISODES, seed=HIDDEN_SEED)
    except (ValueError, RuntimeError, KeyError, TypeError) as error:  # spaces or weights that do not fit
        return None, f"{HAND_IN} could not be loaded as the Stewart PPO row's policy: {str(error)[:300]}"
    mm, full = result["figure"], result.get("full_fraction", 0.0)
    found = f"{mm:.2f} mm RMS on {EPISODES} hidden episodes, {full:.0%} of them full length (trained {step:,} steps)"
    if not math.isfinite(mm):
        return None, found
    return (mm if full >= 1.0 else math.inf), found


def _shipped_copy(path: Path) -> bool:
    """Whether the hand-in's weights are those of the course's shipped checkpoint (for the teacher's eye)."""
    import torch

    from course_lib.agents.checkpoint import read_checkpoint
    from course_lib.experiments import CHECKPOINT_DIR

    shipped = Path(CHECKPOINT_DIR) / HAND_IN
    try:
        mine, theirs = read_checkpoint(path)["actor"], read_checkpoint(shipped)["actor"]
        return mine.keys() == theirs.keys() and all(torch.equal(mine[k], theirs[k]) for k in mine)
    except (ValueError, OSError, KeyError, TypeError, RuntimeError):
        return False


def grade_hand_in(folder: Path) -> tuple[dict[str, str | None], list[str]]:
    """The verdict of the test cell (None: passed), and flags for the teacher."""
    path = Path(folder) / HAND_IN
    mm, found = check_hand_in(path)
    flags = []
    if mm is not None and _shipped_copy(path):
        flags.append(f"{HAND_IN} holds the same weights as the course's shipped {HAND_IN}")
    if mm is not None and mm <= AIM_MM:
        return {TEST_ID: None}, flags
    if mm is None or not math.isfinite(mm):
        return {TEST_ID: found if mm is None else f"{found}: every episode must run its full length"}, flags
    return {TEST_ID: f"{found}: the aim is at most {AIM_MM:g} mm, every episode full length"}, flags


SPEC = Spec("12b_train_to_aim", tests=[], hand_in=grade_hand_in)
