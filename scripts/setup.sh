#!/usr/bin/env bash
# Installs every native dependency vimu needs into .deps/ (git-ignored), pinned.
# Idempotent: a complete install is detected by a stamp file and costs under a second.
# Nothing is fetched from outside the package registries (PyPI here).
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
deps="$root/.deps"
py_target="$deps/py"
# shellcheck source=../native-versions.env
. "$root/native-versions.env"
stamp_version="torch-$TORCH+cu13rt-$NVIDIA_CUDA_RUNTIME+cupti-$NVIDIA_CUDA_CUPTI+mujoco-$MUJOCO+gtsam-$GTSAM+numpy-$NUMPY+v1"

# The Python whose shared libpython the embedded GTSAM route links against. pyo3 needs a
# CPython built with --enable-shared; the pyenv 3.11 on this machine kind is one.
find_python() {
  local cands=("${VIMU_PYTHON:-}" "$HOME/.pyenv/versions/3.11.7/bin/python3.11" "$(command -v python3.11 || true)" "$(command -v python3 || true)")
  for p in "${cands[@]}"; do
    [ -n "$p" ] && [ -x "$p" ] || continue
    if "$p" -c 'import sys, sysconfig; sys.exit(0 if sys.version_info[:2]==(3,11) and sysconfig.get_config_var("Py_ENABLE_SHARED") else 1)' 2>/dev/null; then
      "$p" -c 'import sys; print(sys.executable)'
      return 0
    fi
  done
  return 1
}

# Figures draw their text with DejaVu Sans (vimu-report); the font comes from Debian.
if [ ! -f /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf ]; then
  echo "setup: installing Debian's fonts-dejavu-core for figure text"
  if [ "$(id -u)" = 0 ]; then
    apt-get install -y -q fonts-dejavu-core >/dev/null || { apt-get update -q >/dev/null && apt-get install -y -q fonts-dejavu-core >/dev/null; }
  else
    sudo apt-get install -y -q fonts-dejavu-core >/dev/null
  fi
fi

if [ -f "$deps/.stamp" ] && [ "$(cat "$deps/.stamp")" = "$stamp_version" ] \
   && [ -e "$deps/python3" ] && [ -f "$py_target/torch/lib/libtorch_cpu.so" ]; then
  exit 0
fi

python=$(find_python) || {
  echo "setup: no CPython 3.11 with a shared libpython found; set VIMU_PYTHON to one" >&2
  exit 1
}
echo "setup: installing native dependencies into $deps (using $python)"
mkdir -p "$deps"

# One --target folder for every wheel: torch's libtorch_cpu.so carries an RPATH of
# $ORIGIN/../../nvidia/cu13/lib, so the CUDA runtime and CUPTI wheels land where it looks.
"$python" -m pip install --quiet --disable-pip-version-check --no-deps --upgrade \
  --target "$py_target" \
  "torch==$TORCH" \
  "nvidia-cuda-runtime==$NVIDIA_CUDA_RUNTIME" \
  "nvidia-cuda-cupti==$NVIDIA_CUDA_CUPTI" \
  "mujoco==$MUJOCO" \
  "gtsam==$GTSAM" \
  "numpy==$NUMPY"

# mujoco-rs wants a folder holding a file named exactly libmujoco.so.
mkdir -p "$deps/mujoco-link"
mj=$(ls "$py_target/mujoco/libmujoco.so.$MUJOCO")
ln -sfn "$mj" "$deps/mujoco-link/libmujoco.so"
ln -sfn "$python" "$deps/python3"
"$python" -c 'import sysconfig; print(sysconfig.get_config_var("LIBDIR"))' > "$deps/python-libdir"

# Check that what was installed loads, with nothing but the paths vimu itself will set.
PYTHONPATH="$py_target" "$python" -c 'import gtsam, numpy; gtsam.PreintegrationCombinedParams.MakeSharedU(9.81)' \
  || { echo "setup: gtsam does not import from $py_target" >&2; exit 1; }

echo "$stamp_version" > "$deps/.stamp"
echo "setup: done"
