#!/bin/sh
# Vision PC of the two-host layout: zenohd plus the vision service (see deploy/README.md).
set -eu
here="$(cd "$(dirname "$0")" && pwd)"
command -v zenohd >/dev/null || { echo "zenohd not found: cargo install zenohd --version 1.10.2" >&2; exit 1; }
exec "$here/../run_binpick.sh" launch "$here/vision_host.json" "$@"
