#!/usr/bin/env bash
# Peak memory and wall time of a navigation run against the sequence's length
# (docs/benchmarks.md, "Memory of a navigation run"; issue 20 item 2).
#
#   experiments/nav/long_run_memory.sh HOURS [SOLVER [BINARY...]]
#
# Writes the analytic test drive with the i300's errors, HOURS long at 200 Hz with truth at
# 200 Hz (the long_sequence example of vimu-nav), then runs each BINARY (default: this
# checkout's vimu-nav) on it with SOLVER (default ekf) and 30 s outages every 120 s, three
# times each in turn, and prints the least wall time and the largest resident set of each.
# Where two binaries are given, it also says whether their output files are byte-identical
# (run.json aside: it records the timing).
set -euo pipefail
cd "$(dirname "$0")/../.."
hours=${1:?usage: long_run_memory.sh HOURS [SOLVER [BINARY...]]}
solver=${2:-ekf}
shift $(( $# >= 2 ? 2 : 1 ))
bins=("$@")
if [ ${#bins[@]} -eq 0 ]; then
  cargo build --release -p vimu-nav >/dev/null
  bins=(target/release/vimu-nav)
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cargo run --release -q -p vimu-nav --example long_sequence -- "$hours" "$work/seq"
k=0
for b in "${bins[@]}"; do
  best=""; peak=0
  for rep in 1 2 3; do
    rm -rf "$work/out$k"
    /usr/bin/time -f "%e %M" -o "$work/time" "$b" nav --sequence "$work/seq" --imu lowcost \
      --solver "$solver" --outage-every 120 --outage-length 30 --out "$work/out$k" >/dev/null 2>&1
    read -r wall kb < "$work/time"
    if [ -z "$best" ] || awk "BEGIN{exit !($wall < $best)}"; then best=$wall; fi
    if [ "$kb" -gt "$peak" ]; then peak=$kb; fi
  done
  echo "$b: $solver over $hours h: wall $best s (least of 3), peak $((peak / 1024)) MB"
  k=$((k + 1))
done
if [ ${#bins[@]} -ge 2 ]; then
  same=yes
  for f in $(ls "$work/out0"); do
    [ "$f" = run.json ] && continue
    cmp -s "$work/out0/$f" "$work/out1/$f" || { echo "differs: $f"; same=no; }
  done
  echo "outputs byte-identical (run.json aside): $same"
fi
