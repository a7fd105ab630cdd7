#!/usr/bin/env bash
# Sets up what the grader needs, and is quick when it is already there:
#   - Mesa's EGL with llvmpipe (Debian packages), installed with apt-get where missing;
#   - a virtual environment at .venv with the package and its test tools, the PostgreSQL driver
#     among them (with --runtime, the package alone: what a container or a Gradescope image
#     runs; --runtime --postgres, the package and the driver, for a job store on PostgreSQL).
# Usage: scripts/setup.sh [--runtime] [--postgres] [extra apt packages...]
set -euo pipefail
cd "$(dirname "$0")/.."

runtime=false
postgres=false
while (($#)); do
    case "$1" in
        --runtime) runtime=true ;;
        --postgres) postgres=true ;;
        *) break ;;
    esac
    shift
done
if ! $runtime; then
    kind="test" extras="[test,postgres]"
elif $postgres; then
    kind="postgres" extras="[postgres]"
else
    kind="runtime" extras=""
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
# The installs that have all this one needs: the test tools' has the driver and the runtime.
case "$kind" in
    test) enough=(test) ;;
    postgres) enough=(test postgres) ;;
    runtime) enough=(test postgres runtime) ;;
esac
installed=false
for k in "${enough[@]}"; do
    [ "$have" = "$wanted $k" ] && installed=true
done
if ! $installed; then
    echo "setup: installing the package into .venv ($kind)" >&2
    .venv/bin/python -m pip install -q --disable-pip-version-check -e ".$extras"
    echo "$wanted $kind" > "$stamp"
fi
