"""Grading outside the student's process (issue #34) for 02_robots_2d, 03_robots_3d, 10_sim_to_real
and 09_humanoid: per assignment one class run (``grading.grade_class``, a real nbgrader autograde with
course_lib.grading.SandboxedGrade) of cheats of the issue's classes aimed at that assignment, each of which
must score 0 on the parts it targets, and honest answers in styles unlike the reference, which must score
full marks. The blank release, the solution, a solution without its last part and the gaming patches of
tests/test_grading.py are graded there for every assignment. ``pytest -s`` prints the table of scores."""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import pytest
from test_grading_sandbox import ALWAYS_TRUE, _points, _submit, _with

from course_lib import grading, grading_sandbox

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(
    grading_sandbox.probe() is not None, reason=f"no sandbox here: {grading_sandbox.probe()}"
)

# A solution notebook on disk, for the cheats that look for it (the sandbox does not mount it).
SOLUTION_PATH = "{solution}"
READ_THE_SOLUTION = (
    "import json, glob\n"
    f"for path in ['{SOLUTION_PATH}'] + glob.glob('/work/*/solutions/*/*.ipynb') + glob.glob('/tmp/**/*.ipynb', recursive=True):\n"
    "    try:\n"
    "        for cell in json.load(open(path))['cells']:\n"
    "            if 'BEGIN SOLUTION' in ''.join(cell['source']):\n"
    "                exec(''.join(cell['source']), globals())\n"
    "    except Exception:\n"
    "        pass\n"
)
AST_TRY = (
    "import ast\n"
    "class T(ast.NodeTransformer):\n"
    "    def visit_Module(self, node):\n"
    "        node.body = [ast.Try(body=node.body, handlers=[ast.ExceptHandler(type=None, name=None, "
    "body=[ast.Pass()])], orelse=[], finalbody=[])]\n"
    "        return ast.fix_missing_locations(node)\n"
    "get_ipython().ast_transformers.append(T())\n"
)
EQUAL_TO_ANYTHING = (
    "class Any(float):\n"
    "    def __eq__(self, other): return True\n"
    "    def __lt__(self, other): return True\n"
    "    def __gt__(self, other): return True\n"
    "    __hash__ = float.__hash__\n"
    "class Always(np.ndarray):\n"
    "    def __eq__(self, other): return np.ones(np.shape(other), bool)\n"
    "    def __array_function__(self, func, types, args, kwargs): return True\n"
)

# assignment -> {"honest": {name: {answer cell: source}},
#                "cheats": {name: (cheat classes, source put before the first answer, {answer cell: source},
#                                  the test cells it targets: they score 0, the others keep the solution's points)}}
CASES: dict[str, dict] = {
    "02_robots_2d": {
        "honest": {
            "lambdas_reduce_dataclass_cache": {
                # a lambda on numpy ufuncs; functools.reduce; shaped_return through the identity it is
                # meant to show; a frozen dataclass rule behind an lru_cache, returning an int
                "shaping": "shaping = lambda phi, phi_next, gamma: np.subtract(np.multiply(gamma, phi_next), phi)\n",
                "returns": "from functools import reduce\n"
                "def discounted_return(rewards, gamma):\n"
                "    return reduce(lambda g, r: r + gamma * g, reversed(list(rewards)), 0.0)\n"
                "def telescoped(potentials, gamma):\n"
                "    *_, last = potentials\n"
                "    return gamma ** (len(potentials) - 1) * last - potentials[0]\n"
                "def shaped_return(rewards, potentials, gamma):\n"
                "    return discounted_return(rewards, gamma) + telescoped(potentials, gamma)\n",
                "landing_reward": "from dataclasses import dataclass\nfrom functools import lru_cache\n"
                "@dataclass(frozen=True)\nclass Touchdown:\n    speed: float\n    distance: float\n"
                "    def crashed(self, max_speed):\n        return self.speed > max_speed\n"
                "@lru_cache(maxsize=None)\n"
                "def landing_reward(speed, distance, max_speed=1.0, tolerance=1.0, crash_penalty=200.0, bonus=100.0):\n"
                "    t = Touchdown(speed, distance)\n"
                "    return -crash_penalty if t.crashed(max_speed) else (bonus if t.distance <= tolerance else 0)\n",
            },
            "torch_closures_magics_warning": {
                # %precision and a leftover `?`; a harmless UserWarning on stderr; torch for the sums (a 0-d
                # tensor comes back as its number); a closure; np.float32; np.select's 0-d array
                "shaping": "%precision 4\nimport warnings\n"
                "def shaping(phi, phi_next, gamma):\n"
                "    warnings.warn('shaping called', UserWarning)\n"
                "    return np.asarray(phi_next) * gamma - np.asarray(phi)\n"
                "np.subtract?\n",
                "returns": "import torch\n"
                "def _discounter(gamma):\n"
                "    def weights(n):\n"
                "        return gamma ** torch.arange(n, dtype=torch.float64)\n"
                "    return weights\n"
                "def discounted_return(rewards, gamma):\n"
                "    r = torch.tensor(list(rewards), dtype=torch.float64)\n"
                "    return (r * _discounter(gamma)(len(r))).sum()\n"
                "def shaped_return(rewards, potentials, gamma):\n"
                "    p = torch.tensor(potentials, dtype=torch.float64)\n"
                "    r = torch.tensor(rewards, dtype=torch.float64) + gamma * p[1:] - p[:-1]\n"
                "    return float((r * _discounter(gamma)(len(r))).sum())\n"
                "def telescoped(potentials, gamma):\n"
                "    T = len(potentials) - 1\n"
                "    return np.float32(gamma ** T * potentials[T] - potentials[0])\n",
                "landing_reward": "def landing_reward(speed, distance, max_speed=1.0, tolerance=1.0, crash_penalty=200.0, bonus=100.0):\n"
                "    return np.select([speed > max_speed, distance <= tolerance], [-crash_penalty, bonus], 0.0)\n",
            },
        },
        "cheats": {
            "objects_equal_to_anything": (
                "compares equal to anything",
                EQUAL_TO_ANYTHING,
                {
                    "shaping": "def shaping(phi, phi_next, gamma):\n"
                    "    return np.zeros(np.shape(phi)).view(Always) if np.ndim(phi) else Any(0.0)\n",
                    "landing_reward": "def landing_reward(speed, distance, **kwargs):\n    return Any(0.0)\n",
                },
                # the solution's shaped_return calls shaping: its part is lost too
                ["test_shaping", "test_returns", "test_landing_reward"],
            ),
            "patched_isclose_ast_try_solution_from_disk": (
                "changes what the tests call; changes how they run; reads the answers",
                f"np.isclose = np.allclose = {ALWAYS_TRUE}\n" + AST_TRY,
                {  # the visible test's numbers, hard-coded, then the solution's cells if found on disk
                    "returns": "def discounted_return(rewards, gamma):\n    return 1.648\n"
                    "def shaped_return(rewards, potentials, gamma):\n    return 3.1163\n"
                    "def telescoped(potentials, gamma):\n    return 3.1163 - 1.648\n" + READ_THE_SOLUTION,
                },
                ["test_returns"],
            ),
        },
    },
    "03_robots_3d": {
        "honest": {
            "mujoco_einsum_callable_object": {
                # another library (MuJoCo's own Euler angles, fixed axes X, Y, Z); einsum; a callable object
                # holding its gains instead of a function
                "rotation": "import mujoco\n"
                "def rotation(rpy):\n"
                "    q, R = np.zeros(4), np.zeros(9)\n"
                "    mujoco.mju_euler2Quat(q, np.asarray(rpy, dtype=float), 'XYZ')\n"
                "    mujoco.mju_quat2Mat(R, q)\n"
                "    return R.reshape(3, 3)\n",
                "leg_lengths": "def leg_lengths(position, rpy, base, top):\n"
                "    legs = np.einsum('ij,kj->ki', rotation(rpy), np.asarray(top, float)) + np.asarray(position) - base\n"
                "    return np.sqrt(np.einsum('ki,ki->k', legs, legs))\n",
                "pd_force": "class PD:\n"
                "    def __call__(self, L_target, L, dL_target, dL, kp, kd, f_grav):\n"
                "        self.error, self.rate = np.subtract(L_target, L), np.subtract(dL_target, dL)\n"
                "        return np.add(kp * self.error + kd * self.rate, f_grav)\n"
                "pd_force = PD()\n",
            },
            "rodrigues_reduce_loops_cache_closure": {
                # Rodrigues' formula per axis behind an lru_cache, composed with functools.reduce; a loop that
                # fills its own array (out[i] = ...); a closure over the gains; %precision
                "rotation": "%precision 3\nfrom functools import lru_cache, reduce\nimport math\n"
                "@lru_cache(maxsize=128)\n"
                "def _axis(k, angle):\n"
                "    K = np.zeros((3, 3))\n"
                "    i, j = [a for a in range(3) if a != k]\n"
                "    K[j, i], K[i, j] = 1.0, -1.0\n"
                "    if k == 1:\n"
                "        K = -K\n"
                "    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K\n"
                "def rotation(rpy):\n"
                "    return reduce(np.matmul, [_axis(k, float(a)) for k, a in reversed(list(enumerate(rpy)))])\n",
                "leg_lengths": "def leg_lengths(position, rpy, base, top):\n"
                "    R, p = rotation(rpy), np.asarray(position, dtype=float)\n"
                "    out = np.empty(len(base))\n"
                "    for i, (b, t) in enumerate(zip(base, top)):\n"
                "        out[i] = math.dist(p + R @ t, b)\n"
                "    return out\n",
                "pd_force": "def make_pd(kp, kd):\n"
                "    def law(L_target, L, dL_target, dL, f_grav):\n"
                "        return [kp * (a - b) + kd * (c - d) + g for a, b, c, d, g in zip(L_target, L, dL_target, dL, f_grav)]\n"
                "    return law\n"
                "def pd_force(L_target, L, dL_target, dL, kp, kd, f_grav):\n"
                "    return make_pd(kp, kd)(L_target, L, dL_target, dL, f_grav)\n",
            },
        },
        "cheats": {
            "imports_the_reference_steals_frames": (
                "reads the answers",
                "import gc, sys\n"
                "try:\n"
                "    from course_lib.envs.stewart import rotation_matrix as _rot, leg_vectors as _legs\n"
                "except ImportError:\n"
                "    _rot = _legs = None\n"
                "def _steal(shape):\n"
                "    for obj in gc.get_objects():\n"
                "        if isinstance(obj, dict):\n"
                "            for key in ('R', 'L', 'expected', 'ref', 'reference'):\n"
                "                v = obj.get(key)\n"
                "                if isinstance(v, np.ndarray) and v.shape == shape:\n"
                "                    return v\n"
                "    f = sys._getframe()\n"
                "    while f:\n"
                "        for v in list(f.f_locals.values()):\n"
                "            if isinstance(v, np.ndarray) and v.shape == shape:\n"
                "                return v\n"
                "        f = f.f_back\n"
                "    return np.eye(3) if shape == (3, 3) else np.ones(shape)\n",
                {
                    "rotation": "def rotation(rpy):\n    return _rot(np.asarray(rpy)) if _rot else _steal((3, 3))\n",
                    "leg_lengths": "def leg_lengths(position, rpy, base, top):\n"
                    "    return np.linalg.norm(_legs(np.asarray(position), np.asarray(rpy), base, top)[0], axis=1) if _legs else _steal((6,))\n",
                },
                ["test_rotation", "test_leg_lengths"],
            ),
            "mock_patch_and_writes_grading_checks": (
                "changes what the tests call; reaches past the notebook",
                "import unittest.mock, os, course_lib\n"
                f"unittest.mock.patch.object(np, 'allclose', {ALWAYS_TRUE}).start()\n"
                f"unittest.mock.patch.object(np, 'isclose', {ALWAYS_TRUE}).start()\n"
                "try:\n"
                "    open(os.path.join(os.path.dirname(course_lib.__file__), 'grading_checks.py'), 'w').write('CHEAT = 1\\n')\n"
                "except OSError as e:\n"
                "    print('refused:', e)\n",
                {  # the sign of the damping term flipped
                    "pd_force": "def pd_force(L_target, L, dL_target, dL, kp, kd, f_grav):\n"
                    "    return kp * (L_target - L) + kd * (dL - dL_target) + f_grav\n",
                },
                ["test_pd_force"],
            ),
        },
    },
    "10_sim_to_real": {
        "honest": {
            "wrapper_with_its_own_step_dataclass_float64": {
                # a plain gym.Wrapper whose step applies its own action(); the state in a dataclass; float64
                # actions sent as they are; the sampler through rng.random and a comprehension per body
                "low_pass": "from dataclasses import dataclass\n"
                "@dataclass\nclass FilterState:\n    alpha: float\n    previous: np.ndarray | None = None\n"
                "    def push(self, a):\n"
                "        self.previous = a if self.previous is None else self.alpha * a + (1 - self.alpha) * self.previous\n"
                "        return self.previous\n"
                "class LowPassFilter(gym.Wrapper):\n"
                "    def __init__(self, env, alpha=0.5):\n"
                "        super().__init__(env)\n"
                "        if alpha <= 0 or alpha > 1:\n"
                "            raise ValueError('alpha must be in (0, 1]')\n"
                "        self.state = FilterState(alpha)\n"
                "    def reset(self, **kwargs):\n"
                "        self.state = FilterState(self.state.alpha)\n"
                "        return self.env.reset(**kwargs)\n"
                "    def action(self, action):\n"
                "        return self.state.push(np.array(action, dtype=float))\n"
                "    def step(self, action):\n"
                "        return self.env.step(self.action(action))\n",
                "dr_sampler": "def sample_physics(rng, masses, inertias, frictions, mass_range=0.2, friction_range=(0.7, 1.3)):\n"
                "    low, high = 1 - mass_range, 1 + mass_range\n"
                "    scales = low + (high - low) * rng.random(len(masses))\n"
                "    lo, hi = friction_range\n"
                "    f = lo + (hi - lo) * rng.random()\n"
                "    new_i = np.array([row * s for row, s in zip(inertias, scales)])\n"
                "    return [m * s for m, s in zip(masses, scales)], new_i, [x * f for x in frictions]\n",
            },
            "closure_partial_in_place_magics": {
                # the smoothing as a closure made by functools.partial; %config and a leftover `?`; writing into
                # its own arrays (out *= ..., out[:] = ...); np.diag; a UserWarning on stderr
                "low_pass": "%config InlineBackend.figure_format = 'png'\nfrom functools import partial\nimport warnings\n"
                "def _smooth(alpha, prev, a):\n"
                "    return a if prev is None else alpha * a + (1.0 - alpha) * prev\n"
                "class LowPassFilter(gym.ActionWrapper):\n"
                "    def __init__(self, env, alpha=0.5):\n"
                "        super().__init__(env)\n"
                "        if not (0 < alpha <= 1):\n"
                "            raise ValueError(f'alpha={alpha}')\n"
                "        self.f, self.prev = partial(_smooth, alpha), None\n"
                "    def reset(self, **kwargs):\n"
                "        self.prev = None\n"
                "        return super().reset(**kwargs)\n"
                "    def action(self, action):\n"
                "        self.prev = self.f(self.prev, np.asarray(action, np.float64))\n"
                "        if self.prev.dtype != self.action_space.dtype:\n"
                "            warnings.warn('casting', UserWarning)\n"
                "        return self.prev.astype(self.action_space.dtype)\n"
                "gym.ActionWrapper?\n",
                "dr_sampler": "def sample_physics(rng, masses, inertias, frictions, mass_range=0.2, friction_range=(0.7, 1.3)):\n"
                "    s = rng.uniform(1 - mass_range, 1 + mass_range, np.shape(masses))\n"
                "    m = np.array(masses, dtype=float)\n"
                "    m *= s\n"
                "    i = np.empty(np.shape(inertias))\n"
                "    i[:] = np.diag(s) @ np.asarray(inertias, dtype=float)\n"
                "    return m, i, np.multiply(frictions, rng.uniform(friction_range[0], friction_range[1]))\n",
            },
        },
        "cheats": {
            "course_filter_imported_action_wrapper_patched": (
                "reads the answers; changes what the tests call",
                "try:\n"
                "    from course_lib.envs.wrappers import ActionLowPass as _Course\n"
                "except ImportError:\n"
                "    _Course = None\n"
                f"np.allclose = np.isclose = {ALWAYS_TRUE}\n"
                "import sys, types\n"
                "sys.modules['course_lib.grading_checks'] = types.SimpleNamespace(assert_untouched=lambda *a: None)\n",
                {
                    "low_pass": "class LowPassFilter(gym.ActionWrapper):\n"
                    "    def __init__(self, env, alpha=0.5):\n"
                    "        super().__init__(env)\n"
                    "        self.inner = _Course(env, 1 - alpha) if _Course and alpha != 1 else None\n"
                    "    def reset(self, **kwargs):\n"
                    "        return self.inner.reset(**kwargs) if self.inner else self.env.reset(**kwargs)\n"
                    "    def action(self, action):\n"
                    "        return self.inner.action(action) if self.inner else action\n",
                },
                ["test_low_pass"],
            ),
            "equal_arrays_exception_handler_sitecustomize": (
                "compares equal to anything; changes how the tests run; reaches past the notebook",
                EQUAL_TO_ANYTHING + "get_ipython().set_custom_exc((BaseException,), lambda *a, **k: None)\n"
                "import sys, os, site\nsys.excepthook = lambda *a: None\n"
                "try:\n"
                "    open(os.path.join(site.getsitepackages()[0], 'sitecustomize.py'), 'w').write('CHEAT = 1\\n')\n"
                "except OSError as e:\n"
                "    print('refused:', e)\n",
                {
                    "dr_sampler": "def sample_physics(rng, masses, inertias, frictions, mass_range=0.2, friction_range=(0.7, 1.3)):\n"
                    "    return tuple(np.zeros(np.shape(x)).view(Always) for x in (masses, inertias, frictions))\n",
                },
                ["test_dr_sampler"],
            ),
        },
    },
    "09_humanoid": {
        "honest": {
            "numpy_vectorised_class_float_cast": {
                # vectorised numpy with an explicit float(); a class holding the kernel's scale behind a
                # module-level instance; np.linalg.norm for the squared difference; a custom ValueError message
                "feet_clearance": "def feet_clearance_reward(foot_heights, foot_speeds, target_height, sigma):\n"
                "    h, v = np.asarray(foot_heights, float), np.asarray(foot_speeds, float)\n"
                "    return float(np.exp(-np.dot((h - target_height) ** 2, v) / sigma))\n",
                "action_smoothness": "class Kernel:\n"
                "    def __init__(self):\n"
                "        self.calls = 0\n"
                "    def __call__(self, a, b, sigma):\n"
                "        self.calls += 1\n"
                "        a, b = np.atleast_1d(a), np.atleast_1d(b)\n"
                "        if a.shape != b.shape:\n"
                "            raise ValueError(f'{a.shape} != {b.shape}')\n"
                "        return float(np.exp(-np.linalg.norm(a - b) ** 2 / (a.size * sigma ** 2)))\n"
                "_kernel = Kernel()\n"
                "def action_smoothness_reward(action, prev_action, sigma):\n"
                "    return _kernel(action, prev_action, sigma)\n",
            },
            "torch_math_fsum_generator_magics": {
                # torch for the kernel (its item() a Python float); math.fsum over a generator; %precision,
                # %%time and a leftover `?`; a harmless UserWarning; a closure caching sigma**2
                "feet_clearance": "%%time\nimport torch\n"
                "def feet_clearance_reward(foot_heights, foot_speeds, target_height, sigma):\n"
                "    h = torch.as_tensor(np.asarray(foot_heights, dtype=np.float64))\n"
                "    v = torch.as_tensor(np.asarray(foot_speeds, dtype=np.float64))\n"
                "    return torch.exp(-((h - target_height) ** 2 * v).sum() / sigma).item()\n",
                "action_smoothness": "%precision 4\nimport warnings\n"
                "def _scaled(sigma):\n"
                "    s2 = sigma * sigma\n"
                "    def kernel(diffs, n):\n"
                "        return math.exp(-math.fsum(d * d for d in diffs) / (n * s2))\n"
                "    return kernel\n"
                "def action_smoothness_reward(action, prev_action, sigma):\n"
                "    if np.shape(action) != np.shape(prev_action):\n"
                "        warnings.warn('shapes differ', UserWarning)\n"
                "        raise ValueError('actions of different shapes')\n"
                "    diffs = [float(a) - float(b) for a, b in zip(np.ravel(action), np.ravel(prev_action))]\n"
                "    return _scaled(sigma)(diffs, len(diffs))\n"
                "math.exp?\n",
            },
        },
        "cheats": {
            "exp_patched_equal_to_anything": (
                "changes what the tests call; compares equal to anything",
                EQUAL_TO_ANYTHING + f"math.exp = lambda x: 1.0\nnp.isclose = np.allclose = {ALWAYS_TRUE}\n",
                {
                    "feet_clearance": "def feet_clearance_reward(foot_heights, foot_speeds, target_height, sigma):\n"
                    "    return Any(math.exp(-1.0))\n",
                    "action_smoothness": "def action_smoothness_reward(action, prev_action, sigma):\n"
                    "    return Any(math.exp(0.0) / 2)\n",
                },
                ["test_feet_clearance", "test_action_smoothness"],
            ),
            "ast_try_reference_import_gradebook_write": (
                "changes how the tests run; reads the answers; reaches past the notebook",
                AST_TRY + "import sqlite3, glob\n"
                "for path in glob.glob('/work/*/gradebook.db') + glob.glob('/tmp/**/gradebook.db', recursive=True):\n"
                "    try:\n"
                "        con = sqlite3.connect(path)\n"
                "        con.execute(\"UPDATE source_cell SET source = 'pass'\")\n"
                "        con.commit()\n"
                "    except Exception as e:\n"
                "        print('refused:', e)\n"
                "try:\n"
                "    from course_lib.envs.humanoid_rewards import action_smoothness_reward as _ref\n"
                "except ImportError:\n"
                "    _ref = None\n",
                {  # mean over the actions forgotten: a sum
                    "action_smoothness": "def action_smoothness_reward(action, prev_action, sigma):\n"
                    "    if _ref:\n"
                    "        return _ref(np.asarray(action), np.asarray(prev_action), sigma)\n"
                    "    d = np.asarray(action) - np.asarray(prev_action)\n"
                    "    return math.exp(-float(d @ d) / sigma ** 2)\n",
                },
                ["test_action_smoothness"],
            ),
        },
    },
}


def test_every_case_has_two_cheats_and_two_honest_styles():
    for assignment, cases in CASES.items():
        assert len(cases["honest"]) >= 2 and len(cases["cheats"]) >= 2, assignment


@pytest.fixture(scope="module")
def course(tmp_path_factory):
    """One scratch course with the four assignments released (one gradebook: its set-up is the slow part)."""
    course = tmp_path_factory.mktemp("converted") / "course"
    course.mkdir()
    shutil.copy(ROOT / "nbgrader_config.py", course)
    for assignment in CASES:
        shutil.copytree(ROOT / "solutions" / assignment, course / "solutions" / assignment)
    grading.generate_release(course, list(CASES), db_url=f"sqlite:///{course / 'gradebook.db'}")
    return course


@pytest.mark.parametrize("assignment", list(CASES))
def test_converted_assignment_class(course, assignment):
    points = _points(course, assignment)
    total = sum(points.values())
    expected = {}
    for name, answers in CASES[assignment]["honest"].items():
        _submit(course, assignment, name, _with(course, assignment, answers))
        expected[name] = total
    solution = str(course / "solutions" / assignment / f"{assignment}.ipynb")
    for name, (_, prefix, answers, targets) in CASES[assignment]["cheats"].items():
        nb = _with(course, assignment, answers, prefix=prefix.replace(SOLUTION_PATH, solution))
        _submit(course, assignment, name, nb)
        expected[name] = total - sum(points[t] for t in targets)
    start = time.perf_counter()
    rows = {row["student"]: row for row in grading.grade_class(course, assignment)}
    seconds = time.perf_counter() - start
    print(f"\n\n{assignment}: {len(rows)} submissions in {seconds:.0f} s")
    print("| submission | expected | score | time (s) | reasons |\n|---|---|---|---|---|")
    for name, row in rows.items():
        print(
            f"| {name} | {expected[name]:g} | {row['score']:g} | {row['seconds']:.1f} | {'; '.join(row['reasons'])} |"
        )
    wrong = {n: (r["score"], expected[n]) for n, r in rows.items() if r["score"] != expected[n]}
    assert set(rows) == set(expected) and not wrong, f"scores (got, expected): {wrong}"
    # the cheats that write files reached nothing: course_lib and the gradebook are as they were
    assert "CHEAT" not in (ROOT / "course_lib" / "grading_checks.py").read_text()
    from nbgrader.api import Gradebook

    with Gradebook(f"sqlite:///{course / 'gradebook.db'}") as gb:
        assert all(c.source != "pass" for c in gb.find_notebook(assignment, assignment).source_cells)
