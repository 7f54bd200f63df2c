#!/usr/bin/env bash
# The main job: the bridge's runtime drives the simulated Go2 along a route of goal images
# in the multi-obstacle scenario, on the simulator's default seed (1000). The route is
# recorded first in the same world with its obstacles removed (one node every 0.5 m), then
# followed with the obstacles in place; the bridge declares the goal reached from its own
# model. The real runtime (semantic and geometric loops, safety monitor, LCM message path
# over liblcm's in-process provider) runs against the built-in simulator as robot and
# cameras; candidates come from the shipped model (models/sim-nomad), or from the
# simulator's oracle when the model is missing. The summary says how the episode ended,
# whatever it was (see the README for the rate over seeds 1000-1019). Extra arguments go
# to `semgeonav-hil sim` (for example --seed 1003, --scenario free, --oracle, --mode raw);
# --image drives to the single goal image instead of the route.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/semgeonav/target}"
bash scripts/setup.sh
cargo build --release --locked -p semgeonav-hil
scenario=(--scenario multi)
goal=(--route --route-clear)
args=()
for arg in "$@"; do
    case "$arg" in
        --image) goal=() ;;
        --route | --route-clear) ;;
        --scenario | --scenario=* | --world | --world=*) scenario=(); args+=("$arg") ;;
        *) args+=("$arg") ;;
    esac
done
exec "$CARGO_TARGET_DIR/release/semgeonav-hil" sim "${scenario[@]}" "${goal[@]}" "${args[@]}"
