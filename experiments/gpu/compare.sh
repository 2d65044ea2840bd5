#!/usr/bin/env bash
# On the CPU machine, after experiments/gpu/run.sh: does the model trained on the GPU node
# generate on the CPU, and how far is the CPU's virtual IMU from the node's? Regenerates the
# 60 s excerpt with the fetched checkpoint (same sampler and seed; the sampler's noise is drawn
# on the host, so only the arithmetic of the two devices differs) and prints, per channel, the
# largest and the RMS difference, and the RMS difference relative to the RMS of the model's
# correction (virtual minus low-cost).
#
# usage: experiments/gpu/compare.sh FETCHED [BUNDLE]
#   FETCHED: the folder holding run.sh's quick-model.tar and virtual_excerpt.csv
set -euo pipefail
[ $# -ge 1 ] || { echo "usage: $0 FETCHED [BUNDLE]" >&2; exit 2; }
fetched=$(cd "$1" && pwd)
bundle=$(cd "${2:-gpu-bundle}" && pwd)
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
cd "$root"
vimu=${VIMU:-target/release/vimu}
[ -x "$vimu" ] || cargo build --release --quiet -p vimu
work=$(mktemp -d "${TMPDIR:-/tmp}/vimu-compare.XXXXXX")
trap 'rm -rf "$work"' EXIT
tar -C "$work" -xf "$fetched/quick-model.tar"
python3 -c '
import sys, tarfile
with tarfile.open(sys.argv[1]) as t:
    t.extractall(sys.argv[2], members=[m for m in t if m.name.startswith("excerpt")], filter="data")' \
  "$bundle/data.tar.xz" "$work"
"$vimu" generate --model "$work/quick" --sequence "$work/excerpt" --out "$work/virtual_cpu.csv" \
  --device cpu --quiet
low=$(python3 -c 'import sys, tomllib; print(next(e["file"] for e in tomllib.load(open(sys.argv[1], "rb"))["imu"] if e["role"] == "lowcost"))' "$work/excerpt/meta.toml")
python3 experiments/gpu/diff_imu.py "$work/excerpt/$low" "$fetched/virtual_excerpt.csv" "$work/virtual_cpu.csv"
