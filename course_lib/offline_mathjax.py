"""Feedback pages that render their maths offline: MathJax 2 from the installed ``jupyter-server-mathjax``
package, copied once into ``feedback/mathjax/``, instead of nbconvert's CDN link.

nbgrader's feedback template loads MathJax from cdnjs.cloudflare.com, so without internet the page shows
raw LaTeX. ``nbgrader_config.py`` puts course_lib/feedback_templates before nbgrader's own templates: its ``feedback``
template holds only a ``mathjax.html.j2`` (the loader pointed at ``../../mathjax/MathJax.js``), so the
rest of the page is nbgrader's, whichever way feedback is generated (the formgrader's button names the
``feedback`` template itself). It also adds :class:`OfflineMathJax` to the feedback preprocessors,
which copies the files that loader needs beside the pages.

The copy (2.8 MB, once per course) holds MathJax's core, the package's combined TeX config (its
HTML-CSS output inline) and the STIX-Web font, the only one the package ships (its SVG output has glyph data
but no output code, so HTML-CSS it is).
"""

import shutil
from pathlib import Path
from typing import Any

from nbformat import NotebookNode
from nbgrader.preprocessors import NbGraderPreprocessor

FOLDER = "mathjax"  # inside the feedback directory, two levels above each page
# The loader feedback_templates/feedback/mathjax.html.j2 writes into each page:
# ../../mathjax/MathJax.js?config=TeX-AMS-MML_HTMLorMML-full,Safe,course-offline
CONFIG_NAME = "course-offline"  # a small config of our own, after the package's combined one
# Relative to the package's static/ folder: what that loader fetches (no a11y, no other fonts).
PARTS = [
    "MathJax.js",
    "LICENSE",
    "config/TeX-AMS-MML_HTMLorMML-full.js",
    "config/Safe.js",
    "extensions",
    "jax/input/TeX",
    "jax/element",
    "jax/output/HTML-CSS",
    "fonts/HTML-CSS/STIX-Web",
]
SKIP = shutil.ignore_patterns("a11y", "mhchem3")
# As Jupyter's own MathJax settings: the web font the package ships, no image fonts, no local fonts.
CONFIG = (
    """MathJax.Hub.Config({
  "HTML-CSS": {availableFonts: [], preferredFont: null, webFont: "STIX-Web", imageFont: null}
});
"""
    + f'MathJax.Ajax.loadComplete("[MathJax]/config/{CONFIG_NAME}.js");\n'
)


def static_dir() -> Path:
    """MathJax 2's files in the installed ``jupyter-server-mathjax`` package."""
    try:
        import jupyter_server_mathjax
    except ImportError as exc:  # a dependency in pyproject.toml: a broken install
        raise RuntimeError(
            "feedback pages need the jupyter-server-mathjax package (pip install -e . installs it)"
        ) from exc
    return Path(jupyter_server_mathjax.__file__).resolve().parent / "static"


def copy_mathjax(feedback_dir: Path) -> Path:
    """Put the MathJax files a feedback page loads into ``feedback_dir/mathjax`` (kept if already there)."""
    target = Path(feedback_dir) / FOLDER
    config = target / "config" / f"{CONFIG_NAME}.js"
    if config.is_file() and config.read_text() == CONFIG and (target / "MathJax.js").is_file():
        return target
    source = static_dir()
    for part in PARTS:
        if (source / part).is_dir():
            shutil.copytree(source / part, target / part, ignore=SKIP, dirs_exist_ok=True)
        else:
            (target / part).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source / part, target / part)
    config.parent.mkdir(parents=True, exist_ok=True)
    config.write_text(CONFIG)  # last: a copy cut short is redone next time
    return target


class OfflineMathJax(NbGraderPreprocessor):
    """A GenerateFeedback preprocessor: copies MathJax into the course's feedback directory (nbgrader
    runs the converter from the course root, and passes its CourseDirectory down as the parent's)."""

    def preprocess(self, nb: NotebookNode, resources: dict[str, Any]) -> tuple[NotebookNode, dict[str, Any]]:
        coursedir = getattr(getattr(self.parent, "parent", None), "coursedir", None)
        if coursedir is None:
            raise RuntimeError("OfflineMathJax runs inside nbgrader generate_feedback (no course directory found)")
        copy_mathjax(Path(coursedir.root) / coursedir.feedback_directory)
        return nb, resources
