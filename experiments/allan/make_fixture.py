#!/usr/bin/env python3
"""Reference Allan deviations from allantools for the vimu-allan tests.

Writes crates/vimu-allan/tests/fixtures/allantools_adis16405.csv:
  - allantools.oadev (overlapping) and allantools.adev (non-overlapping), data_type="freq",
    rate 100 Hz, taus="octave", on every channel of the three ADIS16405 static recordings,
    both on the whole file ("full") and on its first 200000 samples ("head200k");
  - allantools.ci.edf_simple and allantools.ci.confidence_interval for a table of cases.

Run (allantools 2024.6 installed outside the repo):
  python3 -m pip install --target /work/pydev allantools
  PYTHONPATH=/work/pydev python3 experiments/allan/make_fixture.py ../shared/data/real/adis16405-static
"""
import gzip
import os
import sys

import numpy as np
import allantools
from allantools import ci

CHANNELS = ["gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z"]


def load(path):
    with gzip.open(path, "rt") as f:
        header = f.readline().strip().split(",")
        data = np.loadtxt(f, delimiter=",")
    assert header[0] == "t_s" and len(header) == 7, header
    return data[:, 1:]


def main():
    src = sys.argv[1] if len(sys.argv) > 1 else "../shared/data/real/adis16405-static"
    here = os.path.dirname(os.path.abspath(__file__))
    out = os.path.join(here, "..", "..", "crates", "vimu-allan", "tests", "fixtures", "allantools_adis16405.csv")
    rows = []
    for name in ["imu2", "imu3", "imu4"]:
        data = load(os.path.join(src, name + ".csv.gz"))
        for part, d in [("full", data), ("head200k", data[:200000])]:
            for c, ch in enumerate(CHANNELS):
                y = d[:, c]
                for est, fn in [("oadev", allantools.oadev), ("adev", allantools.adev)]:
                    if est == "adev" and part == "full":
                        continue
                    taus, devs, _, ns = fn(y, rate=100.0, data_type="freq", taus="octave")
                    for t, dv, n in zip(taus, devs, ns):
                        rows.append(f"{name},{part},{est},{ch},{repr(float(t))},{int(n)},{repr(float(dv))}")
    edf_rows = []
    for n_phase in [1001, 200001]:
        for m in [1, 4, 64, 256]:
            for alpha in [2, 0, -1, -2]:
                if alpha == -1 and m == 1:
                    continue  # allantools drops the square of SP 1065's m = 1 flicker-FM formula
                edf = ci.edf_simple(n_phase, m, alpha)
                lo, hi = ci.confidence_interval(1.0, edf, ci=ci.ONE_SIGMA_CI)
                edf_rows.append(f"edf,{n_phase},{m},{alpha},{repr(float(edf))},{repr(float(lo))},{repr(float(hi))}")
    with open(out, "w") as f:
        f.write("# Made by: PYTHONPATH=/work/pydev python3 experiments/allan/make_fixture.py ../shared/data/real/adis16405-static\n")
        f.write(f"# allantools {allantools.__version__}, numpy {np.__version__}; rate 100 Hz, data_type freq, taus octave\n")
        f.write("# dev rows: file,part,estimator,channel,tau_s,n,dev\n")
        f.write("# edf rows: edf,n_phase,m,alpha,edf,lo,hi  (allantools.ci.edf_simple; confidence_interval(dev=1, edf, ONE_SIGMA_CI))\n")
        for r in rows + edf_rows:
            f.write(r + "\n")
    print(f"wrote {len(rows)} dev rows and {len(edf_rows)} edf rows to {out}")


if __name__ == "__main__":
    main()
