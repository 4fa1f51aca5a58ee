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
#   --repeats 5              timed runs per peer and n, median kept (default 5)
#   --elastica-repeats K     PyElastica's own count (default 3, or --repeats if fewer)
#   --elastica-max-wall 300  cap on one PyElastica run, s (MuJoCo: --mujoco-max-wall 120);
#                            a run that hits it is reported as not settled
#   --skip-elastica          MuJoCo and dlonet only (seconds instead of minutes)
#   --output FILE            where to write the report (default benches/peers/RESULTS.md)
# With the defaults it takes about 1-2 minutes on 2 shared cores (plus the
# first pip install and cargo build), most of it PyElastica (5-10 s per run at
# n = 100); --elastica-repeats 1 cuts that.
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
# Record which sources the binary came from, when it sits in a git checkout:
# the last commit that changed what cargo builds it from.
if [ -z "${DLONET_REV:-}" ]; then
    src="$(cd "$(dirname "$DLONET")/../.." 2>/dev/null && pwd || true)"
    inputs=(src Cargo.toml Cargo.lock)
    if [ -n "$src" ] && rev="$(git -C "$src" log -1 --format=%h -- "${inputs[@]}" 2>/dev/null)" && [ -n "$rev" ]; then
        DLONET_REV="built from the sources of commit $rev"
        if [ -n "$(git -C "$src" status --porcelain -- "${inputs[@]}")" ]; then
            DLONET_REV="$DLONET_REV plus uncommitted changes"
        fi
        export DLONET_REV
    fi
fi

cd "$repo"
exec "$venv/bin/python" "$here/compare.py" --dlonet "$DLONET" --command "$invocation" "$@"
