#!/usr/bin/env bash
# Sets up binpick on a fresh machine: Debian libraries for headless MuJoCo rendering (EGL/OSMesa
# through Mesa, on the CPU), a virtualenv in .venv, and the pinned Python packages.
# `scripts/setup.sh` installs what binpick runs on; `scripts/setup.sh --test` adds what the tests
# need (pytest, hypothesis, pinocchio as an independent dynamics model, protobuf's code generator).
# Idempotent: a second run only checks.
set -euo pipefail
cd "$(dirname "$0")/.."

extras=""
case "${1:-}" in
  --test) extras="[test]" ;;
  "") ;;
  -h|--help) sed -n '2,6p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
  *) echo "setup: unknown option $1 (--test adds the test packages)" >&2; exit 2 ;;
esac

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

stamp=".venv/.binpick-setup${extras:+-test}"
want="$(cat pyproject.toml constraints.txt | sha256sum | cut -d' ' -f1)"
up_to_date() { [ -f "$1" ] && [ "$(cat "$1")" = "$want" ]; }
# the test set-up includes the runtime's
if [ -x .venv/bin/python ] && { up_to_date "$stamp" || { [ -z "$extras" ] && up_to_date .venv/.binpick-setup-test; }; }; then
  echo "setup: .venv is up to date"
  exit 0
fi
if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv with $("$PYTHON" --version)"
  "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
echo "setup: installing binpick${extras:+ and its test packages} with pinned dependencies (constraints.txt)"
.venv/bin/python -m pip install -q -c constraints.txt -e ".${extras}"
echo "$want" > "$stamp"
echo "setup: done; run the demo with .venv/bin/binpick demo, the tests with scripts/test.sh"
