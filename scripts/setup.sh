#!/usr/bin/env bash
# Sets up what the grader needs, and is quick when it is already there:
#   - Mesa's EGL with llvmpipe (Debian packages), installed with apt-get where missing;
#   - a virtual environment at .venv with the package and its test tools (with --runtime, the
#     package alone: what a container or a Gradescope image runs).
# Usage: scripts/setup.sh [--runtime] [extra apt packages...]
set -euo pipefail
cd "$(dirname "$0")/.."

kind="test"
if [ "${1:-}" = "--runtime" ]; then
    kind="runtime"
    shift
fi
packages=(libegl1 libegl-mesa0 libgl1-mesa-dri "$@")
python3 -c 'import ensurepip, venv' 2>/dev/null || packages+=(python3-venv python3-pip)
missing=()
for package in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" || missing+=("$package")
done
if ((${#missing[@]})); then
    sudo=""
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    echo "setup: installing ${missing[*]}" >&2
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

[ -x .venv/bin/python ] || python3 -m venv .venv
stamp=".venv/.grader-installed"
wanted="$(sha256sum pyproject.toml | cut -d' ' -f1)"
have="$(cat "$stamp" 2>/dev/null || true)"
# An install with the test tools has all that the runtime needs.
if [ "$have" != "$wanted test" ] && [ "$have" != "$wanted $kind" ]; then
    echo "setup: installing the package into .venv ($kind)" >&2
    extras=""
    [ "$kind" = "runtime" ] || extras="[test]"
    .venv/bin/python -m pip install -q --disable-pip-version-check -e ".$extras"
    echo "$wanted $kind" > "$stamp"
fi
