#!/usr/bin/env bash
# On a GPU node (or, as a dry run, on any machine with `cpu`): the GPU measurements of
# docs/benchmarks.md in one run, from a bundle made by experiments/gpu/prepare.sh.
#   1. the libtorch and GPU the binary sees (stops here when the device is not usable);
#   2. training windows/s for C = 16, 32, 64 and generation speed (vimu-ml bench);
#   3. the quick preset's model trained on the quick preset's data, and one epoch of the
#      full preset's model on the same data;
#   4. the test sequence's virtual IMU (quick model, DDIM 20 and 50) and a 60 s excerpt;
#   5. a table (OUT/table.md), the trained quick model (OUT/quick-model.tar) and the excerpt's
#      virtual IMU (OUT/virtual_excerpt.csv), for experiments/gpu/compare.sh on the CPU machine.
#
# usage: experiments/gpu/run.sh BUNDLE OUT [cuda|cpu]
# The node's libtorch is found through `python3` (its PyTorch); TORCH_LIB=DIR overrides.
# For a quick dry run, QUICK_EPOCHS, BENCH_ARGS and FULL_EPOCH_WINDOWS shrink the work.
set -euo pipefail
[ $# -ge 2 ] || { echo "usage: $0 BUNDLE OUT [cuda|cpu]" >&2; exit 2; }
bundle=$(cd "$1" && pwd)
out=$2
device=${3:-cuda}
mkdir -p "$out"
out=$(cd "$out" && pwd)
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
cd "$root"
log="$out/log.txt"
: > "$log"
say() { echo "$@" | tee -a "$log"; }
step() { say "+ $*"; "$@" 2>&1 | tee -a "$log"; }

if [ -z "${TORCH_LIB:-}" ]; then
  # find_spec locates the package without importing it (no CUDA initialization, no imports of
  # torch's own dependencies).
  TORCH_LIB=$(python3 -c 'import importlib.util as u, os; print(os.path.join(u.find_spec("torch").submodule_search_locations[0], "lib"))')
fi
[ -f "$TORCH_LIB/libtorch_cpu.so" ] || { say "no libtorch_cpu.so in $TORCH_LIB (set TORCH_LIB)"; exit 1; }
export LD_LIBRARY_PATH="$TORCH_LIB${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
ml="$bundle/vimu-ml"
say "bundle commit $(cat "$bundle/commit" 2>/dev/null || echo unknown), device $device, torch lib $TORCH_LIB"
gpu_name=cpu
if [ "$device" = cuda ]; then
  gpu_name=$(nvidia-smi --query-gpu=name,driver_version --format=csv,noheader 2>/dev/null | head -1 || true)
  say "nvidia-smi: ${gpu_name:-not available}"
fi
step "$ml" info --device "$device"

work=$(mktemp -d "${TMPDIR:-/tmp}/vimu-gpu.XXXXXX")
trap 'rm -rf "$work"' EXIT
python3 -c 'import sys, tarfile; tarfile.open(sys.argv[1]).extractall(sys.argv[2], filter="data")' \
  "$bundle/data.tar.xz" "$work"
test_seq=$(ls -d "$work"/data/test/* | head -1)

# shellcheck disable=SC2086  # BENCH_ARGS is a list of arguments on purpose
step "$ml" bench --device "$device" --out "$work/bench" --json "$out/bench.json" ${BENCH_ARGS:-}

quick_epochs=${QUICK_EPOCHS:+--epochs $QUICK_EPOCHS}
# shellcheck disable=SC2086
step "$ml" train --data "$work/data" --config "$bundle/model_quick.toml" --out "$work/quick" \
  --device "$device" --quiet $quick_epochs
step "$ml" train --data "$work/data" --config "$bundle/model_full.toml" --out "$work/full" \
  --device "$device" --quiet --stop-after-epoch 1
for steps in 20 50; do
  step "$ml" generate --model "$work/quick" --sequence "$test_seq" --out "$work/virtual-$steps.csv" \
    --device "$device" --sampler ddim --steps "$steps" --quiet
done
step "$ml" generate --model "$work/quick" --sequence "$work/excerpt" --out "$out/virtual_excerpt.csv" \
  --device "$device" --quiet
tar -C "$work" -cf "$out/quick-model.tar" quick

# FULL_EPOCH_WINDOWS: windows in one epoch of `vimu paper --full` (docs/benchmarks.md).
python3 - "$log" "$out" "$gpu_name" "${FULL_EPOCH_WINDOWS:-67392}" <<'PY'
import json, re, sys
log, out, gpu, full_windows = open(sys.argv[1]).read(), sys.argv[2], sys.argv[3], int(sys.argv[4])
b = json.load(open(f"{out}/bench.json"))
rows = [("device", f"{b['device']} ({gpu})"), ("libtorch", b["libtorch"] or "unknown")]
last = {}
for r in b["train"]:
    last[r["channels"]] = r
for c, r in sorted(last.items()):
    rows.append((f"bench: training C = {c} ({r['parameters']} parameters), batch {r['batch']}, epoch {r['epoch']}",
                 f"{r['windows_per_s']:.0f} windows/s"))
for r in b["generate"]:
    rows.append((f"bench: generation C = {r['channels']}, DDIM-{r['ddim_steps']}, {r['data_seconds']:.0f} s",
                 f"{r['real_time']:.1f}x real time"))
trains = re.findall(r"epoch (\d+): loss \S+ \(simple \S+\), val \S+, (\d+) windows/s\n(\d+) parameters, (\d+) windows in ([\d.]+) s", log)
if len(trains) >= 2:
    e, wps, p, w, s = trains[0]
    rows.append((f"quick preset: {e} epochs, {p} parameters", f"{w} windows in {s} s ({wps} windows/s last epoch)"))
    e, wps, p, w, s = trains[1]
    rows.append((f"full preset's model: epoch 1 on the quick data, {p} parameters", f"{w} windows in {s} s ({wps} windows/s)"))
    rows.append((f"full preset: 100 epochs of {full_windows} windows at that rate", f"{100 * full_windows / max(float(wps), 1e-9) / 3600:.2f} h"))
gens = re.findall(r"(\d+) samples \((\d+) windows\) in ([\d.]+) s \(([\d.]+)x real time\)", log)
for (n, w, s, x), label in zip(gens, ["test sequence, quick model, DDIM-20", "test sequence, quick model, DDIM-50", "60 s excerpt, quick model, its sampler"]):
    rows.append((f"generation: {label}, {int(n) / 200:.0f} s", f"{s} s = {x}x real time"))
table = "| what | measured |\n| --- | --- |\n" + "".join(f"| {a} | {v} |\n" for a, v in rows)
open(f"{out}/table.md", "w").write(table)
print(table)
PY
