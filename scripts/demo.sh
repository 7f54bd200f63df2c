#!/usr/bin/env bash
# The main job: the bridge's runtime drives the simulated Go2 along a route of goal images
# in the multi-obstacle scenario, on the simulator's default seed (1000). The route is
# recorded first in the same world with its obstacles removed (one node every 0.5 m), then
# followed with the obstacles in place; the bridge declares the goal reached from its own
# model. The real runtime (semantic and geometric loops, safety monitor, LCM message path
# over liblcm's in-process provider) runs against the built-in simulator as robot and
# cameras; candidates come from the shipped model (models/sim-nomad), or from the
# simulator's oracle when the model is missing. The summary says how the episode ended,
# whatever it was (docs/results/learned-candidates.md has the rate over seeds 1000-1019). Extra arguments go
# to `semgeonav-hil sim` (for example --seed 1003, --scenario free, --oracle, --mode raw);
# --image drives to the single goal image instead of the route.
# The bridge keeps its field log (about 20 MB per second: every depth frame) in
# $SEMGEONAV_LOG_DIR (default ~/.cache/semgeonav/logs), named in the summary; the newest
# three are kept. `semgeonav-bridge replay FILE` replays it; --log FILE puts it elsewhere.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/semgeonav/target}"
bash scripts/setup.sh
cargo build --release --locked -p semgeonav-hil
scenario=(--scenario multi)
goal=(--route --route-clear)
args=()
log=yes
for arg in "$@"; do
    case "$arg" in
        --log | --log=*) log=no; args+=("$arg") ;;
        --image) goal=() ;;
        --route | --route-clear) ;;
        --scenario | --scenario=* | --world | --world=*) scenario=(); args+=("$arg") ;;
        *) args+=("$arg") ;;
    esac
done
if [ "$log" = yes ]; then
    logs="${SEMGEONAV_LOG_DIR:-$HOME/.cache/semgeonav/logs}"
    mkdir -p "$logs"
    # The newest three logs of earlier runs stay.
    # (none yet on a fresh machine: ls fails, which pipefail must not turn into an exit)
    { ls -1t "$logs"/main-job-*.lcmlog 2>/dev/null || true; } | tail -n +4 | xargs -r rm -f
    args+=(--log "$logs/main-job-$(date -u +%Y%m%d-%H%M%S).lcmlog")
fi
exec "$CARGO_TARGET_DIR/release/semgeonav-hil" sim "${scenario[@]}" "${goal[@]}" "${args[@]}"
