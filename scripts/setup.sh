#!/usr/bin/env bash
# Sets up binpick on a fresh machine: Debian libraries for headless MuJoCo rendering (EGL/OSMesa
# through Mesa, on the CPU), a virtualenv in .venv, and the pinned Python packages.
# Idempotent: a second run only checks.
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON="${PYTHON:-python3}"
need_libs=()
for lib in libEGL.so.1 libEGL_mesa.so.0 libOSMesa.so; do
  ldconfig -p 2>/dev/null | grep -q "$lib" || need_libs+=("$lib")
done
if [ ${#need_libs[@]} -gt 0 ]; then
  echo "setup: rendering libraries missing (${need_libs[*]}); installing Debian packages"
  if [ "$(id -u)" -eq 0 ]; then SUDO=""; else SUDO="sudo"; fi
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends libegl1 libegl-mesa0 libgl1-mesa-dri libgl1 libosmesa6 libglx-mesa0 >/dev/null
fi

stamp=".venv/.binpick-setup"
want="$(cat pyproject.toml constraints.txt | sha256sum | cut -d' ' -f1)"
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ] && [ -x .venv/bin/python ]; then
  echo "setup: .venv is up to date"
  exit 0
fi
if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv with $("$PYTHON" --version)"
  "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
echo "setup: installing binpick and its pinned dependencies (constraints.txt)"
.venv/bin/python -m pip install -q -c constraints.txt -e '.[test]'
echo "$want" > "$stamp"
echo "setup: done; run the tests with scripts/test.sh"
