"""The layers of docs/architecture.md, enforced: what each part of course_lib may import."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "course_lib"
ARCHITECTURE = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"

# part of course_lib -> the other parts it may import (docs/architecture.md, "What each part may import").
# A part is a subpackage (envs, agents, ...) or a top-level module (evaluate, records, ...).
BASE = {"settings", "seeds"}  # COURSE_QUICK and budget(); the seed rule: everyone may use them
ALLOWED = {
    "settings": set(),
    "seeds": set(),
    "records": set(),
    "tabular": set(),
    "seed_stats": set(),
    "rendering_backend": set(),  # chosen on import course_lib, before anything imports mujoco
    "model_free": {"tabular"},
    "envs": BASE,
    "agents": BASE | {"envs"},
    "controllers": BASE | {"envs"},
    "evaluate": BASE | {"envs", "controllers"},
    "grading": BASE,
    "results": BASE | {"records"},
    "experiments": BASE | {"envs", "agents", "controllers", "evaluate", "records"},
    "viz": BASE | {"envs", "agents", "controllers", "evaluate", "records", "results", "tabular"},
    "analysis": BASE | {"envs", "agents", "controllers", "evaluate", "records", "results", "experiments", "viz"},
    "demo": BASE
    | {"envs", "agents", "controllers", "evaluate", "records", "results", "experiments", "viz", "analysis", "tabular"},
    "cli": BASE | {"envs", "agents", "experiments", "demo", "grading", "sweep", "report"},
    "report": BASE | {"records", "viz"},  # docs/results.md from the result files: reads files, draws with viz
    "__main__": {"cli"},
    # parts that other branches add (h-sweep, h-grading): their rules are written here already
    "sweep": BASE | {"envs", "agents", "controllers", "evaluate", "records", "results", "experiments", "viz"},
    "grading_checks": BASE,
    "offline_mathjax": set(),  # feedback pages load MathJax from a copy beside them (nbgrader only)
}
ALLOWED["grading"] = BASE | {"grading_checks", "grading_harness", "grading_sandbox", "grading_specs"}
# the sandboxed grading (issue #34): the harness runs in the student's process and builds the calls'
# inputs (envs); the sandbox starts it; the specs are the grader-only hidden tests as data
ALLOWED["grading_harness"] = BASE | {"envs"}
ALLOWED["grading_sandbox"] = BASE
ALLOWED["grading_specs"] = BASE | {"envs", "agents", "experiments"}  # 12b loads and measures a checkpoint


def part_of(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    return rel.parts[0].removesuffix(".py")


def imported_parts(path: Path) -> dict[str, int]:
    """The parts of course_lib a file imports (also inside functions), with a line of each."""
    found: dict[str, int] = {}
    for node in ast.walk(ast.parse(path.read_text())):
        names = []
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] if node.module != "course_lib" else [f"course_lib.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        for name in names:
            parts = name.split(".")
            if parts[0] == "course_lib" and len(parts) > 1:
                found.setdefault(parts[1], node.lineno)
    return found


FILES = sorted(p for p in PACKAGE.rglob("*.py") if p.name != "__init__.py" or p.parent != PACKAGE)


def test_every_part_has_a_rule_and_is_in_the_map():
    parts = {part_of(p) for p in FILES}
    assert parts <= set(ALLOWED), f"parts without a rule: {parts - set(ALLOWED)}"
    text = ARCHITECTURE.read_text()
    missing = [p for p in parts if f"`{p}" not in text]
    assert not missing, f"docs/architecture.md does not mention {missing}"


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_follow_the_layers(path):
    part = part_of(path)
    bad = {other: line for other, line in imported_parts(path).items() if other != part and other not in ALLOWED[part]}
    assert not bad, (
        f"course_lib/{path.relative_to(PACKAGE)} ({part}) imports {bad} (line numbers); "
        f"{part} may import only {sorted(ALLOWED[part]) or 'nothing'} (docs/architecture.md)"
    )


def test_the_layer_check_sees_imports_inside_functions(tmp_path):
    source = tmp_path / "x.py"
    source.write_text(
        "import course_lib.envs\ndef f():\n    from course_lib.agents import PPO\n"
        "    from course_lib import experiments\n"
    )
    assert imported_parts(source) == {"envs": 1, "agents": 3, "experiments": 4}
    assert "agents" not in ALLOWED["envs"] and "experiments" not in ALLOWED["agents"]


def unannotated(path: Path, text: str | None = None) -> list[str]:
    """Public functions and methods of public classes (names not starting with _) whose
    parameters (self and cls aside) or return type are not annotated."""
    out = []

    def visit(body, prefix, in_class):
        for node in body:
            if isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
                visit(node.body, f"{prefix}{node.name}.", True)
            elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and not node.name.startswith("_"):
                args = node.args.posonlyargs + node.args.args + node.args.kwonlyargs
                static = any(isinstance(d, ast.Name) and d.id == "staticmethod" for d in node.decorator_list)
                if in_class and not static and args and args[0].arg in ("self", "cls"):
                    args = args[1:]
                args += [a for a in (node.args.vararg, node.args.kwarg) if a is not None]
                bare = [a.arg for a in args if a.annotation is None]
                if bare or node.returns is None:
                    what = ", ".join(bare) + (
                        " and the return type"
                        if bare and node.returns is None
                        else "the return type"
                        if node.returns is None
                        else ""
                    )
                    out.append(f"course_lib/{path.relative_to(PACKAGE)}:{node.lineno} {prefix}{node.name}: {what}")

    visit(ast.parse(path.read_text() if text is None else text).body, "", False)
    return out


def test_every_public_function_is_annotated():
    missing = [m for path in [*FILES, PACKAGE / "__init__.py"] for m in unannotated(path)]
    assert not missing, f"{len(missing)} public functions lack annotations:\n" + "\n".join(missing)


def test_the_annotation_check_finds_bare_parameters_and_returns():
    text = (
        "class A:\n    def f(self, x: int) -> int:\n        return x\n    def g(self, y):\n        pass\n"
        "    def _h(self, z):\n        pass\ndef _private(z):\n    pass\ndef k(*args: int, **kw) -> None:\n    pass\n"
        "def m(a: int):\n    pass\n"
    )
    found = [m.split(" ", 1)[1] for m in unannotated(PACKAGE / "envs" / "example.py", text)]
    assert found == ["A.g: y and the return type", "k: kw", "m: the return type"]
