#!/usr/bin/env bash
# Peers side by side (issue 3): the static cantilever of compare.py in PyElastica,
# MuJoCo and dlonet, one table in benches/peers/RESULTS.md. Not part of CI.
#
#   benches/peers/run.sh [compare.py options, e.g. --segments 25 50 --repeats 1]
#
# DLONET=/path/to/dlonet picks the binary; without it the repository is built
# with `cargo build --release` and target/release/dlonet is used.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
venv="$here/.venv"

if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check pyelastica mujoco numpy scipy

if [ -z "${DLONET:-}" ]; then
    (cd "$repo" && cargo build --release --quiet)
    DLONET="${CARGO_TARGET_DIR:-$repo/target}/release/dlonet"
fi
if [ ! -x "$DLONET" ]; then
    echo "run.sh: dlonet binary '$DLONET' not found or not executable" >&2
    exit 2
fi
# Record which source the binary came from, when it sits in a git checkout.
if [ -z "${DLONET_REV:-}" ]; then
    src="$(cd "$(dirname "$DLONET")/../.." 2>/dev/null && pwd || true)"
    if [ -n "$src" ] && rev="$(git -C "$src" rev-parse --short HEAD 2>/dev/null)"; then
        export DLONET_REV="built from commit $rev"
    fi
fi

cd "$repo"
exec "$venv/bin/python" "$here/compare.py" --dlonet "$DLONET" --command "DLONET=$DLONET benches/peers/run.sh $*" "$@"
