#!/bin/sh
# The two-host layout with zenohd as each host's router (the same mutual TLS and access control as
# binpick router, from `binpick certs router-config`), on two network namespaces: builds zenohd
# 1.10.2 (the version of the eclipse-zenoh package) with cargo on first use, about 7 minutes on
# 2 cores, caches it in .zenohd/ at the top of the repository, then runs `binpick bench two-host --zenohd` with the
# options given (e.g. --cases two-host --seeds 0-2). Needs root for the namespaces.
set -eu
here="$(cd "$(dirname "$0")" && pwd)"
root="${BINPICK_ZENOHD_ROOT:-$here/../../.zenohd}"
zenohd="$root/bin/zenohd"
if [ ! -x "$zenohd" ]; then
    if ! command -v cargo >/dev/null 2>&1; then
        echo "zenohd.sh: building zenohd needs cargo (https://rustup.rs), or set BINPICK_ZENOHD_ROOT to a folder with bin/zenohd" >&2
        exit 2
    fi
    echo "zenohd.sh: building zenohd 1.10.2 into $root (once; about 7 minutes on 2 cores)" >&2
    cargo install zenohd --version 1.10.2 --locked --root "$root"
fi
exec "$here/../run_binpick.sh" bench two-host --zenohd "$zenohd" "$@"
