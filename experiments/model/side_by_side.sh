#!/usr/bin/env bash
# Training throughput of vimu against the same network and step in PyTorch (issue 20, item 3;
# docs/benchmarks.md). Runs `vimu-ml bench` and experiments/model/pytorch_twin.py in turn,
# REPS times each (default 3), and prints per width the median windows/s of the second
# epoch of each and their ratio.
#
#   PYTHONPATH=<a PyTorch 2.13 install> experiments/model/side_by_side.sh [REPS [WINDOWS]]
#
# WINDOWS (default 640, 20 steps) is the windows per epoch of both: longer epochs average
# over more of the VM's swings in speed. vimu's two synthetic sequences are made long enough
# to hold them (4 windows per second of data at the default stride).
#
# PyTorch is not a dependency of vimu; the twin needs one that imports (docs/benchmarks.md
# says how it was made importable on the CPU-only VM).
set -euo pipefail
cd "$(dirname "$0")/../.."
reps=${1:-3}
windows=${2:-640}
seconds=$(( (windows / 2 + 3 + 3) / 4 + 1 ))
cargo build --release -q -p vimu-ml
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for r in $(seq "$reps"); do
  rm -rf "$work/vb"
  target/release/vimu-ml bench --out "$work/vb" --device cpu --ddim-steps "" --windows "$windows" --seconds "$seconds" --json "$work/vimu$r.json" >/dev/null 2>&1
  python3 experiments/model/pytorch_twin.py --windows "$windows" --json "$work/torch$r.json" >/dev/null
done
python3 - "$work" "$reps" <<'EOF'
import json, statistics, sys
work, reps = sys.argv[1], int(sys.argv[2])
def epoch2(prefix):
    out = {}
    for r in range(1, reps + 1):
        for row in json.load(open(f"{work}/{prefix}{r}.json"))["train"]:
            if row["epoch"] == 2:
                out.setdefault(row["channels"], []).append(row["windows_per_s"])
    return out
v, t = epoch2("vimu"), epoch2("torch")
print(f"{'C':>4} {'vimu windows/s':>26} {'PyTorch windows/s':>26} {'ratio':>6}")
for c in sorted(v):
    mv, mt = statistics.median(v[c]), statistics.median(t[c])
    runs = lambda xs: "/".join(f"{x:.0f}" for x in xs)
    print(f"{c:>4} {mv:>8.0f} ({runs(v[c]):>15}) {mt:>8.0f} ({runs(t[c]):>15}) {mv / mt:>6.2f}")
EOF
