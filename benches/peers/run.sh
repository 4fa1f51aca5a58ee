#!/usr/bin/env bash
# Peers side by side (issue 3): the static cantilever of compare.py in PyElastica,
# MuJoCo and dlonet, one table in benches/peers/RESULTS.md. Not part of CI.
#
#   benches/peers/run.sh [compare.py options]
#
# It makes benches/peers/.venv (git-ignored), pip-installs the peers into it,
# builds dlonet (cargo build --release) unless DLONET=/path/to/dlonet is given,
# and runs compare.py, which writes RESULTS.md. Options worth knowing
# (compare.py --help lists all):
#   --segments 25 50 100     the n to run (default 25 50 100)
#   --repeats 3              timed runs per peer and n, median kept (default 3)
#   --elastica-repeats K     PyElastica's own repeat count (default: --repeats)
#   --elastica-max-wall 300  cap on one PyElastica run, s (MuJoCo: --mujoco-max-wall 120)
#   --output FILE            where to write the report (default benches/peers/RESULTS.md)
# With the defaults it takes about 2-3 minutes on 2 shared cores, most of it
# PyElastica (about 10-20 s per run at n = 100); --elastica-repeats 1 cuts that.
#
# PEERS_PACKAGES overrides the pinned versions that RESULTS.md was measured with.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
venv="$here/.venv"

if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
packages="${PEERS_PACKAGES:-pyelastica==1.0.0 mujoco==4.0.1 numpy==2.4.6 scipy==1.17.1}"
# shellcheck disable=SC2086 # a list of package specs
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check $packages

invocation="benches/peers/run.sh${*:+ $*}"
if [ -n "${DLONET:-}" ]; then
    invocation="DLONET=$DLONET $invocation"
else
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
exec "$venv/bin/python" "$here/compare.py" --dlonet "$DLONET" --command "$invocation" "$@"
