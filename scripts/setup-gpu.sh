#!/usr/bin/env bash
# Installs the libtorch that the GPU build (gpu/, `make gpu`) compiles and links against:
# the `torch` 2.11.0 wheel (the cu130 build, the same as PyTorch 2.11.0+cu130 on a GPU node),
# used here only for its headers and its CPU libraries, plus the two CUDA runtime wheels that
# libtorch_cpu.so names. Everything lands in .deps/gpu/ (git-ignored), pinned; nothing of it
# travels to the GPU node, which brings its own PyTorch. Idempotent, like scripts/setup.sh.
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
deps="$root/.deps/gpu"
stamp_version="torch-2.11.0+cu13rt-13.0.96+cupti-13.0.85+v1"

if [ -f "$deps/.stamp" ] && [ "$(cat "$deps/.stamp")" = "$stamp_version" ] \
   && [ -f "$deps/py/torch/lib/libtorch_cpu.so" ]; then
  exit 0
fi
# Any CPython runs pip; the wheel's libraries do not depend on the interpreter's version.
python=${VIMU_PYTHON:-$(command -v python3)}
echo "setup-gpu: installing libtorch 2.11.0 into $deps (using $python)"
mkdir -p "$deps"
"$python" -m pip install --quiet --disable-pip-version-check --no-deps --upgrade \
  --target "$deps/py" \
  torch==2.11.0 \
  nvidia-cuda-runtime==13.0.96 \
  nvidia-cuda-cupti==13.0.85
version=$(sed -n "s/^__version__ = '\(.*\)'$/\1/p" "$deps/py/torch/version.py")
if [ "$version" != "2.11.0+cu130" ]; then
  echo "setup-gpu: expected torch 2.11.0+cu130 in $deps/py, found '$version'" >&2
  exit 1
fi
# vimu-build's rpath logic looks for <deps>/py/torch/lib, the layout of .deps itself.
echo "$stamp_version" > "$deps/.stamp"
echo "setup-gpu: done"
