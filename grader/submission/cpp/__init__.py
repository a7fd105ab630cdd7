"""The C++ side of a student's Qt project, read without building or running it: the floor/wall
material (exercise 3), the light's uniforms, first position and colour and the space it is sent
in (exercise 5), and what one press of K and of L does to it (exercise 6), each with the lines
it was computed at, or with why it could not be read.

The widget's code is parsed and followed as Qt would run it (constructors, initializeGL,
paintGL, key presses), on numbers and glm vectors, and the values are taken from the GL calls
that hand them to the shader. So the reading follows what students write rather than patterns
of it: the two skeleton generations, a base class edited or called then overridden, defaults
left in comments or `#if 0`, steps held in members, macros or helpers, clamps. Where the program
takes a path that cannot be decided (a condition on a modifier key, a loop over the model) the
values that differ are unknown, never guessed.

    lexer -> syntax / statements / units -> program -> machine (evaluate, calls, state, values)
          -> reading -> project (the projects of a submission, the shaders they load)
"""

from grader.submission.cpp.project import Project, find_projects, is_project_file, is_widget_source
from grader.submission.cpp.reading import Reading

__all__ = ["Project", "Reading", "find_projects", "is_project_file", "is_widget_source"]
