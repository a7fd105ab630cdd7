"""The resident grader: `grader daemon start` leaves a process with warm grading workers, and
each `grader grade` after it is run there (`client`, `server`), in a tenth of a second where a
fresh process pays for its imports and its EGL context first."""
