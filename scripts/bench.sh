#!/usr/bin/env bash
# Benchmarks: the core planner's stages (criterion) and the bridge's depth frame -> command
# latency over LCM on loopback with the semantic loop busy, and e-stop -> stop latency while
# 4096 x 4096 JPEGs flood the RGB channel. The LCM bench runs inside a
# private network namespace with multicast routed on lo, like the tests.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/semgeonav/target}"
bash scripts/setup.sh
cargo bench --locked -p semgeonav-hil --bench latency --bench estop_flood --no-run
cargo build --release --locked -p semgeonav-bridge
unshare --net -- bash -c '
    set -euo pipefail
    ip link set lo up
    ip link set lo multicast on
    ip route add 224.0.0.0/4 dev lo
    cargo bench --locked --offline -p semgeonav-hil --bench latency
    cargo bench --locked --offline -p semgeonav-hil --bench estop_flood
'
if [ "${1:-}" = "--all" ]; then
    cargo bench --locked -p semgeonav-core
fi
