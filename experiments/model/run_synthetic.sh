#!/usr/bin/env bash
# The "Done when" experiment on a short synthetic data set (vimu_model::synthetic: smooth
# motion + body vibration seen by both IMUs, a 25-35 Hz mount resonance seen by the low-cost
# IMU only, i300 and ISA-100C error models from scenarios/profiles), 2 CPU threads:
# train the diffusion model for a few minutes, the deterministic and the low-pass baselines,
# generate the held-out test sequence with each, evaluate, and time training and generation.
#
# Usage: experiments/model/run_synthetic.sh [OUT] [CONFIG]   (default OUT = out/model-synth)
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-out/model-synth}
CFG=${2:-experiments/model/synthetic.toml}
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-/work/target-model}
cargo build --release -q -p vimu-model --example synth_dataset
cargo build --release -q --bin vimu
BIN=$CARGO_TARGET_DIR/release/vimu
mkdir -p "$OUT"
# 4 train, 1 val, 1 test sequences of 300 s at 200 Hz.
[ -d "$OUT/data/train" ] || "$CARGO_TARGET_DIR/release/examples/synth_dataset" "$OUT/data" 300 4 1 1 7
TEST="$OUT/data/test/test_00"
for m in diffusion deterministic lowpass; do
  /usr/bin/time -f "train $m: %e s wall" "$BIN" train --data "$OUT/data" --config "$CFG" --method "$m" \
    --out "$OUT/run-$m" --device cpu --threads 2 --quiet 2>&1 | tee "$OUT/train-$m.log"
  /usr/bin/time -f "generate $m: %e s wall" "$BIN" generate --model "$OUT/run-$m" --sequence "$TEST" \
    --out "$OUT/virtual-$m.csv" --device cpu --threads 2 --quiet 2>&1 | tee "$OUT/generate-$m.log"
  "$BIN" eval imu --sequence "$TEST" --virtual "$OUT/virtual-$m.csv" --out "$OUT/eval-$m" | tee "$OUT/eval-$m.log"
done
