#!/usr/bin/env python3
"""Where in frequency does the difference between two IMU files of a sequence lie?

    experiments/sim/error_spectrum.py SEQ [--a lowcost] [--b reference] [--bands 0 5 20 35 50 80 100]
        [--against SEQ2]

SEQ is a sequence folder; --a and --b name two of its IMU files by role (lowcost, reference,
ideal, ideal_lowcost: `imu_<role>.csv`, increments at one rate, as vimu simulate writes them).
For each of the six channels of the rate difference a - b this prints its RMS, the share of
its power in each frequency band (Welch, Hann windows of 2048 samples, half overlap) and the
frequency of its largest peak above the first band. With --against, the same difference in
SEQ2 (the same sequence simulated another way, e.g. at another physics rate) and the ratio of
the two RMS in each band. Used in docs/simulator.md to show where the low-cost IMU's yaw error
comes from and what the physics rate changes. numpy comes from the checkout's .deps/py (make
setup).
"""

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / ".deps" / "py"))
sys.path.insert(0, str(ROOT / "experiments" / "nav"))
import numpy as np  # noqa: E402
from error_bands import read_increments  # noqa: E402

CHANNELS = ["gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z"]


def band_shares(x, dt, edges, seg=2048):
    if len(x) < seg:
        sys.exit(f"need at least {seg} samples, the files have {len(x)}")
    w = np.hanning(seg)
    p = np.zeros(seg // 2 + 1)
    starts = range(0, len(x) - seg + 1, seg // 2)
    for i in starts:
        p += np.abs(np.fft.rfft(w * (x[i : i + seg] - x[i : i + seg].mean()))) ** 2
    f = np.fft.rfftfreq(seg, dt)
    total = p.sum()
    shares = [p[(f >= a) & (f < b)].sum() / total for a, b in zip(edges[:-1], edges[1:])]
    above = f >= edges[1]
    return shares, f[above][np.argmax(p[above])]


def rate_difference(seq, role_a, role_b):
    """The rate difference imu_<a> - imu_<b> of a sequence, (N, 6), and its sample interval."""
    for role in (role_a, role_b):
        if not (seq / f"imu_{role}.csv").is_file():
            sys.exit(f"{seq / f'imu_{role}.csv'}: no such file (roles: lowcost, reference, ideal, ideal_lowcost)")
    a = read_increments(seq / f"imu_{role_a}.csv")
    b = read_increments(seq / f"imu_{role_b}.csv")
    if len(a) != len(b) or not np.array_equal(a[:, 0], b[:, 0]):
        sys.exit(f"{seq}: imu_{role_a}.csv and imu_{role_b}.csv are not on one time grid")
    return a[:, 2:] / a[:, 1:2] - b[:, 2:] / b[:, 1:2], float(np.median(a[:, 1]))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("seq", type=Path)
    p.add_argument("--a", default="lowcost")
    p.add_argument("--b", default="reference")
    p.add_argument("--bands", type=float, nargs="+", default=[0, 5, 20, 35, 50, 80, 100])
    p.add_argument("--against", type=Path, help="a second sequence folder: band RMS ratios SEQ / SEQ2")
    args = p.parse_args()
    d, dt = rate_difference(args.seq, args.a, args.b)
    edges = sorted(args.bands)
    if len(edges) < 2 or edges[-1] > 0.5 / dt + 1e-9:
        sys.exit(f"--bands needs at least two edges, the last at most the Nyquist frequency {0.5 / dt:.6g} Hz")
    other = None
    if args.against is not None:
        other, dt2 = rate_difference(args.against, args.a, args.b)
        if len(other) != len(d) or abs(dt2 - dt) > 1e-12:
            sys.exit(f"{args.against}: {len(other)} samples at {1 / dt2:g} Hz, {args.seq} has {len(d)} at {1 / dt:g} Hz")
    heads = [f"{lo:g}-{hi:g} Hz" for lo, hi in zip(edges[:-1], edges[1:])]
    print(f"{args.seq}: imu_{args.a} - imu_{args.b}, {len(d)} samples at {1 / dt:g} Hz")
    if other is not None:
        print(f"cells: RMS in the band, {args.seq} / {args.against}")
    print("\n| channel | RMS | " + " | ".join(heads) + " | peak (Hz) |")
    print("|---" * (len(heads) + 3) + "|")
    for i, name in enumerate(CHANNELS):
        shares, peak = band_shares(d[:, i], dt, edges)
        unit = "rad/s" if i < 3 else "m/s²"
        rms = np.sqrt(np.mean(d[:, i] ** 2))
        if other is None:
            cells = " | ".join(f"{100 * s:.0f} %" for s in shares)
            print(f"| {name} | {rms:.3e} {unit} | {cells} | {peak:.1f} |")
            continue
        shares2, _ = band_shares(other[:, i], dt, edges)
        rms2 = np.sqrt(np.mean(other[:, i] ** 2))
        cells = " | ".join(f"{np.sqrt(s * rms**2 / (s2 * rms2**2)):.3f}" for s, s2 in zip(shares, shares2))
        print(f"| {name} | {rms / rms2:.3f} | {cells} | {peak:.1f} |")


if __name__ == "__main__":
    main()
