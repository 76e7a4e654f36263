#!/bin/sh
# Real-time PC of the two-host layout: zenohd plus emulator, controller and recorder (see deploy/README.md).
set -eu
here="$(cd "$(dirname "$0")" && pwd)"
command -v zenohd >/dev/null || { echo "zenohd not found: cargo install zenohd --version 1.10.2" >&2; exit 1; }
exec "$here/../run_binpick.sh" launch "$here/realtime_host.json" "$@"
