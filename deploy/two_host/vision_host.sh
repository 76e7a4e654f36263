#!/bin/sh
# Vision PC of the two-host layout: the cell's router plus the vision service (see deploy/README.md).
# Both hosts need the same keystore in deploy/keystore/ (binpick certs init, then copy it; see deploy/README.md).
set -eu
here="$(cd "$(dirname "$0")" && pwd)"
exec "$here/../run_binpick.sh" launch "$here/vision_host.json" "$@"
