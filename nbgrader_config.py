"""nbgrader settings of the course: instructor sources in solutions/, student release in exercises/."""
c = get_config()  # noqa: F821  (provided by nbgrader when it loads this file)

c.CourseDirectory.course_id = "rl-for-robots"
c.CourseDirectory.root = "."
c.CourseDirectory.source_directory = "solutions"
c.CourseDirectory.release_directory = "exercises"
c.CourseDirectory.submitted_directory = "submitted"
c.CourseDirectory.autograded_directory = "autograded"
c.CourseDirectory.feedback_directory = "feedback"
# Student notebooks may run a little training; give each cell time before giving up.
c.ExecutePreprocessor.timeout = 300
c.Execute.timeout = 300
