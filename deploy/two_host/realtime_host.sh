#!/bin/sh
# Real-time PC of the two-host layout: the cell's router plus emulator, controller and recorder (see deploy/README.md).
# Both hosts need the same keystore in deploy/keystore/ (binpick certs init, then copy it; see deploy/README.md).
set -eu
here="$(cd "$(dirname "$0")" && pwd)"
exec "$here/../run_binpick.sh" launch "$here/realtime_host.json" "$@"
