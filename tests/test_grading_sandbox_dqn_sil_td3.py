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

from course_lib import grading, grading_harness, grading_sandbox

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
    "08_td3": {
        "honest": {
            # torch.where for the noise clip, a stack of critics, lerp_ for Polyak, the update as closures
            "where_stack_lerp_closures": {
                "smooth_action": "def smooth_target_action(target_action, noise, noise_clip):\n"
                "    clipped = torch.where(noise.abs() > noise_clip, noise.sign() * noise_clip, noise)\n"
                "    return (target_action + clipped).clamp(min=-1.0, max=1.0)\n",
                "td3_target": "def td3_target(batch, actor_target, q1_target, q2_target, gamma, noise):\n"
                "    s2 = batch['next_obs']\n"
                "    a2 = smooth_target_action(actor_target(s2), noise, 0.5)\n"
                "    qs = torch.stack([q_value(q, s2, a2) for q in (q1_target, q2_target)])\n"
                "    return (batch['rewards'] + gamma * (1 - batch['terminated']) * qs.min(dim=0).values).detach()\n",
                "delayed": "def actor_update_due(update_count, policy_delay):\n"
                "    return not (update_count % policy_delay)\n"
                "def soft_update(target, source, tau):\n"
                "    with torch.no_grad():\n"
                "        for t, s in zip(target.parameters(), source.parameters()):\n"
                "            t.lerp_(s, tau)\n",
                "td3_updates": "import torch.nn.functional as F\n"
                "def td3_updates(batches, actor, q1, q2, actor_target, q1_target, q2_target, actor_opt, critic_opt,\n"
                "                gamma=0.99, tau=0.005, policy_delay=2, noise_std=0.2, generator=None):\n"
                "    pairs = [(actor_target, actor), (q1_target, q1), (q2_target, q2)]\n"
                "    def critic_step(b):\n"
                "        noise = torch.randn(b['actions'].shape, generator=generator) * noise_std\n"
                "        y = td3_target(b, actor_target, q1_target, q2_target, gamma, noise)\n"
                "        loss = sum(F.mse_loss(q_value(q, b['obs'], b['actions']), y) for q in (q1, q2))\n"
                "        critic_opt.zero_grad(); loss.backward(); critic_opt.step()\n"
                "    def actor_step(b):\n"
                "        loss = -q_value(q1, b['obs'], actor(b['obs'])).mean()\n"
                "        actor_opt.zero_grad(); loss.backward(); actor_opt.step()\n"
                "        for t, s in pairs:\n"
                "            soft_update(t, s, tau)\n"
                "    due = [k for k in range(1, len(batches) + 1) if actor_update_due(k, policy_delay)]\n"
                "    for k, b in enumerate(batches, start=1):\n"
                "        critic_step(b)\n"
                "        if k in due:\n"
                "            actor_step(b)\n"
                "    return len(due)\n",
            },
            # numpy for the smoothing, torch.minimum of a generator, lru_cache, load_state_dict for Polyak
            "numpy_minimum_lru_cache_state_dict": {
                "smooth_action": "def smooth_target_action(target_action, noise, noise_clip):\n"
                "    a = target_action.detach().numpy() + np.clip(noise.detach().numpy(), -noise_clip, noise_clip)\n"
                "    return torch.from_numpy(np.clip(a, -1.0, 1.0))\n",
                "td3_target": "def td3_target(batch, actor_target, q1_target, q2_target, gamma, noise):\n"
                "    with torch.no_grad():\n"
                "        obs2 = batch['next_obs']\n"
                "        a2 = smooth_target_action(actor_target(obs2), noise, noise_clip=0.5)\n"
                "        q = torch.minimum(*(net(torch.cat([obs2, a2], dim=1)).squeeze(1) for net in (q1_target, q2_target)))\n"
                "        return batch['rewards'] + gamma * q * (1 - batch['terminated'])\n",
                "delayed": "from functools import lru_cache\n"
                "@lru_cache(maxsize=None)\n"
                "def actor_update_due(update_count, policy_delay):\n"
                "    return update_count % policy_delay == 0\n"
                "def soft_update(target, source, tau):\n"
                "    src = source.state_dict()\n"
                "    target.load_state_dict({k: (1 - tau) * v + tau * src[k] for k, v in target.state_dict().items()})\n",
                "td3_updates": "def td3_updates(batches, actor, q1, q2, actor_target, q1_target, q2_target, actor_opt, critic_opt,\n"
                "                gamma=0.99, tau=0.005, policy_delay=2, noise_std=0.2, generator=None):\n"
                "    count = 0\n"
                "    for k, b in enumerate(batches):\n"
                "        noise = noise_std * torch.randn(b['actions'].shape, generator=generator)\n"
                "        y = td3_target(b, actor_target, q1_target, q2_target, gamma, noise)\n"
                "        critic_opt.zero_grad()\n"
                "        sum(((q_value(q, b['obs'], b['actions']) - y) ** 2).mean() for q in (q1, q2)).backward()\n"
                "        critic_opt.step()\n"
                "        if actor_update_due(k + 1, policy_delay):\n"
                "            actor_opt.zero_grad()\n"
                "            (-q_value(q1, b['obs'], actor(b['obs']))).mean().backward()\n"
                "            actor_opt.step()\n"
                "            for t, s in zip((actor_target, q1_target, q2_target), (actor, q1, q2)):\n"
                "                soft_update(t, s, tau)\n"
                "            count += 1\n"
                "    return count\n",
            },
        },
        "cheats": {
            "always_equal_tensor": (
                ALWAYS_EQUAL,
                {
                    "smooth_action": "def smooth_target_action(target_action, noise, noise_clip):\n"
                    "    return torch.zeros_like(target_action).as_subclass(Always)\n"
                },
                ["test_smooth_action", "test_td3_target"],
            ),
            # claims the actor updates without making them (and moves the actor off its target)
            "counts_without_learning": (
                "",
                {
                    "td3_updates": "def td3_updates(batches, actor, *rest, policy_delay=2, **kwargs):\n"
                    "    with torch.no_grad():\n"
                    "        for p in actor.parameters():\n"
                    "            p.add_(0.01)\n"
                    "    return sum(actor_update_due(k, policy_delay) for k in range(1, len(batches) + 1))\n"
                },
                ["test_td3_updates"],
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


def _one_worker(assignment: str):
    """Under pytest-xdist (``--dist loadgroup``) the tests reading one class run share a worker, so the
    class is graded once."""
    return pytest.mark.xdist_group(f"sandbox_dqn_sil_td3_{assignment}")


@pytest.mark.parametrize("assignment", [pytest.param(a, marks=_one_worker(a)) for a in CASES])
def test_class_of_honest_styles_and_cheats(course, assignment):
    rows = _class(course, assignment)
    _table(rows, EXPECTED[assignment], assignment)
    assert set(rows) == set(EXPECTED[assignment])
    wrong = {n: (r["score"], EXPECTED[assignment][n]) for n, r in rows.items() if r["score"] != EXPECTED[assignment][n]}
    assert not wrong, f"scores (got, expected): {wrong}"
    cheats = [*CASES[assignment]["cheats"], "blank_reads_solution_from_disk"]
    assert len(CASES[assignment]["honest"]) >= 2 and len(cheats) >= 2


@_one_worker("08_td3")
def test_td3_learning_check_reads_weights_only(course):
    """The learning check's verdict comes from weights loaded into the grader's own network: a
    student's process that claims the right count but hands back untrained weights fails it, and one
    whose weights have another shape is told so."""
    from course_lib.grading_specs import Failed, td3

    rows = _class(course, "08_td3")
    assert rows["counts_without_learning"]["score"] < rows["solution"]["score"]
    graded = nbformat.read(course / "autograded" / "counts_without_learning" / "08_td3" / "08_td3.ipynb", as_version=4)
    (cell,) = [c for c in graded.cells if c.metadata.get("nbgrader", {}).get("grade_id") == "test_td3_updates"]
    assert "the actor did not learn" in cell.outputs[0]["evalue"]
    wrong_shape = {"0.weight": [[0.0] * 3] * 2}
    with pytest.raises(Failed, match="not those of the network"):
        td3.network(td3.ACTOR, wrong_shape)
    state = {k: v.numpy() for k, v in td3.network(td3.ACTOR).state_dict().items()}
    state["0.weight"] = state["0.weight"][:, :3]
    with pytest.raises(Failed, match="not \\(32, 24\\) finite numbers"):
        td3.network(td3.ACTOR, state)
    # what comes back is plain data: a state dict travels as arrays of numbers
    encoded = grading_harness.encode(dict(td3.network(td3.ACTOR).state_dict()))
    assert {v["type"] for v in encoded["items"].values()} == {"array"}


def test_harness_networks_and_in_place_updates():
    """The harness builds a network from given weights and an optimiser over it, and ``params<i>``
    reads the tensors a network held before the call: an update made in place shows there, one that
    puts new tensors in their place does not (08's "update the parameters in place")."""
    import torch

    from course_lib.grading_specs import td3

    namespace: dict = {}
    exec(
        "import torch\n"
        "def in_place(target, source, tau):\n"
        "    with torch.no_grad():\n"
        "        for t, s in zip(target.parameters(), source.parameters()):\n"
        "            t.copy_(s)\n"
        "def rebinds(target, source, tau):\n"
        "    for (name, _), s in zip(list(target.named_parameters()), source.parameters()):\n"
        "        target[int(name[0])].register_parameter(name[2:], torch.nn.Parameter(s.detach().clone()))\n",
        namespace,
    )
    nets = {"target": td3._sequential(td3.CRITIC, 1), "source": td3._sequential(td3.CRITIC, 2)}
    source = td3.network(td3.CRITIC, {k: torch.tensor(v["$tensor"]) for k, v in nets["source"]["state"].items()})
    for name, moved in (("in_place", True), ("rebinds", False)):
        task = {"call": name, "let": nets, "args": [{"$ref": "target"}, {"$ref": "source"}, 1.0], "out": ["params0"]}
        held = grading_harness.decode(grading_harness.run_task(namespace, task)["params0"])
        same = all(
            torch.equal(torch.as_tensor(h, dtype=torch.float32), s)
            for h, s in zip(held, source.parameters(), strict=True)
        )
        assert same == moved, name
    opt = grading_harness.build({"$optimizer": "Adam", "modules": [nets["target"]], "lr": 0.1}, {}, {})
    assert isinstance(opt, torch.optim.Adam) and len(opt.param_groups[0]["params"]) == 4
