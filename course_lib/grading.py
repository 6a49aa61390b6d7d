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
from nbgrader.preprocessors import ClearHiddenTests, Execute, NbGraderPreprocessor
from traitlets import Dict, Integer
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
    kept = []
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
