"""`python -m grader`: the `grader` command."""

from grader.launch import main

if __name__ == "__main__":
    main()
