#!/usr/bin/env bash
# The whole test suite. Set-up, formatting, lints and the build run first (cargo needs the
# registry); the tests then run offline inside a private network namespace with multicast
# on loopback, so no test can reach any address but its own loopback.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/semgeonav/target}"

bash scripts/setup.sh
bash scripts/prune-cache.sh

echo "== fmt"
cargo fmt --all -- --check
echo "== clippy"
cargo clippy --workspace --all-targets --locked -- -D warnings
echo "== dependency direction"
# The robot binary and library contain nothing that simulates: no simulator, no mocks.
if cargo tree --locked -p semgeonav-bridge -e normal --prefix none | grep -q '^semgeonav-hil '; then
    echo "semgeonav-bridge depends on semgeonav-hil (test doubles in the robot binary)" >&2
    exit 1
fi
echo "semgeonav-bridge: no semgeonav-hil among its normal dependencies"
echo "== build"
cargo test --workspace --all-targets --locked --no-run

echo "== dataset format (Python)"
venv="${SEMGEONAV_VENV:-$HOME/.cache/semgeonav/venv}"
SEMGEONAV_HIL="$CARGO_TARGET_DIR/debug/semgeonav-hil" \
    "$venv/bin/python" -m unittest discover -s tests/python -v

echo "== model code (Python)"
if python3 -c "import torch, efficientnet_pytorch" >/dev/null 2>&1; then
    (cd models/training && SEMGEONAV_HIL="$CARGO_TARGET_DIR/debug/semgeonav-hil" python3 -m pytest -q)
else
    echo "PyTorch not installed: skipping models/training (pip install -r models/training/requirements.txt)"
fi

echo "== tests (private network namespace)"
# The LCM interop test runs lcm-gen's Python classes with the official lcm package.
export SEMGEONAV_PYTHON="$venv/bin/python"
exec unshare --net -- bash -c '
    set -euo pipefail
    ip link set lo up
    ip link set lo multicast on
    ip route add 224.0.0.0/4 dev lo
    cargo test --workspace --all-targets --locked --offline
'
