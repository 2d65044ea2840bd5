#!/usr/bin/env python3
"""Benchmark: overlapping Allan deviation, 10 h at 200 Hz, six channels, octave grid.

vimu-allan (release build, example bench_oadev) against allantools.oadev on the same data in
the same run; also checks that both give the same deviations.

  python3 -m pip install --target /work/pydev allantools
  export CARGO_TARGET_DIR=/work/target-allan
  cargo build --release -p vimu-allan --example bench_oadev
  PYTHONPATH=/work/pydev python3 experiments/allan/bench.py $CARGO_TARGET_DIR/release/examples/bench_oadev
"""
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
import allantools

RATE = 200.0
N = int(10 * 3600 * RATE)
CH = 6


def main():
    exe = sys.argv[1]
    rng = np.random.default_rng(20261213)
    # White noise plus a random walk per channel (gyro-like and accel-like levels).
    data = np.empty((CH, N))
    for c in range(CH):
        white = rng.standard_normal(N) * (5e-3 if c < 3 else 3e-2)
        walk = np.cumsum(rng.standard_normal(N)) * (1e-6 if c < 3 else 1e-5)
        data[c] = white + walk + (0.0 if c < 3 else 9.8 * (c == 5))
    tmp = tempfile.mkdtemp()
    raw = os.path.join(tmp, "data.f64")
    data.astype("<f8").tofile(raw)
    out = os.path.join(tmp, "vimu.csv")
    r = subprocess.run([exe, raw, str(CH), str(RATE), out], capture_output=True, text=True, check=True)
    print(r.stdout.strip())
    vimu = {}
    for line in open(out).read().splitlines()[1:]:
        c, t, d = line.split(",")
        vimu.setdefault(int(c), []).append((float(t), float(d)))
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        res = [allantools.oadev(data[c], rate=RATE, data_type="freq", taus="octave") for c in range(CH)]
        best = min(best, time.perf_counter() - t0)
    worst = 0.0
    for c in range(CH):
        taus, devs = res[c][0], res[c][1]
        assert len(taus) == len(vimu[c]), (len(taus), len(vimu[c]))
        for (t, d), (tv, dv) in zip(zip(taus, devs), vimu[c]):
            assert abs(t - tv) <= 1e-9 * t
            worst = max(worst, abs(dv / d - 1))
    vimu_s = float(r.stdout.split("vimu_parallel_s")[1].split()[0])
    single_s = float(r.stdout.split("vimu_single_thread_s")[1].split()[0])
    print(f"allantools_oadev_s {best:.4f}")
    print(f"ratio allantools/vimu (parallel) {best / vimu_s:.1f}, (single thread) {best / single_s:.1f}")
    print(f"largest relative difference {worst:.2e}")
    os.remove(raw)


if __name__ == "__main__":
    main()
