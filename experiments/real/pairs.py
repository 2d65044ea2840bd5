#!/usr/bin/env python3
"""Every real recording of ../shared/data/real/ made into a pair, and the estimates tabulated.

    experiments/real/pairs.py [--out DIR] [--bin VIMU]

Runs `vimu pair --config C --out DIR/SET/NAME` for each configuration under
experiments/real/pairs/SET/ (FusionPortableV2: ICM-20948 beside STIM300 on one clock; WID car:
Xsens DOT beside MRU-P on separate clocks, with the RTK fixes), and writes DIR/pairs.md and
DIR/pairs.json: per recording the time offset and clock rate, the rotation, the lever arm, the
gyro offset and the residuals, each estimate with its jackknife standard error. Default DIR
runs/real/pairs; VIMU defaults to target/release/vimu (build it with `cargo build --release`).
"""

import argparse
import json
import math
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "real" / "pairs")
    ap.add_argument("--bin", type=Path, default=ROOT / "target" / "release" / "vimu")
    a = ap.parse_args()
    if not a.bin.exists():
        sys.exit(f"{a.bin}: no vimu binary; run `cargo build --release` first")
    rows = []
    for cfg in sorted((ROOT / "experiments" / "real" / "pairs").glob("*/*.toml")):
        out = a.out / cfg.parent.name / cfg.stem
        r = subprocess.run([str(a.bin), "pair", "--config", str(cfg), "--out", str(out)],
                           capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(f"{cfg}: vimu pair failed:\n{r.stderr}")
        s = tomllib.loads((out / "pair.toml").read_text())
        s["set"] = cfg.parent.name
        rows.append(s)
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "pairs.json").write_text(json.dumps(rows, indent=1))
    (a.out / "pairs.md").write_text(table(rows))
    print(table(rows))


def pm(e, scale=1.0, digits=2):
    return f"{e['value'] * scale:.{digits}f} ± {e['std'] * scale:.{digits}f}"


def table(rows):
    lines = [
        "| set | recording | samples | offset (ms) | clock rate (ppm) | rotation r, p, y (deg) "
        "| rotation s.e. (deg) | lever arm x, y, z (m) | gyro offset (deg/s) | gyro residual RMS (deg/s) "
        "| accel residual RMS (m/s²) | segments used |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for s in rows:
        a = s["alignment"]
        lever = ", ".join(
            (f"{e['value']:.3f} ± {e['std']:.3f}" if est else f"({e['value']:.0f}, s.e. {e['std']:.2f})")
            for e, est in zip(a["lever_arm_m"], a["lever_arm_estimated"]))
        seg = a["segments"]
        lines.append(
            f"| {s['set']} | {s['name']} | {s['samples']} | {pm(a['time_offset_s'], 1e3)} "
            f"| {pm(a['clock_rate_ppm'], 1, 0)} "
            f"| {', '.join(f'{v:.2f}' for v in a['rotation_rpy_deg'])} "
            f"| {', '.join(f'{v:.3f}' for v in a['rotation_std_deg'])} | {lever} "
            f"| {', '.join(f'{math.degrees(v):.3f}' for v in a['gyro_offset_rad_s'])} "
            f"| {', '.join(f'{math.degrees(v):.3f}' for v in a['gyro_residual_rms'])} "
            f"| {', '.join(f'{v:.3f}' for v in a['accel_residual_rms'])} "
            f"| {sum(x['used'] for x in seg)}/{len(seg)} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
