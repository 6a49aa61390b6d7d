# The student's JupyterLab (`make lab`): after each save of a notebook, tell git when nothing it keeps
# has changed. The nbstripout filter makes a run notebook equal to its committed form, but git's
# `status` takes a file whose size differs from what its index recorded as modified without running
# the filter, so every chapter only opened (the kernel writes metadata) or run (outputs) was listed.
# When the filtered notebook equals its index entry, `git add` records the new size and stages
# nothing; a notebook with real edits is left alone, and any git problem is ignored.
import os
import subprocess


def refresh_git_index(model, os_path, contents_manager, **kwargs):
    if model.get("type") != "notebook":
        return
    folder, name = os.path.split(os_path)

    def git(*args):
        return subprocess.run(["git", *args], cwd=folder, capture_output=True, text=True, timeout=60, check=True)

    try:
        staged = git("rev-parse", f":./{name}").stdout.strip()  # the index's blob (fails if untracked)
        filtered = git("hash-object", "--", name).stdout.strip()  # the file through the clean filter
        if staged == filtered:
            git("add", "--", name)
    except (OSError, subprocess.SubprocessError):
        pass


# ContentsManager: the base class of the server's (async, large-file) manager, so the hook reaches it
c.ContentsManager.post_save_hook = refresh_git_index  # noqa: F821  (c: the config Jupyter loads this with)
