"""Pictures of the course: meshcat 3-D scenes, matplotlib plots, ipywidgets panels and quizzes. Import the submodule you need (e.g. ``course_lib.viz.quiz``); nothing heavy loads here."""
