#!/usr/bin/env python3
"""Gathers the tables of experiments/ablate.py into one.

    experiments/summary.py [DIR]      (default DIR = runs/ablate; writes DIR/summary.md)

One row per study and variant: the mean per-axis IMU RMSE improvement over raw on the test
sequence, the gyro and accel improvements separately, and, where the study ran navigation,
the EKF horizontal and yaw RMS beside the raw data's.
"""

import json
import sys
from pathlib import Path

AXES = ["gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z"]


def horiz_yaw(m):
    r = m["rms"]
    return (r["e"] ** 2 + r["n"] ** 2) ** 0.5, r["yaw"]


def main():
    d = Path(sys.argv[1] if len(sys.argv) > 1 else "runs/ablate")
    tables = sorted(d.glob("*/table.json"))
    if not tables:
        sys.exit(f"{d}: no */table.json (run experiments/ablate.py first)")
    head = "| study | variant | mean impr. % | gyro impr. % | accel impr. % | EKF horiz. RMS m (raw) | EKF yaw RMS deg (raw) |"
    lines = ["# Ablation summary", "", head, "|---|---|---|---|---|---|---|"]
    for t in tables:
        j = json.loads(t.read_text())
        raw_nav = j.get("raw_nav")
        for r in j["rows"]:
            imp = r["improvement_pct"]
            g = sum(imp[a] for a in AXES[:3]) / 3
            a = sum(imp[a] for a in AXES[3:]) / 3
            cells = [j["study"], r["variant"], f"{(g + a) / 2:.1f}", f"{g:.1f}", f"{a:.1f}"]
            if raw_nav is not None and "nav" in r:
                (h, y), (h0, y0) = horiz_yaw(r["nav"]), horiz_yaw(raw_nav)
                cells += [f"{h:.3f} ({h0:.3f})", f"{y:.4f} ({y0:.4f})"]
            else:
                cells += ["", ""]
            lines.append("| " + " | ".join(cells) + " |")
    out = d / "summary.md"
    out.write_text("\n".join(lines) + "\n")
    print(out.read_text())


if __name__ == "__main__":
    main()
