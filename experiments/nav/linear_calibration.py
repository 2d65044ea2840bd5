#!/usr/bin/env python3
"""How much of the slow low-cost error is a fixed function of the signal? A calibration study.

    experiments/nav/linear_calibration.py DATA [--test NAME] [--span S] [--error-model M]
        [--out DIR] [--bin VIMU]

DATA is a simulated suite folder (`vimu simulate --suite ... --out DATA`: train/ and test/
sequences holding `imu_ideal_lowcost.csv`). On the training sequences the slow low-cost error
(S-second block means of low-cost − ideal low-cost, rates) is regressed by least squares on the
low-cost signal's own S-second means and a constant: e ≈ A·x + b, 6 × 7 numbers, which is
what scale factors, misalignments and g-sensitivity (fixed for the one unit a suite uses) and a
mean bias amount to. The fit is applied to the held-out test sequence (corrected = low-cost −
(A·x + b), sample by sample) and the EKF runs on raw, corrected and error-free data under the
same stochastic model (`--error-model`, default reference: the paper's setting).

This is an upper bound for a linear calibration learned from pairs: it fits against the
error-free IMU, which only a simulation has. Results: DIR/table.md, DIR/table.json.
"""

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / ".deps" / "py"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import numpy as np  # noqa: E402
from error_bands import nav_rms, read_increments, vimu_binary, write_increments  # noqa: E402

CHANNELS = ["gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z"]


def pair(seq):
    low_p, ideal_p = seq / "imu_lowcost.csv", seq / "imu_ideal_lowcost.csv"
    for f in (low_p, ideal_p):
        if not f.is_file():
            sys.exit(f"{f}: missing (simulate with a vimu that writes imu_ideal_lowcost.csv)")
    low, ideal = read_increments(low_p), read_increments(ideal_p)
    if low.shape != ideal.shape:
        sys.exit(f"{low_p} and {ideal_p} differ in length")
    dt = low[:, 1:2]
    return low, low[:, 2:] / dt, (low[:, 2:] - ideal[:, 2:]) / dt


def block_means(x, n):
    m = len(x) // n
    return x[: m * n].reshape(m, n, x.shape[1]).mean(axis=1)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("data", type=Path)
    p.add_argument("--test", help="test sequence name (default: the first under test/)")
    p.add_argument("--span", type=float, default=1.0)
    p.add_argument("--error-model", default="reference")
    p.add_argument("--out", type=Path, default=ROOT / "runs" / "linear_calibration")
    p.add_argument("--bin", type=Path, help="vimu binary (default: cargo build --release)")
    a = p.parse_args()
    if not (a.span > 0 and np.isfinite(a.span)):
        sys.exit(f"--span {a.span}: must be a positive number of seconds")
    train = sorted(d for d in (a.data / "train").glob("*") if (d / "meta.toml").is_file())
    tests = sorted(d for d in (a.data / "test").glob("*") if (d / "meta.toml").is_file())
    if not train or not tests:
        sys.exit(f"{a.data}: needs sequence folders under train/ and test/")
    test = a.data / "test" / a.test if a.test else tests[0]
    a.bin = vimu_binary(a.bin)

    xs, es = [], []
    for seq in train:
        low, x, e = pair(seq)
        n = max(1, int(round(a.span / np.median(low[:, 1]))))
        xs.append(block_means(x, n))
        es.append(block_means(e, n))
    x, e = np.vstack(xs), np.vstack(es)
    feats = np.hstack([x, np.ones((len(x), 1))])
    # Columns scaled to unit RMS so that one solve suits rad/s and m/s² alike.
    scale = np.sqrt((feats**2).mean(axis=0))
    coef, *_ = np.linalg.lstsq(feats / scale, e, rcond=None)
    coef = coef / scale[:, None]  # (7, 6): e = [x, 1] @ coef

    low, xt, et = pair(test)
    n = max(1, int(round(a.span / np.median(low[:, 1]))))
    fit = np.hstack([xt, np.ones((len(xt), 1))]) @ coef
    slow_before = np.sqrt((block_means(et, n) ** 2).mean(axis=0))
    slow_after = np.sqrt((block_means(et - fit, n) ** 2).mean(axis=0))

    a.out.mkdir(parents=True, exist_ok=True)
    corrected = a.out / "corrected.csv"
    write_increments(corrected, low[:, :2], low[:, 2:] - fit * low[:, 1:2])
    rows = {
        "raw": nav_rms(a.bin, test, "lowcost", a.error_model, a.out / "nav_raw"),
        "calibrated": nav_rms(a.bin, test, corrected, a.error_model, a.out / "nav_calibrated"),
        "ideal": nav_rms(a.bin, test, "ideal-lowcost", a.error_model, a.out / "nav_ideal"),
    }
    lines = [
        f"Linear calibration fitted on {len(train)} training sequences ({len(x)} blocks of "
        f"{a.span:g} s), applied to `{test}`.",
        "",
        f"RMS of the {a.span:g} s means of the low-cost error on the test sequence, before / after:",
        "",
        "| channel | before | after |",
        "| --- | --- | --- |",
    ]
    for c, b, f in zip(CHANNELS, slow_before, slow_after):
        lines.append(f"| {c} | {b:.3e} | {f:.3e} |")
    lines += [
        "",
        f"EKF (`--error-model {a.error_model}`), RMS over the run:",
        "",
        "| stream | E (m) | N (m) | U (m) | horiz. (m) | yaw (deg) | pitch (deg) | roll (deg) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, v in rows.items():
        h = float(np.hypot(v[0], v[1]))
        lines.append(f"| {name} | {v[0]:.3f} | {v[1]:.3f} | {v[2]:.3f} | {h:.3f} | {v[3]:.4f} | {v[4]:.4f} | {v[5]:.4f} |")
    (a.out / "table.md").write_text("\n".join(lines) + "\n")
    (a.out / "table.json").write_text(json.dumps({
        "coefficients": {c: coef[:, i].tolist() for i, c in enumerate(CHANNELS)},
        "slow_rms_before": dict(zip(CHANNELS, slow_before.tolist())),
        "slow_rms_after": dict(zip(CHANNELS, slow_after.tolist())),
        "nav_rms": rows,
    }, indent=2) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
