#!/usr/bin/env bash
# Builds the offline tools, runs the geometric planner on the example frames (a box
# closing in at 1 m/s: TTC 1.1 s, emergency; then the same scene from a standstill), and
# drives the simulated Go2 to the goal image through one multi-obstacle episode with every
# method, candidates from the shipped simulator model (models/sim-nomad), writing top-down
# maps to target/demo-plots.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/semgeonav/target}"
bash scripts/setup.sh
cargo build --release --locked -p semgeonav-hil
hil="$CARGO_TARGET_DIR/release/semgeonav-hil"
echo "== approaching the box (two frames 0.1 s apart)"
"$hil" plan --depth examples/box_1100mm.png --prev-depth examples/box_1200mm.png --dt 0.1 \
    --candidates examples/candidates.json
echo
echo "== standing 1.2 m before the box"
"$hil" plan --depth examples/box_1200mm.png --candidates examples/candidates.json
echo
echo "== closed loop: one multi-obstacle episode per method (maps in $CARGO_TARGET_DIR/demo-plots)"
candidates=()
if [ -f models/sim-nomad/model.toml ]; then
    echo "candidates: the learned policy in models/sim-nomad, conditioned on the goal image"
    candidates=(--candidates model --model models/sim-nomad)
else
    echo "candidates: the goal-knowing oracle (models/sim-nomad is missing)"
fi
"$hil" eval --scenario multi --method all --trials 1 --seed 1000 "${candidates[@]}" \
    --plot "$CARGO_TARGET_DIR/demo-plots"
