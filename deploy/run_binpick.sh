#!/bin/sh
# Run `binpick ARGS`: the repo's venv if it has one, else the binpick on PATH (exec, so signals reach it).
set -eu
here="$(cd "$(dirname "$0")" && pwd)"
if [ -x "$here/../.venv/bin/binpick" ]; then
  exec "$here/../.venv/bin/binpick" "$@"
fi
exec binpick "$@"
