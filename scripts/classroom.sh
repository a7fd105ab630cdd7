#!/usr/bin/env bash
# GitHub Classroom's autograding tests, run from the student's repository (the current folder)
# with this grader checked out in .grader (docs/ci.md, "GitHub Classroom"):
#   bash .grader/scripts/classroom.sh setup          sets the grader up, once per job however
#                                                    many tests call it (scripts/setup.sh --runtime)
#   bash .grader/scripts/classroom.sh grade N [MIN]  grades the student's repository on exercise N
#                                                    ("all": every exercise); exit status 0 when
#                                                    the score is at least MIN (points, or a
#                                                    percentage such as 80%; 100% when left out)
# Classroom runs each test as one program with arguments, no shell, and may fail a test on any
# output to standard error: everything the set-up and the grader print goes to standard output,
# the report included; only a wrong use of this script itself is said on standard error.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
ready="$root/.classroom-ready"

usage() {
    echo "usage: bash $0 setup | grade N|all [MIN]   (MIN: points, or a percentage such as 80%)" >&2
    exit 2
}

version() {
    git -C "$root" log -1 --format='commit %h of %cs' 2>/dev/null || echo "no git version"
}

setup() {
    # The lock makes a second caller wait for the first one's set-up (tests run side by side);
    # the mark makes every later call of the job a no-op.
    exec 9>"$root/.classroom.lock"
    if command -v flock >/dev/null; then
        flock 9
    fi
    if [ -f "$ready" ] && [ -x "$root/.venv/bin/grader" ]; then
        echo "classroom: the grader is set up ($(version))"
        return
    fi
    bash "$root/scripts/setup.sh" --runtime
    touch "$ready"
    echo "classroom: set up the grader ($(version))"
}

grade() {
    local exercise="$1" min="${2:-100%}"
    local args=(grade .)
    [ "$exercise" = all ] || args+=(-e "$exercise")
    args+=(--min-score "$min")
    # A test without the setup command still works: the set-up is done here then.
    [ -f "$ready" ] || setup
    local status=0
    "$root/.venv/bin/grader" "${args[@]}" || status=$?
    exit "$status"
}

case "${1:-}" in
    setup)
        [ $# -eq 1 ] || usage
        exec 2>&1
        setup
        ;;
    grade)
        [ $# -eq 2 ] || [ $# -eq 3 ] || usage
        [[ "$2" =~ ^([1-9][0-9]*|all)$ ]] || usage
        [[ "${3:-100%}" =~ ^[0-9]+(\.[0-9]+)?%?$ ]] || usage
        exec 2>&1
        grade "$2" "${3:-}"
        ;;
    *)
        usage
        ;;
esac
