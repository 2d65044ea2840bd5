"""Per-channel difference of two virtual IMU files of the same input, against the correction.

usage: diff_imu.py LOWCOST A B

Prints, per channel, max |A - B|, RMS(A - B) and RMS(A - B) / RMS(A - LOWCOST): how far two
devices' (or builds') outputs are apart, measured on the scale of what the model changes.
Exits 1 if the files differ in length or stamps.
"""

import csv
import math
import sys


def read(path):
    with open(path) as f:
        r = csv.reader(f)
        head = next(r)
        rows = [[float(x) for x in row] for row in r if row]
    return head, rows


def main():
    (h0, low), (h1, a), (h2, b) = (read(p) for p in sys.argv[1:4])
    if not (len(low) == len(a) == len(b)) or any(x[0] != y[0] for x, y in zip(a, b)):
        sys.exit(f"diff_imu.py: the files differ in length or stamps ({len(low)}, {len(a)}, {len(b)} rows)")
    chans = [i for i, n in enumerate(h1) if n.startswith(("dtheta", "dvel", "gyro", "acc"))]
    print("| channel | max abs diff | RMS diff | RMS diff / RMS correction |")
    print("| --- | --- | --- | --- |")
    worst = 0.0
    for i in chans:
        d = [x[i] - y[i] for x, y in zip(a, b)]
        c = [x[i] - y[i] for x, y in zip(a, low)]
        rms_d = math.sqrt(sum(v * v for v in d) / len(d))
        rms_c = math.sqrt(sum(v * v for v in c) / len(c))
        rel = rms_d / rms_c if rms_c > 0 else float("inf")
        worst = max(worst, rel)
        print(f"| {h1[i]} | {max(abs(v) for v in d):.3e} | {rms_d:.3e} | {rel:.2e} |")
    print(f"largest relative RMS difference: {worst:.2e} ({len(a)} samples)")


if __name__ == "__main__":
    main()
