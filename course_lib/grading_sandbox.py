"""Run a student's notebook in a sandbox and read back what it computed, as plain data.

The student's process (``course_lib.grading_harness``) runs under bubblewrap (``bwrap``): it sees the
system's programs and libraries, the Python environment and ``course_lib`` read-only, with
``course_lib/grading_specs`` (the hidden inputs and checks), ``course_lib/checkpoints`` and the
assignment's reference modules hidden, and the course's result files (``benchmarks/results``, public:
the chapters read them) read-only; it does not see the course folder (``solutions/``, the gradebook,
the release, other students' submissions) nor the home directory. It has its own ``/tmp`` (a small
tmpfs), no network, no capabilities, and limits on CPU time, memory, processes, file size and open
files (``prlimit``). Its events come back through a pipe, read here up to a size limit; its printed
output is kept up to a limit and the rest dropped. A run that stops early (an endless loop that ignores
the time limit, ``os._exit``, a crash, a limit hit) is run again without the cell or task it was in,
so that it costs that part only.

Without ``bwrap`` (or where it cannot start), ``run`` raises ``SandboxUnavailable``: grading never falls
back to an unsandboxed run unless asked for (``sandbox=False``, which still keeps the scoring outside
the student's process and the limits, and says so on every submission).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
HIDDEN_DIRS = ("grading_specs", "checkpoints")
RESULTS = PACKAGE.parent / "benchmarks" / "results"


class SandboxUnavailable(RuntimeError):
    """bubblewrap is missing or cannot create a sandbox on this machine."""


@dataclass
class Limits:
    timeout: float = 30.0  # seconds of wall-clock per cell and per task
    cpu_seconds: int = 600  # per run of the process
    memory_bytes: int = 6 * 1024**3  # address space
    processes: int = 512  # beyond those the user already runs
    file_bytes: int = 64 * 1024**2
    tmp_bytes: int = 256 * 1024**2
    output_chars: int = 20_000  # printed output kept per cell
    channel_bytes: int = 64 * 1024**2  # events read back in all
    attempts: int = 6


@dataclass
class Outcome:
    """What came back from the student's process: per cell its output and error, per task its
    (still encoded) value or error, and why items were skipped."""

    cells: dict[int, dict] = field(default_factory=dict)
    tasks: dict[str, dict] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    seconds: float = 0.0
    sandboxed: bool = True


def bwrap_path() -> str | None:
    return shutil.which("bwrap")


def _python_roots() -> list[str]:
    """Folders the interpreter needs: the environment, and the base installation it points to."""
    roots = {os.path.realpath(sys.prefix), os.path.realpath(sys.base_prefix), os.path.realpath(sys.exec_prefix)}
    roots.add(os.path.dirname(os.path.dirname(os.path.realpath(sys.executable))))
    return sorted(r for r in roots if r not in ("/", "/usr"))


def _etc_files() -> list[str]:
    wanted: tuple[str, ...] = (
        "ld.so.cache",
        "ld.so.conf",
        "ld.so.conf.d",
        "passwd",
        "group",
        "nsswitch.conf",
        "localtime",
    )
    wanted += ("alternatives", "fonts", "mime.types")
    return [f"/etc/{name}" for name in wanted if os.path.exists(f"/etc/{name}")]


def bwrap_command(job: Path, hide: list[str], fd: int = 3) -> list[str]:
    """The bubblewrap command line that runs the harness on ``job`` (mounted read-only at /job)."""
    command = [bwrap_path() or "bwrap", "--unshare-all", "--unshare-user", "--uid", "65534", "--gid", "65534"]
    command += ["--die-with-parent", "--new-session", "--cap-drop", "ALL", "--clearenv"]
    # The private /tmp first: the binds below then sit on top of it, so a course, a venv or a job folder
    # that lives under /tmp (a CI runner's clone, pytest's tmp_path) stays visible inside.
    command += ["--size", str(Limits.tmp_bytes), "--tmpfs", "/tmp"]
    command += ["--ro-bind", "/usr", "/usr"]
    for name in ("lib", "lib64", "bin", "sbin"):
        path = Path("/") / name
        if path.is_symlink():
            command += ["--symlink", os.readlink(path), str(path)]
        elif path.is_dir():
            command += ["--ro-bind", str(path), str(path)]
    for etc in _etc_files():
        command += ["--ro-bind", etc, etc]
    for root in _python_roots():
        command += ["--ro-bind", root, root]
    command += ["--ro-bind", str(PACKAGE), str(PACKAGE)]
    if RESULTS.is_dir():  # the course's measured results, which chapters and assignments read (public)
        command += ["--ro-bind", str(RESULTS), str(RESULTS)]
    for name in HIDDEN_DIRS:
        if (PACKAGE / name).is_dir():
            command += ["--tmpfs", str(PACKAGE / name)]
    for module in hide:  # the assignment's reference answers: a module that says so, or an empty folder
        if (PACKAGE / module).is_dir():
            command += ["--tmpfs", str(PACKAGE / module)]
        else:
            command += ["--ro-bind", str(job / "hidden_module.py"), str(PACKAGE / module)]
    command += ["--proc", "/proc", "--dev", "/dev"]
    command += ["--ro-bind", str(job), "/job", "--chdir", "/tmp"]
    env = {
        "HOME": "/tmp",
        "PATH": f"{os.path.dirname(sys.executable)}:/usr/bin:/bin",
        "MPLBACKEND": "Agg",
        "IPYTHONDIR": "/tmp/.ipython",
        "MPLCONFIGDIR": "/tmp/.mpl",
        "PYTHONDONTWRITEBYTECODE": "1",
        # the very course_lib the grader runs (mounted above), not whichever one the venv's install points to
        "PYTHONPATH": str(PACKAGE.parent),
        "OMP_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        "COURSE_QUICK": os.environ.get("COURSE_QUICK", ""),
        "LANG": "C.UTF-8",
    }
    for key, value in env.items():
        command += ["--setenv", key, value]
    return command + [sys.executable, "-m", "course_lib.grading_harness", "/job", str(fd)]


def _plain_command(job: Path, fd: int) -> list[str]:
    return [sys.executable, "-m", "course_lib.grading_harness", str(job), str(fd)]


def _prlimit(limits: Limits) -> list[str]:
    processes = limits.processes + _processes_of_this_user()
    return [
        "prlimit",
        f"--cpu={limits.cpu_seconds}",
        f"--as={limits.memory_bytes}",
        f"--nproc={processes}",
        f"--fsize={limits.file_bytes}",
        "--nofile=256",
        "--core=0",
        "--",
    ]


def _processes_of_this_user() -> int:
    try:
        uid = os.getuid()
        count = 0
        for pid in os.listdir("/proc"):
            if pid.isdigit():
                try:
                    with open(f"/proc/{pid}/status") as status:
                        for line in status:
                            if line.startswith("Uid:"):
                                count += int(line.split()[1]) == uid
                                break
                    count += len(os.listdir(f"/proc/{pid}/task")) - 1
                except OSError:
                    pass
        return count
    except OSError:
        return 4096


_PROBE: dict[str, str | None] = {}


def probe() -> str | None:
    """None when a bubblewrap sandbox starts on this machine, else why not (checked once)."""
    if "result" in _PROBE:
        return _PROBE["result"]
    path = bwrap_path()
    if path is None:
        reason: str | None = "bubblewrap (`bwrap`) is not installed (Debian/Ubuntu: `apt-get install bubblewrap`)"
    else:
        with tempfile.TemporaryDirectory() as tmp:
            command = bwrap_command(Path(tmp), [])[:-5] + ["/bin/sh", "-c", "echo ok"]
            try:
                run = subprocess.run(command, capture_output=True, text=True, timeout=30)
                ok = run.returncode == 0 and run.stdout.strip() == "ok"
                reason = None if ok else f"bwrap cannot create a sandbox here: {run.stderr.strip()[:300]}"
            except (OSError, subprocess.SubprocessError) as error:
                reason = f"bwrap cannot create a sandbox here: {error}"
    _PROBE["result"] = reason
    return reason


class _Reader(threading.Thread):
    """Reads a pipe to its end, keeping at most ``limit`` bytes."""

    def __init__(self, stream, limit: int):
        super().__init__(daemon=True)
        self.stream, self.limit = stream, limit
        self.data = bytearray()
        self.dropped = 0
        self.last_read = time.monotonic()

    def run(self) -> None:
        while True:
            chunk = self.stream.read1(65536) if hasattr(self.stream, "read1") else self.stream.read(65536)
            if not chunk:
                break
            self.last_read = time.monotonic()
            room = self.limit - len(self.data)
            if room > 0:
                self.data += chunk[:room]
            self.dropped += max(0, len(chunk) - max(room, 0))


def _events(data: bytes) -> list[dict]:
    events = []
    for line in data.decode("utf-8", errors="replace").splitlines():
        try:
            event = json.loads(line)
        except (ValueError, RecursionError):
            continue
        if isinstance(event, dict) and isinstance(event.get("event"), str):
            events.append(event)
    return events


HIDDEN_MODULE = (
    "raise ImportError('this module holds the reference answers of the assignment being graded: '\n"
    "                  'it is not available while the assignment is graded')\n"
)


def run(
    cells: list[dict],
    tasks: list[dict],
    limits: Limits | None = None,
    hide: list[str] | None = None,
    sandbox: bool = True,
) -> Outcome:
    """Run ``cells`` ({"index", "source"}) then ``tasks`` in a fresh sandboxed process; see the module doc."""
    limits = limits or Limits()
    missing = [h for h in hide or [] if not (PACKAGE / h).exists()]
    if missing:
        raise ValueError(f"the spec hides course_lib/{missing[0]}, which does not exist")
    if sandbox:
        reason = probe()
        if reason:
            raise SandboxUnavailable(reason)
    outcome = Outcome(sandboxed=sandbox)
    start = time.perf_counter()
    skip: dict[str, str] = {}
    with tempfile.TemporaryDirectory(prefix="course-grade-") as tmp:
        job = Path(tmp)
        (job / "cells.json").write_text(json.dumps(cells))
        (job / "hidden_module.py").write_text(HIDDEN_MODULE)
        os.chmod(job, 0o755)
        for _ in range(limits.attempts):
            spec = {"tasks": tasks, "timeout": limits.timeout, "output_limit": limits.output_chars}
            spec["skip"] = sorted(skip)
            (job / "tasks.json").write_text(json.dumps(spec))
            for name in ("cells.json", "tasks.json", "hidden_module.py"):
                os.chmod(job / name, 0o644)
            events, returncode, why = _run_once(job, limits, hide or [], sandbox)
            current = None
            for event in events:
                item = event.get("item")
                if event["event"] == "start" and isinstance(item, str):
                    current = item
                elif event["event"] == "end" and isinstance(item, str):
                    current = None
                    if item.startswith("cell") and item[4:].isdigit():
                        outcome.cells.setdefault(int(item[4:]), event)
                    elif item.startswith("task:"):
                        outcome.tasks.setdefault(item[5:], event)
                        skip.setdefault(item, "done")
            if any(e["event"] == "done" for e in events):
                break
            stopped = why or f"the process ended (exit status {returncode})"
            if current is None or current in skip:
                outcome.notes.append(f"the notebook's process stopped outside any cell: {stopped}")
                break
            skip[current] = stopped
            outcome.skipped[current] = stopped
            if current.startswith("cell") and current[4:].isdigit():
                outcome.cells[int(current[4:])] = {"output": "", "error": f"not run to its end: {stopped}"}
    outcome.seconds = time.perf_counter() - start
    return outcome


def _run_once(job: Path, limits: Limits, hide: list[str], sandbox: bool) -> tuple[list[dict], int | None, str]:
    read_end, write_end = os.pipe()
    command = _prlimit(limits) + (bwrap_command(job, hide, write_end) if sandbox else _plain_command(job, write_end))
    env = None if sandbox else {"PATH": os.environ.get("PATH", ""), "HOME": str(job), "MPLBACKEND": "Agg"}

    process = subprocess.Popen(
        command,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        pass_fds=(write_end,),
        start_new_session=True,
        env=env,
        cwd=str(job),
    )
    os.close(write_end)
    channel = _Reader(os.fdopen(read_end, "rb"), limits.channel_bytes)
    output = _Reader(process.stdout, 100_000)
    channel.start()
    output.start()
    why = ""
    started = time.monotonic()
    item_started = started
    seen = 0
    while process.poll() is None:
        time.sleep(0.1)
        if len(channel.data) != seen:  # a new event: a cell or task started or ended
            seen = len(channel.data)
            item_started = channel.last_read
        now = time.monotonic()
        if now - item_started > limits.timeout + (5 if seen else 60):  # 60: the imports before a first cell
            why = f"it ran past its {limits.timeout:g} s and did not stop (killed)"
        elif now - started > limits.cpu_seconds + 60:
            why = "the notebook ran past its total time (killed)"
        if why:
            _kill(process)
            break
    process.wait()
    channel.join(5)
    output.join(5)
    if channel.dropped:
        why = why or "it wrote more than the grader reads"
    returncode = process.returncode
    if returncode and returncode < 0 and not why:
        name = signal.Signals(-returncode).name if -returncode in signal.valid_signals() else str(-returncode)
        why = {"SIGXCPU": "it used up its CPU time", "SIGKILL": "killed (memory or time limit)"}.get(name, name)
    return _events(bytes(channel.data)), returncode, why


def _kill(process: subprocess.Popen) -> None:
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        process.kill()
