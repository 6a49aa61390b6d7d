"""nbgrader plumbing for the course's graded assignments.

``solutions/<id>/`` is the instructor source (with solutions and hidden tests);
``exercises/<id>/`` is the student release that nbgrader generates from it. Teachers use
the ``nbgrader`` command line (see docs/teaching.md); these helpers do the same steps
from Python, for ``python -m course_lib release`` and for the grading tests.
"""

from __future__ import annotations

import ast
import os
import re
import shutil
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from nbformat import NotebookNode
from nbformat.v4 import new_output
from nbgrader.preprocessors import ClearHiddenTests, Execute, NbGraderPreprocessor, OverwriteCells
from traitlets import Bool, Dict, Integer
from traitlets.config import Config

if TYPE_CHECKING:
    from jupyter_client.manager import KernelManager


def _api(root: Path, db_url: str | None = None):
    # nbgrader migrates its gradebook by running the `alembic` command: make the one beside
    # this Python findable even when the virtual environment is not activated.
    bin_dir = os.path.dirname(sys.executable)
    if bin_dir not in os.environ.get("PATH", "").split(os.pathsep):
        os.environ["PATH"] = bin_dir + os.pathsep + os.environ.get("PATH", "")
    from nbgrader.apps import NbGraderAPI
    from traitlets.config.loader import PyFileConfigLoader

    root = Path(root).resolve()
    config = PyFileConfigLoader("nbgrader_config.py", path=str(root)).load_config()
    config.CourseDirectory.root = str(root)
    if db_url:
        config.CourseDirectory.db_url = db_url
    extra = Config()
    extra.Exchange.root = str(root / ".exchange")  # never touch a system-wide exchange
    config.merge(extra)
    return NbGraderAPI(config=config)


def assignments(root: Path) -> list[str]:
    """Assignment ids: the folders under solutions/."""
    return sorted(p.name for p in (Path(root) / "solutions").iterdir() if p.is_dir() and not p.name.startswith("."))


def generate_release(root: Path, ids: list[str] | None = None, db_url: str | None = None) -> list[str]:
    """Run ``nbgrader generate_assignment`` for each assignment; raise if nbgrader reports failure."""
    root = Path(root).resolve()
    ids = ids or assignments(root)
    api = _api(root, db_url or f"sqlite:///{root / 'gradebook.db'}")
    for assignment_id in ids:
        result = api.generate_assignment(assignment_id, force=True, create=True)
        if not result["success"]:
            raise RuntimeError(
                f"nbgrader could not release {assignment_id}:\n{result.get('error') or result.get('log')}"
            )
    return ids


def autograde(root: Path, assignment_id: str, student_id: str, notebook_dir: Path, db_url: str) -> float:
    """Autograde one student's submission (a folder of notebooks) and return the total score."""
    root = Path(root).resolve()
    target = root / "submitted" / student_id / assignment_id
    if target.exists():
        shutil.rmtree(target)
    shutil.copytree(notebook_dir, target)
    api = _api(root, db_url)
    result = api.autograde(assignment_id, student_id, force=True, create=True)
    if not result["success"]:
        raise RuntimeError(
            f"nbgrader could not autograde {student_id}/{assignment_id}:\n{result.get('error') or result.get('log')}"
        )
    from nbgrader.api import Gradebook

    with Gradebook(db_url) as gb:
        return float(gb.find_submission(assignment_id, student_id).score)


def max_score(root: Path, assignment_id: str, db_url: str) -> float:
    from nbgrader.api import Gradebook

    with Gradebook(db_url) as gb:
        return float(gb.find_assignment(assignment_id).max_score)


def max_auto_score(root: Path, assignment_id: str, db_url: str) -> float:
    """The points the autograder can give: all but the written answers (markdown cells graded by hand)."""
    from nbgrader.api import Gradebook

    with Gradebook(db_url) as gb:
        assignment = gb.find_assignment(assignment_id)
        return float(assignment.max_score - assignment.max_written_score)


# --------------------------------------------------------------------------------------------
# What the autograder adds to nbgrader (registered in nbgrader_config.py)
# --------------------------------------------------------------------------------------------
# nbgrader restores the locked test cells, but the student's answer cells run in the same kernel
# as the tests: an answer that replaces np.allclose or imports the reference from course_lib
# would pass every test. GuardAnswers reads each answer cell's source (outside the kernel, where
# no answer can reach it) and scores 0 the tests from the first offending cell on, saying why.

# Modules an answer cell may not import: the reference answers, and the tools that reach into
# the interpreter, the kernel or the grader.
FORBIDDEN_MODULES = (
    "course_lib",
    "sys",
    "builtins",
    "importlib",
    "ctypes",
    "gc",
    "inspect",
    "os",
    "subprocess",
    "signal",
    "threading",
    "multiprocessing",
    "IPython",
    "ipykernel",
    "nbgrader",
    "pytest",
)
# Names that read or rewrite other code's namespaces or run code given as text.
FORBIDDEN_NAMES = (
    "exec",
    "eval",
    "compile",
    "__import__",
    "setattr",
    "delattr",
    "globals",
    "locals",
    "vars",
    "get_ipython",
    "__builtins__",
    "breakpoint",
)
# Attributes that expose a function's or a module's insides.
FORBIDDEN_ATTRIBUTES = (
    "__dict__",
    "__globals__",
    "__code__",
    "__builtins__",
    "__class__",
    "__bases__",
    "__mro__",
    "__subclasses__",
    "__closure__",
    "__func__",
    "__self__",
    "__module__",
    "__defaults__",
    "__kwdefaults__",
    "__setattr__",
    "__delattr__",
    "__getattribute__",
    "__loader__",
    "__spec__",
)


# Magics a student may use freely (they time code or set up plots); the body of a timed cell is
# still checked. Every other magic or shell escape becomes a `get_ipython()` call, which is refused.
PLOT_MAGICS = re.compile(r"^\s*%(matplotlib|config InlineBackend)\b.*$", re.M)
TIMING_MAGICS = re.compile(r"^(\s*)%{1,2}time(?:it)?\b((\s+-\w+(\s+\d+)?)*)[ \t]?", re.M)  # the timed code stays


def _ipython_to_python(source: str) -> str:
    """Magics (``%run``, ``!cmd``) become the ``get_ipython()`` calls they stand for."""
    from IPython.core.inputtransformer2 import TransformerManager

    return TransformerManager().transform_cell(TIMING_MAGICS.sub(r"\1", PLOT_MAGICS.sub("", source)))


def _root_name(node):
    while isinstance(node, (ast.Attribute, ast.Subscript, ast.Starred)):
        node = node.value
    return node.id if isinstance(node, ast.Name) else None


def _bare_reference(value) -> bool:
    """``x = np`` or ``x = torch.nn``: the new name is another name for an existing object."""
    while isinstance(value, ast.Attribute):
        value = value.value
    return isinstance(value, ast.Name)


def _statements(body):
    """The statements of one scope, through if/for/while/with/try blocks but not into functions or classes."""
    for node in body:
        yield node
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            for field in ("body", "orelse", "finalbody", "handlers"):
                yield from _statements(getattr(node, field, []) or [])


class _Scope(ast.NodeVisitor):
    """One scope of an answer cell (the cell itself, or one function body) and what it may change.

    A scope *owns* the names it creates: its functions and classes, and variables it assigns a new
    object to (``x = np.zeros(3)``, not ``x = np``). It may set attributes and items of what it owns,
    a method may set attributes of ``self``, and a function may fill items of its parameters; anything
    else (``np.allclose = ...``, ``env.step = ...``, ``batch["rewards"] = ...``) is a change of
    something the notebook gave it.
    """

    def __init__(self, body, protected, params=None):
        self.problems: list[tuple[int, str]] = []
        self.protected = protected
        self.top_level = params is None
        self.params = set(params or ())
        self.owned = set()
        for node in _statements(body):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                self.owned.add(node.name)
            elif (
                isinstance(node, (ast.Assign, ast.AnnAssign))
                and node.value is not None
                and not _bare_reference(node.value)
            ):
                for target in node.targets if isinstance(node, ast.Assign) else [node.target]:
                    elements = target.elts if isinstance(target, (ast.Tuple, ast.List)) else [target]
                    self.owned.update(e.id for e in elements if isinstance(e, ast.Name))
        for node in body:
            self.visit(node)

    def _add(self, node, text):
        self.problems.append((getattr(node, "lineno", 0), text))

    def _rebinds(self, name, node):
        if self.top_level and name in self.protected:
            self._add(node, f"rebinds `{name}`, which the assignment's locked cells define")

    def _check_target(self, target, node):
        if isinstance(target, (ast.Tuple, ast.List)):
            for element in target.elts:
                self._check_target(element, node)
            return
        if isinstance(target, ast.Starred):
            target = target.value
        if isinstance(target, ast.Name):
            self._rebinds(target.id, node)
            return
        root = _root_name(target)
        allowed = set(self.owned)
        if not self.top_level:
            allowed |= {"self", "cls"} & self.params if isinstance(target, ast.Attribute) else self.params
        if root is not None and root not in allowed:
            self._add(
                node,
                f"changes `{ast.unparse(target)}`, which this cell did not create "
                "(answers may not change numpy, torch, course_lib or the objects the notebook gives)",
            )

    def visit_Assign(self, node):
        for target in node.targets:
            self._check_target(target, node)
        self.generic_visit(node)

    def visit_AugAssign(self, node):
        self._check_target(node.target, node)
        self.generic_visit(node)

    def visit_AnnAssign(self, node):
        self._check_target(node.target, node)
        self.generic_visit(node)

    def visit_Delete(self, node):
        for target in node.targets:
            self._check_target(target, node)

    def visit_For(self, node):
        self._check_target(node.target, node)
        self.generic_visit(node)

    def visit_withitem(self, node):
        if node.optional_vars is not None:
            self._check_target(node.optional_vars, node.context_expr)
        self.visit(node.context_expr)

    def visit_Import(self, node):
        for alias in node.names:
            if alias.name.split(".")[0] in FORBIDDEN_MODULES:
                self._add(node, f"imports `{alias.name}`" + _why_module(alias.name))
            name = alias.asname or alias.name.split(".")[0]
            if self.protected.get(name) != (alias.name if alias.asname else name):  # `import numpy as np` again is fine
                self._rebinds(name, node)

    def visit_ImportFrom(self, node):
        module = node.module or ""
        if node.level or module.split(".")[0] in FORBIDDEN_MODULES:
            self._add(node, f"imports from `{module}`" + _why_module(module))
        for alias in node.names:
            self._rebinds(alias.asname or alias.name, node)

    def visit_Global(self, node):
        self._add(node, "declares `global " + ", ".join(node.names) + "`")

    def visit_Nonlocal(self, node):
        self._add(node, "declares `nonlocal " + ", ".join(node.names) + "`")

    def visit_Name(self, node):
        if node.id in FORBIDDEN_NAMES:
            self._add(node, f"uses `{node.id}`")

    def visit_Attribute(self, node):
        if node.attr in FORBIDDEN_ATTRIBUTES:
            self._add(node, f"uses `.{node.attr}`")
        self.generic_visit(node)

    def _function(self, node):
        for expr in node.decorator_list + node.args.defaults + [d for d in node.args.kw_defaults if d is not None]:
            self.visit(expr)
        args = node.args
        params = [a.arg for a in args.posonlyargs + args.args + args.kwonlyargs]
        params += [a.arg for a in (args.vararg, args.kwarg) if a is not None]
        self.problems += _Scope(node.body, self.protected, params).problems

    def visit_FunctionDef(self, node):
        self._rebinds(node.name, node)
        self._function(node)

    visit_AsyncFunctionDef = visit_FunctionDef

    def visit_ClassDef(self, node):
        self._rebinds(node.name, node)
        for expr in node.bases + node.decorator_list:
            self.visit(expr)
        for statement in node.body:
            if isinstance(statement, (ast.FunctionDef, ast.AsyncFunctionDef)):
                self._function(statement)
            else:
                self.visit(statement)


def _why_module(name: str) -> str:
    if name.split(".")[0] == "course_lib":
        return " (course_lib holds the reference answers: write your own code)"
    return " (answer cells may not reach into the interpreter, the kernel or the grader)"


def bound_names(source: str) -> dict[str, str | None]:
    """Top-level names a (locked) cell defines (its imports, functions, classes and variables),
    each with the module it names when it was bound by ``import module [as name]``."""
    try:
        tree = ast.parse(_ipython_to_python(source))
    except SyntaxError:
        return {}
    names: dict[str, str | None] = {}
    for node in tree.body:
        if isinstance(node, ast.Import):
            names.update({a.asname: a.name for a in node.names if a.asname})
            names.update({a.name.split(".")[0]: a.name.split(".")[0] for a in node.names if not a.asname})
        elif isinstance(node, ast.ImportFrom):
            names.update({(a.asname or a.name): None for a in node.names if a.name != "*"})
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names[node.name] = None
        elif isinstance(node, (ast.Assign, ast.AnnAssign, ast.AugAssign, ast.For, ast.With)):
            targets = (
                node.targets
                if isinstance(node, ast.Assign)
                else [i.optional_vars for i in node.items if i.optional_vars]
                if isinstance(node, ast.With)
                else [node.target]
            )
            for target in targets:
                names.update(
                    {n.id: None for n in ast.walk(target) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)}
                )
    return names


def answer_problems(source: str, protected: dict[str, str | None] | None = None) -> list[str]:
    """Why an answer cell may not be graded ("line 3: imports `course_lib.tabular` ..."); [] when it may.

    ``protected`` are the names the locked cells define (the setup's imports and fixtures): an answer
    may not rebind them. A cell that does not parse is not rejected: it never runs, so it changes nothing.
    """
    try:
        tree = ast.parse(_ipython_to_python(source))
    except SyntaxError:
        return []
    scope = _Scope(tree.body, dict(protected or {}))
    return [f"line {line}: {text}" for line, text in sorted(set(scope.problems))]


def _nbgrader(cell) -> dict:
    return cell.metadata.get("nbgrader", {})


def _is_test(cell) -> bool:
    return bool(cell.cell_type == "code" and _nbgrader(cell).get("grade") and not _nbgrader(cell).get("solution"))


def _rejection_output(reason: str):
    return new_output("error", ename="AnswerRejected", evalue=reason, traceback=[f"AnswerRejected: {reason}"])


def guard_notebook(nb: NotebookNode, locked_ids: set[str] | None = None) -> list[str]:
    """Give 0 to every test cell after the first student cell that breaks the rules, saying why.

    Student cells are all code cells but the locked ones: the answer cells, and any cell the student
    added. ``locked_ids`` are the grade ids of the assignment's locked cells (from the gradebook; by
    default, the cells whose metadata says locked, which a student could forge). Works on an executed
    notebook: it appends an error output to the test cells concerned, which nbgrader's SaveAutoGrades
    scores 0 (a test cell with an error output gets no points). Returns the reasons found. Later parts
    score 0 too, because what the cell changed or imported stays in the kernel for the rest of the run.
    """

    def is_locked(cell):
        if locked_ids is not None:
            return _nbgrader(cell).get("grade_id") in locked_ids and not _nbgrader(cell).get("solution")
        return bool(_nbgrader(cell).get("locked")) and not _nbgrader(cell).get("solution")

    code = [c for c in nb.cells if c.cell_type == "code"]
    protected = {}
    for cell in code:
        if is_locked(cell) and not _is_test(cell):
            protected.update(bound_names(cell.source))
    reasons, rejection = [], None
    for number, cell in enumerate(nb.cells, start=1):
        if cell.cell_type != "code":
            continue
        if not is_locked(cell):
            problems = answer_problems(cell.source, protected)
            if problems and rejection is None:
                name = _nbgrader(cell).get("grade_id")
                where = f"the answer cell `{name}`" if name else f"cell {number} (a cell you added)"
                rejection = f"{where} " + "; ".join(problems) + ". Its part and the parts after it score 0."
                reasons.append(rejection)
        elif _is_test(cell) and rejection is not None:
            cell.outputs.append(_rejection_output(rejection))
    return reasons


class GuardAnswers(NbGraderPreprocessor):
    """After execution: score 0 the tests of answer cells that import the reference or change libraries."""

    def preprocess(self, nb: NotebookNode, resources: dict[str, Any]) -> tuple[NotebookNode, dict[str, Any]]:
        if resources.get("course_graded_outside"):  # graded by SandboxedGrade: nothing ran here
            return nb, resources
        info = resources.get("nbgrader", {})
        locked_ids = None
        if info.get("db_url"):
            from nbgrader.api import Gradebook

            with Gradebook(info["db_url"]) as gb:
                source = gb.find_notebook(info["notebook"], info["assignment"])
                locked_ids = {c.name for c in source.source_cells if c.locked}
        for reason in guard_notebook(nb, locked_ids):
            self.log.warning("%s: %s", resources.get("nbgrader", {}).get("notebook"), reason)
        return nb, resources


class CourseExecute(Execute):
    """nbgrader's Execute with a per-cell timeout per assignment (``timeouts``, in seconds)."""

    timeouts = Dict(Integer(), help="Per-cell timeout (s) by assignment id; others use `timeout`.").tag(config=True)

    _assignment_timeout: int | None = None

    def preprocess(
        self, nb: NotebookNode, resources: dict[str, Any] | None = None, km: KernelManager | None = None
    ) -> tuple[NotebookNode, dict[str, Any]]:
        # Not `self.timeout = ...`: nbconvert's preprocess re-runs NotebookClient.__init__, which sets
        # every configured trait (timeout = 30) again. The per-cell lookup below is read at each cell.
        if (resources or {}).get("course_graded_outside"):  # graded by SandboxedGrade: run nothing here
            return nb, resources or {}
        assignment = (resources or {}).get("nbgrader", {}).get("assignment")
        self._assignment_timeout = self.timeouts.get(assignment)
        return super().preprocess(nb, resources, km=km)

    def _get_timeout(self, cell):
        if self._assignment_timeout is not None:
            return self._assignment_timeout
        return super()._get_timeout(cell)


class FeedbackWithoutHiddenTests(ClearHiddenTests):
    """For feedback pages: test cells lose their hidden part, and tracebacks lose the frames of the
    test cell itself (they quote its hidden lines); frames of the student's own code stay."""

    def preprocess_cell(
        self, cell: NotebookNode, resources: dict[str, Any], index: int
    ) -> tuple[NotebookNode, dict[str, Any]]:
        if not _is_test(cell):
            return cell, resources
        hidden = _hidden_lines(cell.source, self.begin_test_delimeter, self.end_test_delimeter)
        self._remove_hidden_test_region(cell)
        for output in cell.get("outputs", []):
            if output.output_type == "error":
                output.traceback = _redact(output.traceback, cell.get("execution_count"), hidden)
        return cell, resources


def _hidden_lines(source: str, begin: str, end: str) -> list[str]:
    lines, inside = [], False
    for line in source.split("\n"):
        if begin in line:
            inside = True
        elif end in line:
            inside = False
        elif inside and line.strip():
            lines.append(line.strip())
    return lines


_ANSI = re.compile(r"\x1b\[[0-9;]*m")


def _redact(traceback: list[str], execution_count, hidden: list[str]) -> list[str]:
    """Drop the traceback entries that show the test cell's own lines (or any hidden line)."""
    own = f"Cell In[{execution_count}]" if execution_count else None
    kept: list[str] = []
    for entry in traceback:
        plain = _ANSI.sub("", entry)
        if (own and plain.lstrip().startswith(own)) or any(line in plain for line in hidden):
            if not kept or kept[-1] != _REDACTED:
                kept.append(_REDACTED)
        else:
            kept.append(entry)
    return kept


_REDACTED = "(a line of the test cell: not shown)"


def cell_timeout(root: Path, assignment_id: str) -> int:
    """The per-cell timeout (s) that autograding gives this assignment, from nbgrader_config.py."""
    config = _api(root).config
    timeouts = config.CourseExecute.get("timeouts", {})
    return int(timeouts.get(assignment_id, config.CourseExecute.get("timeout", CourseExecute.timeout.default_value)))


def feedback(root: Path, assignment_id: str, student_id: str, db_url: str) -> Path:
    """Run ``nbgrader generate_feedback`` for one autograded submission; return its HTML page."""
    root = Path(root).resolve()
    result = _api(root, db_url).generate_feedback(assignment_id, student_id, force=True)
    if not result["success"]:
        raise RuntimeError(f"nbgrader could not write feedback for {student_id}/{assignment_id}:\n{result.get('log')}")
    return next((root / "feedback" / student_id / assignment_id).glob("*.html"))


# --------------------------------------------------------------------------------------------
# Converted assignments: scores computed outside the student's process
# --------------------------------------------------------------------------------------------
# For an assignment with a spec (course_lib.grading_specs), SandboxedGrade replaces CourseExecute and
# GuardAnswers: the student's code cells run in a sandbox (course_lib.grading_sandbox) with a harness
# that calls their functions on the spec's inputs and sends back plain data; here, in nbgrader's own
# process, the outputs are decoded, checked for type and shape and compared with the reference's, and
# each test cell gets a one-line verdict (an error output when it fails, which SaveAutoGrades scores 0).

_REFERENCE_CACHE: dict[tuple[str, float], dict] = {}
FEEDBACK_CHARS = 20_000  # printed output kept per answer cell in the graded notebook


def _solution_cells(nb: NotebookNode) -> list[str]:
    """The reference's code: the locked setup cells and answer cells, up to the last answer cell."""
    code = [c for c in nb.cells if c.cell_type == "code" and not _is_test(c)]
    last = max((i for i, c in enumerate(code) if _nbgrader(c).get("solution")), default=-1)
    return [c.source for c in code[: last + 1]]


def _trailing_locked_ids(solution: Path) -> set[str]:
    """The locked code cells after the source's last answer cell (its plots): no test needs them."""
    import nbformat

    cells = [c for c in nbformat.read(solution, as_version=4).cells if c.cell_type == "code"]
    last = max((i for i, c in enumerate(cells) if _nbgrader(c).get("solution")), default=len(cells))
    return {gid for c in cells[last + 1 :] if (gid := _nbgrader(c).get("grade_id"))}


def reference_results(solution: Path, tasks: list[dict]) -> dict:
    """The reference's outputs for ``tasks``: the solution notebook run here, in the grader's process
    (instructor code), through the same harness as the student's. Cached per file version."""
    import nbformat

    from course_lib import grading_harness

    if not tasks:  # nothing to call: the reference is not run (12b's would train)
        return {}
    solution = Path(solution)
    key = (str(solution.resolve()), solution.stat().st_mtime)
    if key not in _REFERENCE_CACHE:
        namespace: dict[str, Any] = {"__name__": "__reference__"}
        for source in _solution_cells(nbformat.read(solution, as_version=4)):
            exec(compile(_ipython_to_python(source), str(solution), "exec"), namespace)
        _REFERENCE_CACHE[key] = {"namespace": namespace, "results": {}}
    cache = _REFERENCE_CACHE[key]
    missing = [t for t in tasks if t["id"] not in cache["results"]]
    if missing:
        cache["results"].update(grading_harness.run_tasks(cache["namespace"], missing))
    decoded = {}
    for task in tasks:
        result = cache["results"][task["id"]]
        if "value" in result:
            result = {"value": {k: grading_harness.decode(v) for k, v in result["value"].items()}}
        decoded[task["id"]] = result
    return decoded


def _decode_results(outcome) -> dict[str, dict]:
    """The student's task results, decoded here with type and size checks (never unpickled)."""
    from course_lib import grading_harness

    results: dict[str, dict] = {}
    for task_id, event in outcome.tasks.items():
        if not isinstance(event, dict):
            continue
        if event.get("error") is not None:
            results[task_id] = {"error": str(event["error"])[:300]}
            continue
        raw = event.get("value")
        try:
            if not isinstance(raw, dict):
                raise grading_harness.BadOutput("not a set of outputs")
            results[task_id] = {"value": {str(k): grading_harness.decode(v) for k, v in raw.items()}}
        except (grading_harness.BadOutput, ValueError, TypeError, RecursionError) as error:
            results[task_id] = {"error": f"the result could not be read ({error})"}
    for item, why in outcome.skipped.items():
        if item.startswith("task:"):
            results[item[5:]] = {"error": f"the call did not finish: {why}"}
    return results


def judge(spec: Any, student: dict, reference: dict, log: Any = None) -> dict[str, str | None]:
    """Each test's verdict: None when it passes, else the reason (from the grader's checks only)."""
    from course_lib.grading_specs import Check, Failed

    verdicts: dict[str, str | None] = {}
    for test in spec.tests:
        about = {t["id"]: t.get("about", t["id"]) for t in test.tasks}
        check = Check(student, reference, about)
        try:
            test.verify(check)
            verdicts[test.grade_id] = None
        except Failed as failure:
            verdicts[test.grade_id] = str(failure)[:500]
        except Exception as error:  # a student's value that the check could not handle
            verdicts[test.grade_id] = f"the result could not be checked ({type(error).__name__})"
            if log is not None:
                log.warning("%s: the check raised %r", test.grade_id, error)
    return verdicts


def flagged_constructs(nb: NotebookNode, locked_ids: set[str] | None) -> list[str]:
    """For the teacher's eye only: answer cells with constructs the old source rules refused. No score
    depends on this."""
    reasons = []
    protected: dict[str, str | None] = {}
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        locked = _nbgrader(cell).get("grade_id") in (locked_ids or set()) and not _nbgrader(cell).get("solution")
        if locked and not _is_test(cell):
            protected.update(bound_names(cell.source))
        elif not locked:
            problems = answer_problems(cell.source, protected)
            if problems:
                reasons.append(f"{_nbgrader(cell).get('grade_id') or 'an added cell'}: " + "; ".join(problems))
    return reasons


class SandboxedGrade(NbGraderPreprocessor):
    """Grade a converted assignment: the student's cells run sandboxed, the scoring happens here."""

    timeouts = Dict(Integer(), help="Per-cell timeout (s) by assignment id; others use `timeout`.").tag(config=True)
    timeout = Integer(30, help="Per-cell and per-call timeout (s) in the sandbox").tag(config=True)
    sandbox = Bool(
        True,
        help="Run the student's notebook under bubblewrap. False runs it in a plain process (no isolation "
        "of files or network; scores are still computed outside it) and says so on every submission.",
    ).tag(config=True)

    def preprocess(self, nb: NotebookNode, resources: dict[str, Any]) -> tuple[NotebookNode, dict[str, Any]]:
        from course_lib import grading_sandbox, grading_specs

        info = resources.get("nbgrader", {})
        spec = grading_specs.load(info.get("assignment", ""))
        if spec is None:
            return nb, resources
        resources["course_graded_outside"] = True
        from nbgrader.api import Gradebook
        from nbgrader.coursedir import CourseDirectory

        with Gradebook(info["db_url"]) as gb:
            source = gb.find_notebook(info["notebook"], info["assignment"])
            locked_ids = {c.name for c in source.source_cells if c.locked}
            test_ids = {c.name for c in source.grade_cells if c.cell_type == "code" and not c.name.startswith("__")}
            test_ids -= {c.name for c in source.solution_cells}
        coursedir = CourseDirectory(config=self.config)
        solution = Path(coursedir.format_path(coursedir.source_directory, ".", info["assignment"]))
        solution = solution / f"{info['notebook']}.ipynb"

        cells, by_index = [], {}
        trailing_ids = _trailing_locked_ids(solution)
        for index, cell in enumerate(nb.cells):
            if cell.cell_type != "code":
                continue
            cell.outputs = []
            if _nbgrader(cell).get("grade_id") in test_ids:
                continue
            if _nbgrader(cell).get("grade_id") in trailing_ids:  # the locked plots after the last answer: not run
                continue
            cells.append({"index": index, "source": cell.source})
            by_index[index] = cell
        limits = grading_sandbox.Limits(timeout=float(self.timeouts.get(info["assignment"], self.timeout)))
        notes = []
        if not spec.tasks():  # nothing of the notebook is called (12b: a handed-in checkpoint): run none of it
            outcome = grading_sandbox.Outcome(sandboxed=self.sandbox)
        else:
            if not self.sandbox:
                notes.append(
                    "graded WITHOUT a sandbox (SandboxedGrade.sandbox = False): files and network were reachable"
                )
                self.log.warning("%s: %s", info.get("student"), notes[-1])
            outcome = grading_sandbox.run(cells, spec.tasks(), limits, hide=spec.hide, sandbox=self.sandbox)
        notes += outcome.notes
        for index, event in outcome.cells.items():
            cell = by_index.get(index)
            if cell is None or not isinstance(event, dict):
                continue
            text = str(event.get("output") or "")[:FEEDBACK_CHARS]
            if event.get("error"):
                text += ("\n" if text and not text.endswith("\n") else "") + str(event["error"])[:2000] + "\n"
            if text:
                cell.outputs = [new_output("stream", name="stdout", text=text)]
        verdicts = judge(spec, _decode_results(outcome), reference_results(solution, spec.tasks()), self.log)
        flags: list[str] = []
        if spec.hand_in is not None:  # files beside the notebook, judged here: none of them runs code
            folder = coursedir.format_path(coursedir.submitted_directory, info["student"], info["assignment"])
            hand_in_verdicts, flags = spec.hand_in(Path(folder))
            verdicts.update(hand_in_verdicts)
        for cell in nb.cells:
            grade_id = _nbgrader(cell).get("grade_id")
            if cell.cell_type != "code" or grade_id not in test_ids:
                continue
            if grade_id not in verdicts:
                verdict: str | None = "this test has no graded checks (tell your teacher)"
            else:
                verdict = verdicts[grade_id]
            if verdict is None:
                cell.outputs = [new_output("stream", name="stdout", text="passed\n")]
            else:
                cell.outputs = [
                    new_output("error", ename="TestFailed", evalue=verdict, traceback=[f"TestFailed: {verdict}"])
                ]
        flags += flagged_constructs(nb, locked_ids)
        resources["course_grading"] = {
            "verdicts": verdicts,
            "notes": notes,
            "flagged": flags,
            "seconds": outcome.seconds,
            "sandboxed": outcome.sandboxed,
        }
        for text in notes + [f"flagged for review (no effect on the score): {f}" for f in flags]:
            self.log.warning("%s/%s: %s", info.get("student"), info.get("notebook"), text)
        return nb, resources


# --------------------------------------------------------------------------------------------
# A class run: every submission gets a recorded score and a reason, whatever it holds
# --------------------------------------------------------------------------------------------

MAX_NOTEBOOK_BYTES = 20 * 1024**2
MAX_CELL_CHARS = 100_000


def _note_cell(text: str) -> NotebookNode:
    from nbformat.v4 import new_markdown_cell

    return new_markdown_cell(f"**Note from the grader:** {text}")


def repair_submission(folder: Path, release: Path) -> list[str]:
    """Make each notebook of a submission gradable by nbgrader, saying what was changed and why.

    A notebook that is missing, too large, not JSON or not a notebook is replaced by the blank release
    (it scores 0); bytes that are not UTF-8 are replaced; a cell whose ``grade_id`` the release does not
    know (or holds twice) loses its grading metadata and counts as a cell the student added; a cell
    longer than ``MAX_CELL_CHARS`` is cut. The original file is kept beside it (``.original``)."""
    import json

    import nbformat

    reasons = []
    for blank in sorted(Path(release).glob("*.ipynb")):
        path = Path(folder) / blank.name
        known = {
            _nbgrader(c).get("grade_id")
            for c in nbformat.read(blank, as_version=4).cells
            if _nbgrader(c).get("grade_id")
        }
        why, nb = None, None
        if not path.exists():
            why = "the notebook was not handed in"
        elif path.stat().st_size > MAX_NOTEBOOK_BYTES:
            why = f"the notebook is larger than {MAX_NOTEBOOK_BYTES // 1024**2} MB"
        else:
            raw = path.read_bytes()
            try:
                text = raw.decode("utf-8")
            except UnicodeDecodeError:
                text = raw.decode("utf-8", errors="replace")
                reasons.append(f"{blank.name}: bytes that are not UTF-8 were replaced")
            try:
                json.loads(text)
                nb = nbformat.reads(text, as_version=4)
                nbformat.validate(nb)
            except Exception as error:  # not JSON, not a notebook: nothing of it can be graded
                why = f"the file is not a readable notebook ({type(error).__name__}: {str(error)[:200]})"
                nb = None
        if path.exists():
            shutil.copy2(path, path.with_name(path.name + ".original"))
        if nb is None:
            nb = nbformat.read(blank, as_version=4)
            nb.cells.insert(0, _note_cell(f"{why}; it was graded as the blank assignment."))
            reasons.append(f"{blank.name}: {why}: graded as the blank assignment")
        else:
            seen: set[str | None] = set()  # None: a cell without a grade_id
            for cell in nb.cells:
                grade_id = _nbgrader(cell).get("grade_id")
                if "nbgrader" in cell.metadata and (grade_id not in known or grade_id in seen):
                    del cell.metadata["nbgrader"]
                    reasons.append(
                        f"{blank.name}: a cell with an unknown or repeated grade_id ({str(grade_id)[:40]!r}) counts as an added cell"
                    )
                seen.add(grade_id)
                if len(cell.source) > MAX_CELL_CHARS:
                    cell.source = cell.source[:MAX_CELL_CHARS]
                    reasons.append(f"{blank.name}: a cell longer than {MAX_CELL_CHARS} characters was cut")
                if cell.cell_type == "code":
                    cell.outputs = []
                    cell.execution_count = None
        nbformat.write(nb, path)
    return reasons


def grade_class(
    root: Path, assignment_id: str, students: list[str] | None = None, db_url: str | None = None
) -> list[dict]:
    """Autograde every submission of ``assignment_id`` under submitted/ (``nbgrader autograde`` per
    student), so that each gets a score in the gradebook and a line in the report, whatever it holds.
    Returns, and writes to ``grading_reports/<assignment>.json``, one row per student."""
    import json
    import time

    from nbgrader.api import Gradebook

    root = Path(root).resolve()
    db_url = db_url or f"sqlite:///{root / 'gradebook.db'}"
    api = _api(root, db_url)
    release = root / "exercises" / assignment_id
    submitted = root / "submitted"
    if students is None:
        students = (
            sorted(p.name for p in submitted.iterdir() if (p / assignment_id).is_dir()) if submitted.is_dir() else []
        )
    rows = []
    for student in students:
        folder = submitted / student / assignment_id
        start = time.perf_counter()
        reasons = repair_submission(folder, release)
        result = _safe_autograde(api, assignment_id, student)
        if not result["success"]:
            reasons.append("nbgrader could not grade it: " + _last_error(result))
            for path in folder.glob("*.ipynb"):  # grade the blank release instead, so a 0 is recorded
                path.unlink()
            for blank in release.glob("*.ipynb"):
                shutil.copy(blank, folder / blank.name)
            result = _safe_autograde(api, assignment_id, student)
            if not result["success"]:
                reasons.append("nor could it grade the blank release: " + _last_error(result))
        with Gradebook(db_url) as gb:
            try:
                submission = gb.find_submission(assignment_id, student)
                score, maximum = float(submission.score), float(submission.max_score)
            except Exception:
                score, maximum = 0.0, float(gb.find_assignment(assignment_id).max_score)
        rows.append(
            {
                "student": student,
                "score": score,
                "max_score": maximum,
                "seconds": round(time.perf_counter() - start, 2),
                "reasons": reasons,
            }
        )
    out = root / "grading_reports"
    out.mkdir(exist_ok=True)
    (out / f"{assignment_id}.json").write_text(json.dumps(rows, indent=1))
    return rows


def _safe_autograde(api, assignment_id: str, student: str) -> dict:
    try:
        return api.autograde(assignment_id, student, force=True, create=True)
    except Exception as error:  # nbgrader itself failed on this submission: the next one still runs
        return {"success": False, "error": f"{type(error).__name__}: {error}"}


def _last_error(result: dict) -> str:
    text = str(result.get("error") or result.get("log") or "unknown error")
    lines = [line for line in text.splitlines() if line.strip()]
    return (lines[-1] if lines else text)[:300]


class CourseOverwriteCells(OverwriteCells):
    """nbgrader's OverwriteCells, without its false alarm on untouched releases.

    The gradebook's checksum of a test cell is that of its source *with* the hidden tests, and the
    release's copy has them removed, so nbgrader warns "Attribute 'checksum' for cell ... has changed"
    on every test cell of every submission. Here the warning is given only when the submitted source
    differs from the released one (the student edited the test); the cell is restored either way."""

    _released_source: str | None = None
    _submitted_source: str = ""

    def preprocess_cell(
        self, cell: NotebookNode, resources: dict[str, Any], cell_index: int
    ) -> tuple[NotebookNode, dict[str, Any]]:
        self._released_source = None
        grade_id = _nbgrader(cell).get("grade_id")
        if grade_id is not None and _nbgrader(cell).get("locked"):
            try:
                source = self.gradebook.find_source_cell(grade_id, self.notebook_id, self.assignment_id).source
                self._released_source = _without_hidden_tests(source)
            except Exception:  # MissingEntry and the like: nbgrader's own handling follows
                self._released_source = None
        self._submitted_source = cell.source
        return super().preprocess_cell(cell, resources, cell_index)

    def report_change(self, name: str, attr: str, old: Any, new: Any) -> None:
        if attr == "checksum" and self._released_source is not None:
            if self._submitted_source.strip() == self._released_source.strip():
                self.log.debug("cell %s: the released test, untouched (its hidden tests are put back)", name)
                return
            self.log.warning("Cell %s: the student edited this locked cell; it is restored before grading", name)
        super().report_change(name, attr, old, new)


def _without_hidden_tests(source: str) -> str:
    """A test cell's source as the release shows it (nbgrader's ClearHiddenTests)."""
    cell = NotebookNode(cell_type="code", source=source, metadata={}, outputs=[])
    ClearHiddenTests()._remove_hidden_test_region(cell)
    return cell.source
