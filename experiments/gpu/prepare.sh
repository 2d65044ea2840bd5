#!/usr/bin/env bash
# On the CPU machine: builds the GPU binary (`make gpu`) and packs what a GPU node needs into
# one folder (default gpu-bundle/, git-ignored, well under the 64 MiB a node takes along):
# the binary, the quick preset's training data and test sequence (pack.py), and the quick and full presets' training configurations.
# Then, on the node, from the checkout's root: experiments/gpu/run.sh gpu-bundle OUT
#
# usage: experiments/gpu/prepare.sh [BUNDLE]
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
cd "$root"
bundle=${1:-gpu-bundle}
python=${VIMU_PYTHON:-python3}

make -s gpu
make -s setup
cargo build --release --quiet -p vimu
vimu=target/release/vimu

mkdir -p "$bundle"
cp gpu/target/release/vimu-ml "$bundle/vimu-ml"
"$vimu" paper --quick --print-model-config > "$bundle/model_quick.toml"
"$vimu" paper --full --print-model-config > "$bundle/model_full.toml"

# The quick preset's data, simulated exactly as `vimu paper --quick` does (same suite, scales
# and seed), unless a previous prepare left it.
data=runs/gpu-data
if [ ! -f "$data/.complete" ]; then
  read -r suite scale test_scale variants seed < <("$vimu" paper --quick --print-config | "$python" -c '
import sys, tomllib
c = tomllib.loads(sys.stdin.read()); d = c["data"]
print(d["suite"], d["scale"], d.get("test_scale", 1.0), d.get("variants", 1), c.get("seed", 1))')
  rm -rf "$data"
  "$vimu" simulate --suite "$suite" --scale "$scale" --test-scale "$test_scale" \
    --variants "$variants" --seed "$seed" --out "$data"
  touch "$data/.complete"
fi

"$python" experiments/gpu/pack.py "$data" "$bundle/data.tar.xz"
git rev-parse HEAD > "$bundle/commit"
du -sh "$bundle"
size=$(du -sm "$bundle" | cut -f1)
if [ "$size" -ge 60 ]; then
  echo "prepare: $bundle is $size MiB; a node takes at most 64 MiB with the checkout" >&2
  exit 1
fi
echo "prepare: done; on the GPU node run: experiments/gpu/run.sh $bundle \$OUT"
