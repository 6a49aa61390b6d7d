"""The course as a student opens it (``make lab``'s JupyterLab with the student's config), driven in
headless Chromium with the network off: every request that is not to the lab itself is refused and
recorded. A chapter with 2-D animations and meshcat views runs top to bottom there (Run All), with
no error output and no request for anything outside the machine (no CDN for icons, maths or
scripts). Needs Debian's ``chromium`` and the ``playwright`` package (both installed by ``.ci/run``
and the test extras); skipped where either is missing."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path
from urllib.parse import urlparse

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHAPTER = "notebooks/11_matrix.ipynb"  # animations (2-D robots), meshcat pages, widgets, a quiz
TOKEN = "course-offline-check"
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="no chromium on this machine (apt-get install chromium)")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """JupyterLab on the repository with the student's config, as ``make lab`` starts it."""
    port = _free_port()
    home = tmp_path_factory.mktemp("home")  # JupyterLab's workspace and settings: not the user's
    tracker = home / "settings" / "@jupyterlab" / "notebook-extension"
    tracker.mkdir(parents=True)
    # every cell in the page (JupyterLab 4 renders only the cells in view by default), so all can be read
    (tracker / "tracker.jupyterlab-settings").write_text('{"windowingMode": "none"}')
    env = {
        **os.environ,
        "JUPYTER_CONFIG_PATH": str(ROOT / ".jupyter-student"),
        "JUPYTERLAB_WORKSPACES_DIR": str(home / "workspaces"),
        "JUPYTERLAB_SETTINGS_DIR": str(home / "settings"),
        "COURSE_QUICK": "1",
    }
    cmd = [sys.executable, "-m", "jupyter", "lab", "--no-browser", f"--port={port}", "--ip=127.0.0.1"]
    cmd += [f"--ServerApp.token={TOKEN}", f"--notebook-dir={ROOT}", "--allow-root"]
    log = (home / "lab.log").open("w")
    server = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT, cwd=ROOT)
    url = f"http://127.0.0.1:{port}"
    for _ in range(120):
        try:
            urllib.request.urlopen(f"{url}/api/status?token={TOKEN}", timeout=2)
            break
        except OSError:
            time.sleep(0.5)
    else:
        server.kill()
        pytest.fail(f"JupyterLab did not start: {(home / 'lab.log').read_text()[-2000:]}")
    yield url
    server.terminate()
    server.wait(timeout=30)


def test_a_chapter_runs_in_the_lab_with_the_network_off(lab, tmp_path):
    sync_api = pytest.importorskip("playwright.sync_api")
    outside: list[str] = []

    def only_the_lab(route):
        host = urlparse(route.request.url).hostname
        if host in ("127.0.0.1", "localhost") or route.request.url.startswith(("data:", "blob:", "about:")):
            route.continue_()
        else:  # the network is off: refuse, and remember who asked
            outside.append(route.request.url)
            route.abort()

    flags = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update"]
    flags += ["--disable-sync", "--no-first-run", "--disable-quic"]
    git_before = subprocess.run(["git", "status", "--porcelain", CHAPTER], cwd=ROOT, capture_output=True, text=True)
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=flags)
        page = browser.new_page(viewport={"width": 1400, "height": 1000})
        page.route("**/*", only_the_lab)
        page.goto(f"{lab}/lab/tree/{CHAPTER}?token={TOKEN}")
        page.wait_for_selector(".jp-Notebook .jp-Cell", timeout=120_000)
        page.wait_for_selector("text=Python 3 (ipykernel) | Idle", timeout=120_000)  # the kernel has started
        page.get_by_role("menuitem", name="Run").click()
        page.get_by_text("Run All Cells", exact=True).click()
        deadline = time.time() + 300
        while time.time() < deadline:  # every cell has run once none reads [ ] or [*]
            prompts = page.locator(".jp-CodeCell .jp-InputPrompt").all_inner_texts()
            if prompts and all(p.strip("[]: ") not in ("", "*") for p in prompts):
                break
            time.sleep(1)
        errors = page.locator("[data-mime-type='application/vnd.jupyter.error']").all_inner_texts()
        stderr = page.locator("[data-mime-type='application/vnd.jupyter.stderr']").all_inner_texts()
        prompts = page.locator(".jp-CodeCell .jp-InputPrompt").all_inner_texts()
        page.screenshot(path=str(tmp_path / "chapter.png"), full_page=False)
        browser.close()
    assert prompts and all("*" not in p and p.strip("[]: ") for p in prompts), f"cells not run: {prompts}"
    assert not errors, errors
    assert not [s for s in stderr if "Warning" not in s], stderr  # warnings may be; errors may not
    assert not outside, f"requests for outside the machine: {sorted(set(outside))}"
    git_after = subprocess.run(["git", "status", "--porcelain", CHAPTER], cwd=ROOT, capture_output=True, text=True)
    assert git_after.stdout == git_before.stdout  # running a chapter leaves git status as it was
