#!/bin/sh
# Start the single-host cell (emulator, vision, controller, recorder) and keep it running until Ctrl-C.
# Usage: deploy/cell.sh [binpick launch options, e.g. --run-dir runs/mine --router-endpoint tcp/127.0.0.1:7450]
set -eu
here="$(cd "$(dirname "$0")" && pwd)"
exec "$here/run_binpick.sh" launch "$here/cell.json" "$@"
