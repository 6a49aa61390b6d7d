"""nbgrader settings of the course: instructor sources in solutions/, student release in exercises/.

Beyond nbgrader's defaults (see docs/teaching.md, "What the grading guarantees"):
- deleted test cells are put back before grading;
- each cell gets a timeout sized to its assignment (a few seconds of work each);
- answer cells that import course_lib or change numpy, torch, course_lib or the notebook's objects
  score 0 from that part on (course_lib.grading.GuardAnswers, which reads their source);
- feedback pages show the visible tests only, and no traceback quotes a hidden line.
"""

c = get_config()  # noqa: F821  (provided by nbgrader when it loads this file)

c.CourseDirectory.course_id = "rl-for-robots"
c.CourseDirectory.root = "."
c.CourseDirectory.source_directory = "solutions"
c.CourseDirectory.release_directory = "exercises"
c.CourseDirectory.submitted_directory = "submitted"
c.CourseDirectory.autograded_directory = "autograded"
c.CourseDirectory.feedback_directory = "feedback"

c.OverwriteCells.add_missing_cells = True

# Execution: nbgrader's Execute with a per-cell timeout per assignment (seconds). On a shared 2-core
# CPU the slowest cell of each solution is its setup (importing torch: up to 8 s under load) or a
# hidden test that trains a little (08_td3: about 10 s); the timeouts leave room for a slower machine.
# An answer that loops forever costs one timeout per cell it blocks. Raise them for a slow server.
c.Autograde.autograde_preprocessors = [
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
}

c.GenerateFeedback.preprocessors = [
    "nbgrader.preprocessors.GetGrades",
    "course_lib.grading.FeedbackWithoutHiddenTests",
    "nbconvert.preprocessors.CSSHTMLHeaderPreprocessor",
]
