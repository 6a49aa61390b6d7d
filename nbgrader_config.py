"""nbgrader settings of the course: instructor sources in solutions/, student release in exercises/.

Beyond nbgrader's defaults (see docs/teaching.md, "What the grading guarantees"):
- deleted test cells are put back before grading;
- each cell gets a timeout sized to its assignment (a few seconds of work each);
- converted assignments (course_lib/grading_specs) run the student's notebook in a sandbox and compute
  the scores in the grader's process from the plain data it sends back (course_lib.grading.SandboxedGrade);
- for the others, answer cells that import course_lib or change numpy, torch, course_lib or the notebook's objects
  score 0 from that part on (course_lib.grading.GuardAnswers, which reads their source);
- feedback pages show the visible tests only, and no traceback quotes a hidden line.
"""

import importlib.util
import os

import nbgrader

c = get_config()  # noqa: F821  (provided by nbgrader when it loads this file)

c.CourseDirectory.course_id = "rl-for-robots"
c.CourseDirectory.root = "."
c.CourseDirectory.source_directory = "solutions"
c.CourseDirectory.release_directory = "exercises"
c.CourseDirectory.submitted_directory = "submitted"
c.CourseDirectory.autograded_directory = "autograded"
c.CourseDirectory.feedback_directory = "feedback"

c.OverwriteCells.add_missing_cells = True
# nbgrader's sanitizing steps, with OverwriteCells warning of a changed test cell only when the student
# changed it (nbgrader's own compares with the checksum of the source that holds the hidden tests, so it
# warned on every untouched release).
c.Autograde.sanitize_preprocessors = [
    "nbgrader.preprocessors.ClearOutput",
    "nbgrader.preprocessors.DeduplicateIds",
    "nbgrader.preprocessors.OverwriteKernelspec",
    "course_lib.grading.CourseOverwriteCells",
    "nbgrader.preprocessors.CheckCellMetadata",
]
c.CourseOverwriteCells.add_missing_cells = True

# Execution: nbgrader's Execute with a per-cell timeout per assignment (seconds). On a shared 2-core
# CPU the slowest cell of each solution is its setup (importing torch: up to 8 s under load) or a
# hidden test that trains a little (08_td3: about 10 s); the timeouts leave room for a slower machine.
# An answer that loops forever costs one timeout per cell it blocks. Raise them for a slow server.
c.Autograde.autograde_preprocessors = [
    "course_lib.grading.SandboxedGrade",  # converted assignments: sandboxed run, scored here (docs/teaching.md)
    "course_lib.grading.CourseExecute",
    "course_lib.grading.GuardAnswers",
    "nbgrader.preprocessors.IgnorePattern",
    "nbconvert.preprocessors.ClearMetadataPreprocessor",
    "nbgrader.preprocessors.LimitOutput",
    "nbgrader.preprocessors.SaveAutoGrades",
    "nbgrader.preprocessors.AssignLatePenalties",
    "nbgrader.preprocessors.CheckCellMetadata",
]
c.CourseExecute.timeout = 30
c.CourseExecute.timeouts = {
    "01_mdp": 15,
    "02_robots_2d": 15,
    "03_robots_3d": 15,
    "01b_model_free": 20,
    "04_dqn": 30,
    "05_ppo": 20,
    "06_sil": 20,
    "07_sac": 30,
    "08_td3": 40,
    "09_humanoid": 30,
    "10_sim_to_real": 30,
    "11_matrix": 30,
    "12_evaluation": 30,
}

# Converted assignments (course_lib.grading_specs.SPECS): the student's notebook runs in a bubblewrap
# sandbox with the same per-cell timeouts (each call the grader makes gets one too); CourseExecute and
# GuardAnswers then do nothing. Without bwrap the autograde fails and says why; set
# c.SandboxedGrade.sandbox = False to grade in a plain process instead (no isolation; logged).
c.SandboxedGrade.timeout = c.CourseExecute.timeout
c.SandboxedGrade.timeouts = c.CourseExecute.timeouts

c.GenerateFeedback.preprocessors = [
    "nbgrader.preprocessors.GetGrades",
    "course_lib.grading.FeedbackWithoutHiddenTests",
    "nbconvert.preprocessors.CSSHTMLHeaderPreprocessor",
]

# Feedback pages render their maths offline (docs/teaching.md, "5. Return feedback"): nbgrader's page
# with MathJax loaded from feedback/mathjax/, which OfflineMathJax copies there from the installed
# jupyter-server-mathjax package (course_lib/offline_mathjax.py), instead of from a CDN.
COURSE_LIB = os.path.dirname(importlib.util.find_spec("course_lib").origin)  # the installed one, not imported

c.GenerateFeedback.preprocessors.append("course_lib.offline_mathjax.OfflineMathJax")
c.HTMLExporter.extra_template_basedirs = [
    os.path.join(COURSE_LIB, "feedback_templates"),
    os.path.join(os.path.dirname(nbgrader.__file__), "server_extensions", "formgrader", "templates"),
]
