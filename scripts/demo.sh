#!/usr/bin/env bash
# The main job: the bridge's runtime drives the simulated Go2 to a goal image in the multi-obstacle
# scenario. The real runtime (semantic and geometric loops, safety monitor, LCM message
# path over liblcm's in-process provider) runs against the built-in simulator as robot and
# cameras; candidates come from the shipped model (models/sim-nomad), or from the
# simulator's oracle when the model is missing. The default episode is multi seed 1003, one
# the learned model solves (it solves 4 of seeds 1000-1009; see the README). Extra arguments
# go to `semgeonav-hil sim` (for example --seed 1000, --scenario free, --oracle,
# --mode raw).
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/semgeonav/target}"
bash scripts/setup.sh
cargo build --release --locked -p semgeonav-hil
seed=(--seed 1003)
for arg in "$@"; do
    case "$arg" in --seed | --seed=* | --world | --world=*) seed=() ;; esac
done
exec "$CARGO_TARGET_DIR/release/semgeonav-hil" sim --scenario multi "${seed[@]}" "$@"
