#!/usr/bin/env bash
# Writes the SmartPNT-like suite with one `vimu simulate` job per core (shards), e.g.
#   experiments/sim/make_suite.sh runs/smartpnt 1.0        # full Table II durations
#   experiments/sim/make_suite.sh runs/smartpnt-small 0.1  # every sequence at 10 %
#   JOBS=16 VARIANTS=100 experiments/sim/make_suite.sh runs/big 1.0
# Shards are independent processes: together they write every sequence exactly once, and
# each sequence is byte-identical to what a single process would write.
set -euo pipefail
out=${1:?usage: make_suite.sh OUT [SCALE]}
scale=${2:-1.0}
jobs=${JOBS:-$(nproc)}
variants=${VARIANTS:-1}
cargo build --release --bin vimu
mkdir -p "$(dirname "$out")"
bin=${CARGO_TARGET_DIR:-target}/release/vimu
pids=()
for k in $(seq 1 "$jobs"); do
  "$bin" simulate --suite smartpnt-like --scale "$scale" --variants "$variants" \
    --shard "$k/$jobs" --out "$out" 2> "$out.shard-$k.log" &
  pids+=($!)
done
status=0
for p in "${pids[@]}"; do wait "$p" || status=1; done
exit $status
