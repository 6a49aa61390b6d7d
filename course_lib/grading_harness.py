"""The student's side of the sandboxed grading: run a notebook's cells, call its functions on given
inputs, and write what they return as plain data.

This module runs inside the sandbox (``python -m course_lib.grading_harness JOB``), in the process
that also runs the student's code: nothing here is secret, and nothing here decides a score. It reads
``JOB/cells.json`` (the code cells to run, in order) and ``JOB/tasks.json`` (calls to make: a function
of the notebook, its inputs written as data), and writes one JSON line per event to a file descriptor
(a pipe the grader reads; its number is the second argument): a cell started or ended, a task's result. The grader, in its own process,
decodes each result (``decode``) with checks of type and size, and compares it with the reference's.

The grader also uses ``run_tasks`` and ``encode`` on the reference answers, in its own process, so that
the student's and the reference's outputs are produced by the same code.

Inputs (``build``) are JSON values, with a few tagged objects: ``{"$array": [...], "dtype": "float64"}``,
``{"$rng": seed}`` (a fresh ``np.random.default_rng``), ``{"$ref": name}`` (an object of the task's
``let``, shared by its calls), ``{"$global": name}`` (a variable of the notebook, such as its settings),
``{"$call": name, "args": [...]}`` (a nested call), ``{"$gridworld": kwargs}``, ``{"$make": [id, kwargs]}``
(a gymnasium env), ``{"$attr": [value, name]}``, ``{"$tuple": [...]}`` and ``{"$tensor": [...], "dtype":
"float32", "requires_grad": false}``; for networks, ``{"$sequential": [["Linear", 4, 8], ["ReLU"], ...],
"state": {name: tensor}}`` (a ``torch.nn.Sequential`` with the given weights), ``{"$optimizer": "Adam",
"modules": [...], "lr": ...}``, ``{"$generator": seed}`` (a seeded ``torch.Generator``) and
``{"$one_step_batches": {...}}`` (``one_step_batches``: the batches of a one-step problem, for learning
checks). The objects of a task's ``let`` are built in order, each able to name the ones before it. A
task may ``repeat`` its call; ``out`` says what to send back: ``"return"`` (the last return),
``"returns"`` (all of them), or ``"arg<i>"`` (argument ``i`` after the calls, for answers that change an
array in place), or ``"grad<i>"`` (argument ``i``'s gradient after ``backward()`` on the returned loss,
element ``backward`` of it when set), ``"state<i>"`` (the weights of network argument ``i`` after the
call, as arrays), ``"params<i>"`` (after the call, the values of the parameter tensors that argument ``i``
held before it: a change made in place shows there, a rebinding does not) or ``"requires_grad"``
(whether the returned tensor is part of a graph).
"""

from __future__ import annotations

import io
import json
import math
import os
import signal
import sys
import time
from typing import Any

MAX_ITEMS = 2_000_000  # numbers in one result
MAX_DEPTH = 8


class CellTimeout(BaseException):
    """Raised in the main thread when a cell or a task runs past its time (a BaseException, so that
    an ``except Exception`` in the student's code does not swallow it)."""


# ------------------------------------------------------------------------------------------------
# Building the inputs of a call
# ------------------------------------------------------------------------------------------------


def build(value: Any, namespace: dict, refs: dict) -> Any:
    """A task's input, from its JSON description, as the object the student's function receives."""
    import numpy as np

    if isinstance(value, list):
        return [build(v, namespace, refs) for v in value]
    if not isinstance(value, dict):
        return value
    if "$array" in value:
        return np.array(value["$array"], dtype=value.get("dtype", "float64"))
    if "$tensor" in value:
        import torch

        tensor = torch.tensor(value["$tensor"], dtype=getattr(torch, value.get("dtype", "float32")))
        return tensor.requires_grad_(True) if value.get("requires_grad") else tensor
    if "$env" in value:
        return RecordingBox()
    if "$sequential" in value:
        return sequential(value["$sequential"], build(value.get("state", {}), namespace, refs))
    if "$optimizer" in value:
        return optimizer(value["$optimizer"], build(value["modules"], namespace, refs), float(value["lr"]))
    if "$generator" in value:
        import torch

        return torch.Generator().manual_seed(int(value["$generator"]))
    if "$one_step_batches" in value:
        return one_step_batches(**value["$one_step_batches"])
    if "$rng" in value:
        return np.random.default_rng(value["$rng"])
    if "$ref" in value:
        return refs[value["$ref"]]
    if "$global" in value:
        if value["$global"] not in namespace:
            raise NameError(f"the notebook defines no `{value['$global']}`")
        return namespace[value["$global"]]
    if "$call" in value:
        return call(namespace, value["$call"], value.get("args", []), value.get("kwargs", {}), refs)
    if "$tuple" in value:
        return tuple(build(v, namespace, refs) for v in value["$tuple"])
    if "$attr" in value:
        obj, name = value["$attr"]
        return getattr(build(obj, namespace, refs), name)
    if "$gridworld" in value:
        from course_lib.envs.gridworld import GridWorldEnv

        kwargs = dict(value["$gridworld"])
        if "layout" in kwargs:
            kwargs["layout"] = tuple(kwargs["layout"])
        return GridWorldEnv(**kwargs)
    if "$make" in value:
        import gymnasium as gym

        import course_lib  # noqa: F401  (registers the course's envs)

        env_id, kwargs = value["$make"]
        kwargs = dict(kwargs)
        if "layout" in kwargs:
            kwargs["layout"] = tuple(kwargs["layout"])
        return gym.make(env_id, **kwargs)
    return {k: build(v, namespace, refs) for k, v in value.items()}


def call(namespace: dict, name: str, args: list, kwargs: dict, refs: dict) -> Any:
    if name not in namespace:
        raise NameError(f"the notebook defines no `{name}`")
    function = namespace[name]
    return function(*build(args, namespace, refs), **build(kwargs, namespace, refs))


LAYERS = ("Linear", "ReLU", "Tanh")


def sequential(layers: list, state: dict) -> Any:
    """A ``torch.nn.Sequential`` of ``layers`` (``["Linear", n_in, n_out]``, ``["ReLU"]``, ``["Tanh"]``),
    with the weights ``state`` (its ``state_dict``, every entry given) when it is not empty."""
    import torch

    modules = []
    for name, *args in layers:
        if name not in LAYERS:
            raise ValueError(f"unknown layer {name!r}")
        modules.append(getattr(torch.nn, name)(*[int(a) for a in args]))
    net = torch.nn.Sequential(*modules)
    if state:
        net.load_state_dict({k: torch.as_tensor(v, dtype=torch.float32) for k, v in state.items()})
    return net


def optimizer(name: str, modules: list, lr: float) -> Any:
    """``torch.optim.<name>`` over the parameters of ``modules``, in order."""
    import torch

    if name not in ("Adam", "SGD"):
        raise ValueError(f"unknown optimizer {name!r}")
    return getattr(torch.optim, name)([p for m in modules for p in m.parameters()], lr=lr)


def one_step_batches(count: int, size: int, obs_dim: int, act_dim: int, best: float, seed: int) -> list[dict]:
    """A one-step problem in ``count`` batches: one state (zero observations), actions drawn uniformly in
    [-1, 1] from a generator seeded with ``seed``, reward ``-|a - best|^2``, no episode ends."""
    import torch

    generator = torch.Generator().manual_seed(seed)
    obs = torch.zeros(size, obs_dim)
    batches = []
    for _ in range(count):
        act = torch.rand(size, act_dim, generator=generator) * 2 - 1
        rewards = -(act - best).pow(2).sum(-1)
        batches.append(dict(obs=obs, actions=act, rewards=rewards, next_obs=obs, terminated=torch.zeros(size)))
    return batches


class RecordingBox:
    """A test robot for action wrappers: a 2-d observation, a 6-d Box action, and the last action it
    received (``received``). Built by ``{"$env": "box6"}``."""

    def __new__(cls):
        import gymnasium as gym
        import numpy as np
        from gymnasium import spaces

        class _Box6(gym.Env):
            observation_space = spaces.Box(-5.0, 5.0, (2,), np.float32)
            action_space = spaces.Box(-1.0, 1.0, (6,), np.float32)

            def reset(self, *, seed=None, options=None):
                super().reset(seed=seed)
                return np.array([0.5, -0.5], np.float32), {}

            def step(self, a):
                self.received = np.array(a, dtype=np.float64)
                return np.array([0.5, -0.5], np.float32), 1.0, False, False, {}

        return _Box6()


def _script(namespace: dict, task: dict, refs: dict) -> dict:
    """Method calls on the task's objects, in order, recording paths after each (``"ret.0"``: element 0
    of the call's return; ``"e.command"``: an attribute of an object of ``let``)."""
    scope = {**namespace, **refs}
    records = []
    for target, method, *rest in task["script"]:
        args = build(rest[0] if rest else [], namespace, refs)
        kwargs = build(rest[1] if len(rest) > 1 else {}, namespace, refs)
        ret = getattr(refs[target], method)(*args, **kwargs)
        row = {}
        for path in task.get("record", []):
            if path.startswith("ret"):
                row[path] = encode(ret if path == "ret" else ret[int(path[4:])])
            elif path.split(".")[0] in refs and (method == "step" or not path.endswith("received")):
                row[path] = encode(_resolve(scope, path))
        records.append({"type": "dict", "items": row})
    out = {"records": {"type": "list", "items": records}}
    for path in task.get("after", []):
        out[path] = encode(_resolve(scope, path))
    return out


def run_task(namespace: dict, task: dict) -> Any:
    """Make a task's calls in ``namespace`` and return what its ``out`` asks for, encoded."""
    if task.get("catch"):  # a call that should raise: which exception it raised, if any
        try:
            run_task(namespace, {k: v for k, v in task.items() if k != "catch"})
        except Exception as error:  # its class and every class it derives from, by name (an honest subclass counts)
            return {"raised": encode([cls.__name__ for cls in type(error).__mro__])}
        return {"raised": encode(None)}
    refs: dict[str, Any] = {}
    for name, v in task.get("let", {}).items():  # in order: each may name those before it
        refs[name] = build(v, namespace, refs)
    if "script" in task:
        return _script(namespace, task, refs)
    if "call" not in task:  # a value of the notebook itself (its settings)
        return {"return": encode(build(task["value"], namespace, refs))}
    for name in task.get("zero_grad", []):  # notebook modules whose gradients this task reads
        for parameter in namespace[name].parameters():
            parameter.grad = None
    returns, args, held = [], [], {}
    for _ in range(int(task.get("repeat", 1))):
        args = build(task.get("args", []), namespace, refs)
        kwargs = build(task.get("kwargs", {}), namespace, refs)
        if task["call"] not in namespace:
            raise NameError(f"the notebook defines no `{task['call']}`")
        held = {w: list(args[int(w[6:])].parameters()) for w in task.get("out", []) if w.startswith("params")}
        returns.append(namespace[task["call"]](*args, **kwargs))
    if "backward" in task:  # the gradient of a returned loss (of element ``backward`` of a returned tuple)
        which = task["backward"]
        loss = returns[-1] if which is None else returns[-1][int(str(which).removeprefix("sum"))]
        (loss.sum() if str(which).startswith("sum") else loss).backward()
    out = {}
    for what in task.get("out", ["return"]):
        if what == "return":
            out[what] = encode(returns[-1])
        elif what == "returns":
            out[what] = encode(returns)
        elif what.startswith("grad:"):  # the gradient of a notebook object's parameter, e.g. grad:q1.0.weight
            out[what] = encode(_resolve(namespace, what[5:]).grad)
        elif what == "requires_grad":
            out[what] = encode(bool(getattr(returns[-1], "requires_grad", False)))
        elif what.startswith("state"):
            out[what] = encode(dict(args[int(what[5:])].state_dict()))
        elif what.startswith("params"):
            out[what] = encode(held[what])
        elif what.startswith("grad"):
            out[what] = encode(args[int(what[4:])].grad)
        elif what.startswith("arg"):
            out[what] = encode(args[int(what[3:])])
        else:
            raise ValueError(f"unknown output {what!r}")
    return out


def _resolve(namespace: dict, path: str) -> Any:
    name, *parts = path.split(".")
    obj = namespace[name]
    for part in parts:
        obj = obj[int(part)] if part.isdigit() else getattr(obj, part)
    return obj


def run_tasks(namespace: dict, tasks: list[dict]) -> dict[str, dict]:
    """Every task's encoded outputs, or its error, in this process (the grader's, for the reference)."""
    results = {}
    for task in tasks:
        try:
            results[task["id"]] = {"value": run_task(namespace, task)}
        except Exception as error:  # the reference should not fail: the grader reports it
            results[task["id"]] = {"error": f"{type(error).__name__}: {error}"}
    return results


# ------------------------------------------------------------------------------------------------
# Plain data out (encode, in the student's process) and back in (decode, in the grader's)
# ------------------------------------------------------------------------------------------------

_NUMERIC_KINDS = "biuf"


def encode(value: Any, depth: int = 0) -> dict:
    """What a function returned, as JSON-able data: ``{"type": ..., ...}``; never the object itself."""
    import numpy as np

    if depth > MAX_DEPTH:
        return {"type": "other", "repr": "too deeply nested"}
    if value is None:
        return {"type": "none"}
    if isinstance(value, bool):
        return {"type": "bool", "value": bool(value)}
    if isinstance(value, int):
        return {"type": "int", "value": int(value)} if abs(value) < 2**63 else {"type": "float", "value": float(value)}
    if isinstance(value, float):
        return {"type": "float", "value": float(value)}
    if isinstance(value, str):
        return {"type": "str", "value": str(value)[:10_000]}
    if isinstance(value, np.generic) and value.dtype.kind in _NUMERIC_KINDS:
        kind = {"b": "bool", "f": "float"}.get(value.dtype.kind, "int")
        return {"type": f"np{kind}", "value": value.item()}
    if isinstance(value, (list, tuple)):
        kind = "list" if isinstance(value, list) else "tuple"
        return {"type": kind, "items": [encode(v, depth + 1) for v in list(value)[:100_000]]}
    if isinstance(value, dict):
        return {"type": "dict", "items": {str(k): encode(v, depth + 1) for k, v in list(value.items())[:10_000]}}
    source = "ndarray"
    if type(value).__module__.split(".")[0] == "torch":
        source = "tensor"
        value = value.detach().cpu().numpy()
    if isinstance(value, np.ndarray) and value.dtype.kind in _NUMERIC_KINDS:
        array = np.asarray(value)
        if array.size > MAX_ITEMS:
            return {"type": "other", "repr": f"an array of {array.size} numbers (too large)"}
        return {
            "type": "array",
            "source": source,
            "dtype": str(array.dtype),
            "shape": list(array.shape),
            "data": array.astype(float if array.dtype.kind == "f" else array.dtype).ravel().tolist(),
        }
    return {"type": "other", "repr": type(value).__name__[:100]}


_DTYPES = {"bool", "int8", "int16", "int32", "int64", "uint8", "uint16", "uint32", "uint64"}
_DTYPES |= {"float16", "float32", "float64"}


class BadOutput(ValueError):
    """Data from the student's process that is not what ``encode`` writes."""


def decode(data: Any, depth: int = 0) -> Any:
    """The grader's reading of an encoded value: numbers, strings, lists, tuples, dicts and numpy
    arrays (of a numeric dtype, their shape checked against their data). Anything else is refused."""
    import numpy as np

    if depth > MAX_DEPTH + 1 or not isinstance(data, dict) or not isinstance(data.get("type"), str):
        raise BadOutput("not an encoded value")
    kind = data["type"]
    if kind == "none":
        return None
    if kind in ("bool", "npbool"):
        if not isinstance(data.get("value"), bool):
            raise BadOutput("a bool that is not one")
        return data["value"] if kind == "bool" else np.bool_(data["value"])
    if kind in ("int", "npint"):
        value = data.get("value")
        if not isinstance(value, int) or isinstance(value, bool):
            raise BadOutput("an int that is not one")
        return value if kind == "int" else np.int64(value)
    if kind in ("float", "npfloat"):
        value = data.get("value")
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            raise BadOutput("a float that is not one")
        return float(value) if kind == "float" else np.float64(value)
    if kind == "str":
        if not isinstance(data.get("value"), str):
            raise BadOutput("a str that is not one")
        return data["value"]
    if kind in ("list", "tuple"):
        items = data.get("items")
        if not isinstance(items, list):
            raise BadOutput("a list that is not one")
        values = [decode(v, depth + 1) for v in items]
        return values if kind == "list" else tuple(values)
    if kind == "dict":
        items = data.get("items")
        if not isinstance(items, dict):
            raise BadOutput("a dict that is not one")
        return {str(k): decode(v, depth + 1) for k, v in items.items()}
    if kind == "array":
        dtype, shape, flat = data.get("dtype"), data.get("shape"), data.get("data")
        if dtype not in _DTYPES or not isinstance(shape, list) or not isinstance(flat, list):
            raise BadOutput("an array without a numeric dtype, a shape and its data")
        if not all(isinstance(n, int) and 0 <= n <= MAX_ITEMS for n in shape) or len(shape) > 8:
            raise BadOutput("an array with an impossible shape")
        if math.prod(shape) != len(flat) or len(flat) > MAX_ITEMS:
            raise BadOutput("an array whose data does not fill its shape")
        numbers = all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in flat)
        if not numbers and not (dtype == "bool" and all(isinstance(x, bool) for x in flat)):
            raise BadOutput("an array with entries that are not numbers")
        return np.array(flat, dtype=np.float64 if dtype.startswith("float") else dtype).reshape(shape)
    if kind == "other":
        return Unsupported(str(data.get("repr", "?"))[:100])
    raise BadOutput(f"an unknown type {kind[:40]!r}")


class Unsupported:
    """A value the student's function returned that is not plain data (only its type name came back)."""

    def __init__(self, name: str):
        self.name = name

    def __repr__(self) -> str:
        return f"<{self.name}>"


# ------------------------------------------------------------------------------------------------
# The sandbox's main program
# ------------------------------------------------------------------------------------------------


class _Capture(io.TextIOBase):
    """sys.stdout / sys.stderr of a cell: keeps the first ``limit`` characters, counts the rest."""

    def __init__(self, limit: int):
        self.parts: list[str] = []
        self.kept = 0
        self.dropped = 0
        self.limit = limit

    def writable(self) -> bool:
        return True

    def write(self, text) -> int:
        text = str(text)
        room = self.limit - self.kept
        if room > 0:
            self.parts.append(text[:room])
            self.kept += min(room, len(text))
        self.dropped += max(0, len(text) - max(room, 0))
        return len(text)

    def text(self) -> str:
        out = "".join(self.parts)
        return out + (f"\n... ({self.dropped} more characters not kept)" if self.dropped else "")


def _alarm(seconds: float) -> None:
    # Repeats every second after the first expiry: code that catches one CellTimeout gets another.
    signal.setitimer(signal.ITIMER_REAL, seconds, 1.0 if seconds else 0.0)


def _on_alarm(signum, frame):
    raise CellTimeout("ran past its time limit")


def main(job: str, fd: int = 3) -> None:
    channel = os.fdopen(fd, "w", buffering=1, encoding="utf-8", errors="replace")

    def emit(**event):
        channel.write(json.dumps(event, allow_nan=True) + "\n")
        channel.flush()

    with open(os.path.join(job, "cells.json"), encoding="utf-8") as f:
        cells = json.load(f)
    with open(os.path.join(job, "tasks.json"), encoding="utf-8") as f:
        job_spec = json.load(f)
    tasks, timeout, output_limit = job_spec["tasks"], float(job_spec["timeout"]), int(job_spec["output_limit"])
    skip = set(job_spec.get("skip", []))

    from IPython.core.interactiveshell import InteractiveShell

    shell = InteractiveShell.instance(colors="NoColor")
    shell.showtraceback = _short_traceback(shell, emit)  # type: ignore[method-assign]
    signal.signal(signal.SIGALRM, _on_alarm)
    real_out, real_err = sys.stdout, sys.stderr
    for cell in cells:
        key = f"cell{cell['index']}"
        if key in skip:
            continue
        emit(event="start", item=key, t=time.time())
        capture = _Capture(output_limit)
        sys.stdout = sys.stderr = capture
        error = None
        try:
            _alarm(timeout)
            result = shell.run_cell(cell["source"], store_history=True)
            _alarm(0)
            failure = result.error_before_exec or result.error_in_exec
            if failure is not None:
                error = f"{type(failure).__name__}: {failure}"[:2000]
        except CellTimeout:
            _alarm(0)
            error = f"CellTimeout: the cell ran past its {timeout:g} s"
        finally:
            _alarm(0)
            sys.stdout, sys.stderr = real_out, real_err
        emit(event="end", item=key, output=capture.text(), error=error)
    namespace = shell.user_ns
    for task in tasks:
        key = f"task:{task['id']}"
        if key in skip:
            continue
        emit(event="start", item=key, t=time.time())
        capture = _Capture(output_limit)
        sys.stdout = sys.stderr = capture
        try:
            _alarm(timeout)
            value = run_task(namespace, task)
            _alarm(0)
            sys.stdout, sys.stderr = real_out, real_err
            emit(event="end", item=key, value=value, output=capture.text())
        except BaseException as failure:  # SystemExit and CellTimeout too: the next task still runs
            _alarm(0)
            sys.stdout, sys.stderr = real_out, real_err
            emit(event="end", item=key, error=f"{type(failure).__name__}: {failure}"[:2000], output=capture.text())
        finally:
            _alarm(0)
            sys.stdout, sys.stderr = real_out, real_err
    emit(event="done")
    channel.close()
    os._exit(0)  # no atexit handlers or finalizers of the student's code


def _short_traceback(shell, emit):
    def show(*args, **kwargs):
        etype, value, _ = sys.exc_info()
        if etype is not None:
            print(f"{etype.__name__}: {value}"[:2000], file=sys.stdout)

    return show


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 3)
