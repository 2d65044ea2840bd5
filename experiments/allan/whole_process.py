#!/usr/bin/env python3
"""Benchmark: `vimu allan` as a whole process against pandas + allantools on the same CSV.

A 2 h, 200 Hz static recording with six channels in the ADIS16405 layout (time column plus
gyro and accelerometer, 16 significant digits as repr writes them), written once; then, best
of --repeat, the wall time of each program from start to exit:

    vimu allan --input F --out D          (and any further binary given with --also)
    python3 -c "pandas.read_csv(F); allantools.oadev(each channel, octave)"

Also prints where the vimu process's time goes (its --timings line on stderr).

  python3 -m pip install --target /work/pydev pandas allantools
  cargo build --release
  PYTHONPATH=/work/pydev python3 experiments/allan/whole_process.py target/release/vimu \
      [--also target/release/vimu-allan] [--file /tmp/allan2h.csv]
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time

RATE = 200.0
HOURS = 2.0
HEADER = "t_s,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s,acc_x_m_s2,acc_y_m_s2,acc_z_m_s2"

PEER = """
import sys, pandas, allantools
df = pandas.read_csv(sys.argv[1])
for c in df.columns[1:]:
    allantools.oadev(df[c].to_numpy(), rate={rate}, data_type="freq", taus="octave")
""".format(rate=RATE)


def write_recording(path):
    import numpy as np

    n = int(HOURS * 3600 * RATE)
    rng = np.random.default_rng(20261217)
    cols = [np.arange(n) / RATE]
    for c in range(6):
        white = rng.standard_normal(n) * (5e-3 if c < 3 else 3e-2)
        walk = np.cumsum(rng.standard_normal(n)) * (1e-6 if c < 3 else 1e-5)
        cols.append(white + walk + (9.80665 if c == 5 else 0.0))
    tmp = path + ".part"
    with open(tmp, "w") as f:
        f.write(HEADER + "\n")
        block = 100_000
        for s in range(0, n, block):
            rows = zip(*(c[s : s + block].tolist() for c in cols))
            f.write("".join(",".join(map(repr, r)) + "\n" for r in rows))
    os.replace(tmp, path)


def best_of(argv, repeat, env=None):
    best, err = float("inf"), ""
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = subprocess.run(argv, capture_output=True, text=True, env=env)
        dt = time.perf_counter() - t0
        if r.returncode != 0:
            sys.exit(f"failed: {' '.join(argv)}\n{r.stderr[-2000:]}")
        if dt < best:
            best, err = dt, r.stderr
    return best, err


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("vimu")
    p.add_argument("--also", nargs="*", default=[], help="further binaries with the allan command's options")
    p.add_argument("--file", default=os.path.join(tempfile.gettempdir(), "vimu_allan_2h.csv"))
    p.add_argument("--repeat", type=int, default=3)
    a = p.parse_args()
    if not os.path.exists(a.file):
        write_recording(a.file)
    size = os.path.getsize(a.file)
    print(f"input {a.file}: {size / 1e6:.1f} MB, {int(HOURS * 3600 * RATE)} rows, load average {os.getloadavg()[0]:.2f}")
    subprocess.run(["cat", a.file], stdout=subprocess.DEVNULL, check=True)  # into the page cache
    out = tempfile.mkdtemp()
    rows = []
    for exe in [a.vimu] + a.also:
        argv = [exe] + (["allan"] if os.path.basename(exe) == "vimu" else []) + ["--input", a.file, "--out", out]
        t, err = best_of(argv + ["--timings"], a.repeat)
        stages = [line for line in err.splitlines() if line.startswith("timings:")]
        rows.append((" ".join(os.path.basename(x) for x in argv[:2]), t))
        print(f"{rows[-1][0]}: {t:.3f} s  {stages[-1] if stages else ''}")
    t, _ = best_of([sys.executable, "-c", PEER, a.file], a.repeat)
    print(f"pandas read_csv + allantools oadev: {t:.3f} s")
    for name, tv in rows:
        print(f"peer / {name}: {t / tv:.1f}x")


if __name__ == "__main__":
    main()
