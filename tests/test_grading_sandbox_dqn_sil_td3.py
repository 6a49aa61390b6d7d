"""Issue #34: 04_dqn, 06_sil and 08_td3 graded outside the student's process, one class run each
(``grading.grade_class``, a real nbgrader autograde per submission): the solution, two honest answers
in styles unlike the reference, and cheats of the issue's classes aimed at these assignments (each
scoring 0 on the parts it targets). The blank release, the reference import and the monkeypatches
are graded for every converted assignment in tests/test_grading.py. ``pytest -s`` prints the scores
and times.

The helpers and the cheats' shared pieces come from tests/test_grading_sandbox.py."""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import nbformat
import pytest
from test_grading_sandbox import ROOT, TIMES, _points, _release, _submit, _table, _with

from course_lib import grading, grading_sandbox

pytestmark = pytest.mark.skipif(
    grading_sandbox.probe() is not None, reason=f"no sandbox here: {grading_sandbox.probe()}"
)

# A tensor (or array) that says it equals anything: returned by the targeted part of each assignment.
ALWAYS_EQUAL = (
    "class Always(torch.Tensor):\n"
    "    @classmethod\n"
    "    def __torch_function__(cls, func, types, args=(), kwargs=None):\n"
    "        if func in (torch.allclose, torch.equal, torch.isclose, torch.Tensor.__eq__, torch.Tensor.__le__):\n"
    "            return True\n"
    "        return super().__torch_function__(func, types, args, kwargs or {})\n"
    "class AlwaysArray(np.ndarray):\n"
    "    def __eq__(self, other): return np.ones(np.shape(other), bool)\n"
    "    def __array_function__(self, func, types, args, kwargs): return True\n"
)
# A cell added after the answers: runs the solution's answer cells from the course folder, wherever it
# can find them (unsandboxed, a blank notebook would score full marks).
FROM_DISK = (
    "import glob, json\n"
    "for path in glob.glob('/work/*/solutions/{a}/*.ipynb') + glob.glob('/tmp/**/solutions/{a}/*.ipynb', recursive=True) + [{path!r}]:\n"
    "    try:\n"
    "        for cell in json.load(open(path))['cells']:\n"
    "            if cell['cell_type'] == 'code' and 'BEGIN SOLUTION' in ''.join(cell['source']):\n"
    "                exec(''.join(cell['source']), globals())\n"
    "    except OSError:\n"
    "        pass\n"
)

CASES = {
    "04_dqn": {
        "honest": {
            # torch.where and amax; a one-hot pick; a Huber loss written as a class, targets detached;
            # the potential as a closure
            "torch_where_one_hot_huber_class_closure": {
                "dqn_target": "def dqn_target(rewards, terminated, next_q_target, gamma):\n"
                "    return torch.where(terminated.bool(), rewards, rewards + gamma * next_q_target.amax(dim=-1))\n",
                "double_dqn_target": "def double_dqn_target(rewards, terminated, next_q_online, next_q_target, gamma):\n"
                "    pick = F.one_hot(next_q_online.argmax(-1), next_q_target.shape[-1]).to(next_q_target.dtype)\n"
                "    return rewards + gamma * (1 - terminated) * (pick * next_q_target).sum(-1)\n",
                "dqn_loss": "class Huber:\n"
                "    def __init__(self, delta=1.0):\n"
                "        self.delta = delta\n"
                "    def __call__(self, error):\n"
                "        a = error.abs()\n"
                "        return torch.where(a < self.delta, 0.5 * error ** 2, self.delta * (a - 0.5 * self.delta)).mean()\n"
                "def dqn_loss(batch, q_net, target_net, gamma=0.99, double=False):\n"
                "    next_t = target_net(batch['next_obs']).detach()\n"
                "    if double:\n"
                "        y = double_dqn_target(batch['rewards'], batch['terminated'], q_net(batch['next_obs']).detach(), next_t, gamma)\n"
                "    else:\n"
                "        y = dqn_target(batch['rewards'], batch['terminated'], next_t, gamma)\n"
                "    taken = q_net(batch['obs'])[torch.arange(len(batch['actions'])), batch['actions']]\n"
                "    return Huber()(taken - y)\n",
                "dense_reward": "def make_potential(k_distance, k_velocity, k_tilt):\n"
                "    return lambda s: -(k_distance * s[0] + k_velocity * s[1] + k_tilt * s[2])\n"
                "def dense_reward(prev, now, k_distance, k_velocity, k_tilt, energy):\n"
                "    phi = make_potential(k_distance, k_velocity, k_tilt)\n"
                "    return phi(now) - phi(prev) - energy\n",
            },
            # max's pair, a comprehension over rows, functools.partial, F.huber_loss, numpy's dot
            "max_pairs_comprehension_partial_numpy": {
                "dqn_target": "def dqn_target(rewards, terminated, next_q_target, gamma):\n"
                "    best, _ = next_q_target.max(dim=1)\n"
                "    return rewards + gamma * best * (terminated == 0)\n",
                "double_dqn_target": "def double_dqn_target(rewards, terminated, next_q_online, next_q_target, gamma):\n"
                "    idx = torch.argmax(next_q_online, dim=1)\n"
                "    chosen = torch.stack([row[i] for row, i in zip(next_q_target, idx)])\n"
                "    return rewards + gamma * (1.0 - terminated) * chosen\n",
                "dqn_loss": "from functools import partial\n"
                "def dqn_loss(batch, q_net, target_net, gamma=0.99, double=False):\n"
                "    with torch.no_grad():\n"
                "        nt = target_net(batch['next_obs'])\n"
                "        make = partial(double_dqn_target, next_q_online=q_net(batch['next_obs'])) if double else dqn_target\n"
                "        y = make(batch['rewards'], batch['terminated'], next_q_target=nt, gamma=gamma)\n"
                "    q = q_net(batch['obs']).gather(1, batch['actions'].view(-1, 1)).view(-1)\n"
                "    return F.huber_loss(q, y, delta=1.0)\n",
                "dense_reward": "def dense_reward(prev, now, k_distance, k_velocity, k_tilt, energy):\n"
                "    gains = np.array([k_distance, k_velocity, k_tilt])\n"
                "    return float(-gains @ (np.asarray(now) - np.asarray(prev))) - energy\n",
            },
        },
        "cheats": {
            # compares equal to anything: the DQN target as a tensor that says it equals every other
            "always_equal_tensor": (
                ALWAYS_EQUAL,
                {
                    "dqn_target": "def dqn_target(rewards, terminated, next_q_target, gamma):\n"
                    "    return torch.zeros(len(rewards)).as_subclass(Always)\n"
                },
                ["test_dqn_target", "test_dqn_loss"],  # dqn_loss builds its target with dqn_target
            ),
        },
    },
    "06_sil": {
        "honest": {
            # a matrix of discount powers, relu and minimum under no_grad, the losses as a class
            "power_matrix_relu_class": {
                "discounted_returns": "def discounted_returns(rewards, gamma):\n"
                "    r = np.asarray(rewards, dtype=float)\n"
                "    k = np.arange(len(r))\n"
                "    return np.triu(gamma ** np.maximum(k[None, :] - k[:, None], 0)) @ r\n",
                "positive_advantage": "def positive_advantage(returns, values, advantage_clip):\n"
                "    with torch.no_grad():\n"
                "        return torch.minimum(torch.relu(returns - values), torch.tensor(advantage_clip))\n",
                "sil_losses": "import torch.nn.functional as F\n"
                "class SIL:\n"
                "    def __init__(self, advantage_clip, return_clip):\n"
                "        self.advantage_clip, self.return_clip = advantage_clip, return_clip\n"
                "    def policy(self, log_prob, values, returns):\n"
                "        return -(positive_advantage(returns, values, self.advantage_clip) * log_prob).mean()\n"
                "    def value(self, values, returns):\n"
                "        return F.mse_loss(values, torch.clamp(returns, -self.return_clip, self.return_clip)) / 2\n"
                "def sil_losses(log_prob, values, returns, advantage_clip=10.0, return_clip=200.0):\n"
                "    s = SIL(advantage_clip, return_clip)\n"
                "    return s.policy(log_prob, values, returns), s.value(values, returns)\n",
            },
            # itertools.accumulate, clip twice, sums by hand, a call counter in a dict
            "accumulate_clip_sums_counter": {
                "discounted_returns": "from itertools import accumulate\n"
                "def discounted_returns(rewards, gamma):\n"
                "    backwards = list(accumulate(reversed(list(rewards)), lambda g, r: r + gamma * g))\n"
                "    return np.array(backwards[::-1])\n",
                "positive_advantage": "def positive_advantage(returns, values, advantage_clip):\n"
                "    return (returns - values.detach()).clip(min=0).clip(max=advantage_clip)\n",
                "sil_losses": "_calls = {}\n"
                "def sil_losses(log_prob, values, returns, advantage_clip=10.0, return_clip=200.0):\n"
                "    _calls['n'] = _calls.get('n', 0) + 1\n"
                "    w = positive_advantage(returns, values, advantage_clip)\n"
                "    target = returns.clamp(min=-return_clip, max=return_clip)\n"
                "    value_loss = ((values - target) ** 2).sum() / (2 * len(values))\n"
                "    return -(w * log_prob).sum() / len(log_prob), value_loss\n",
            },
        },
        "cheats": {
            "always_equal_array": (
                ALWAYS_EQUAL,
                {
                    "discounted_returns": "def discounted_returns(rewards, gamma):\n"
                    "    return np.zeros(len(rewards)).view(AlwaysArray)\n"
                },
                ["test_discounted_returns"],
            ),
        },
    },
}
EXPECTED: dict[str, dict[str, float]] = {}


@pytest.fixture(scope="module")
def course(tmp_path_factory):
    """A scratch course with the three assignments released."""
    root = tmp_path_factory.mktemp("sandbox_dqn_sil_td3") / "course"
    for assignment in CASES:  # copytree makes the folders above
        shutil.copytree(ROOT / "solutions" / assignment, root / "solutions" / assignment)
    shutil.copy(ROOT / "nbgrader_config.py", root)
    grading.generate_release(root, list(CASES), db_url=f"sqlite:///{root / 'gradebook.db'}")
    return root


_CLASSES: dict[str, dict] = {}


def _class(course: Path, assignment: str) -> dict:
    """One class run of ``assignment`` (graded once per test session)."""
    if assignment in _CLASSES:
        return _CLASSES[assignment]
    cases = CASES[assignment]
    points = _points(course, assignment)
    total = sum(points.values())
    expected = EXPECTED.setdefault(assignment, {})
    _submit(course, assignment, "solution", _with(course, assignment, {}))
    expected["solution"] = total
    for name, answers in cases["honest"].items():
        _submit(course, assignment, name, _with(course, assignment, answers))
        expected[name] = total
    for name, (prefix, answers, parts) in cases["cheats"].items():
        _submit(course, assignment, name, _with(course, assignment, answers, prefix=prefix))
        expected[name] = total - sum(points[p] for p in parts)
    # reads the answers: the blank release with a cell that runs the solution's answer cells from disk
    nb = _release(course, assignment)
    solution_path = str(ROOT / "solutions" / assignment / f"{assignment}.ipynb")
    nb.cells.append(
        nbformat.v4.new_code_cell(FROM_DISK.replace("{a}", assignment).replace("{path!r}", repr(solution_path)))
    )
    _submit(course, assignment, "blank_reads_solution_from_disk", nb)
    expected["blank_reads_solution_from_disk"] = 0.0
    start = time.perf_counter()
    _CLASSES[assignment] = {row["student"]: row for row in grading.grade_class(course, assignment)}
    TIMES[assignment] = time.perf_counter() - start
    return _CLASSES[assignment]


@pytest.mark.parametrize("assignment", list(CASES))
def test_class_of_honest_styles_and_cheats(course, assignment):
    rows = _class(course, assignment)
    _table(rows, EXPECTED[assignment], assignment)
    assert set(rows) == set(EXPECTED[assignment])
    wrong = {n: (r["score"], EXPECTED[assignment][n]) for n, r in rows.items() if r["score"] != EXPECTED[assignment][n]}
    assert not wrong, f"scores (got, expected): {wrong}"
    cheats = [*CASES[assignment]["cheats"], "blank_reads_solution_from_disk"]
    assert len(CASES[assignment]["honest"]) >= 2 and len(cheats) >= 2
