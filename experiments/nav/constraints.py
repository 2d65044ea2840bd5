#!/usr/bin/env python3
"""What the vehicle constraints do in GNSS outages: the outage test with and without them.

    experiments/nav/constraints.py SEQ [--out DIR] [--bin VIMU] [--solver ekf]
        [--every 120] [--length 30] [--sets none nhc zupt odometer nhc+odometer nhc+zupt+odometer]

SEQ is a sequence folder with an odometer (`[odometer]` in meta.toml; `vimu simulate` writes
one for a car scenario with `[odometer]`, e.g. the smartpnt-like suite). Every IMU stream of
the sequence that exists among lowcost (its own stochastic model, the low-cost profile),
ideal-lowcost (the error-free low-cost IMU, the bound, low-cost model) and reference (the
reference profile) goes through `vimu nav` with GNSS withheld for LENGTH s at the end of
every EVERY s, once per set of constraints. The table gives the horizontal error at the end
of the outages (median, 95th percentile by rank, max, over all outages), the whole-run RMS of
horizontal position and yaw, the constraint updates and the estimated odometer scale
factor. Results: DIR/table.md, DIR/table.json.
"""

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from error_bands import vimu_binary  # noqa: E402

STREAMS = [("lowcost", "lowcost"), ("ideal-lowcost", "lowcost"), ("reference", "reference")]


def run(vimu, seq, imu, model, solver, cset, every, length, out):
    argv = [str(vimu), "nav", "--sequence", str(seq), "--imu", imu, "--solver", solver,
            "--error-model", model, "--outage-every", str(every), "--outage-length", str(length),
            "--out", str(out)]
    if cset != "none":
        argv += [f"--{c}" for c in cset.split("+")]
    r = subprocess.run(argv, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"vimu nav failed on {imu} ({cset}):\n{r.stderr}")
    rms = json.loads((out / "metrics.json").read_text())["rms"]
    ends = []
    for line in (out / "outages.csv").read_text().splitlines()[1:]:
        ends.append(float(line.split(",")[2]))
    ends.sort()
    manifest = json.loads((out / "run.json").read_text())
    return {
        "outages": len(ends),
        "median_m": ends[len(ends) // 2],
        "p95_m": ends[min(len(ends) - 1, math.ceil(0.95 * len(ends)) - 1)],
        "max_m": ends[-1],
        "rms_horizontal_m": math.hypot(rms["e"], rms["n"]),
        "rms_yaw_deg": rms["yaw"],
        "updates": manifest.get("constraint_updates"),
        "odometer_scale_factor": manifest.get("odometer_scale_factor"),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("seq", type=Path)
    ap.add_argument("--out", type=Path, default=Path("runs/constraints"))
    ap.add_argument("--bin", type=Path, default=None)
    ap.add_argument("--solver", default="ekf")
    ap.add_argument("--every", type=float, default=120.0)
    ap.add_argument("--length", type=float, default=30.0)
    ap.add_argument("--sets", nargs="+",
                    default=["none", "nhc", "zupt", "odometer", "nhc+odometer", "nhc+zupt+odometer"])
    a = ap.parse_args()
    vimu = vimu_binary(a.bin)
    meta = (a.seq / "meta.toml").read_text()
    files = {"lowcost": "imu_lowcost.csv", "ideal-lowcost": "imu_ideal_lowcost.csv",
             "reference": "imu_reference.csv"}
    rows = []
    for imu, model in STREAMS:
        if f'"{files[imu]}"' not in meta:
            continue
        for cset in a.sets:
            out = a.out / f"{imu}__{cset}"
            r = run(vimu, a.seq, imu, model, a.solver, cset, a.every, a.length, out)
            r.update(imu=imu, model=model, constraints=cset)
            rows.append(r)
            print(f"{imu:14} {cset:18} median {r['median_m']:.3f} p95 {r['p95_m']:.3f} max {r['max_m']:.3f} m",
                  flush=True)
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "table.json").write_text(json.dumps(rows, indent=2) + "\n")
    lines = [
        f"Outages of {a.length:g} s every {a.every:g} s, `{a.solver}`, sequence `{a.seq.name}`: horizontal "
        "error at the end of the outages, and whole-run RMS.",
        "",
        "| IMU (model) | constraints | outages | median (m) | 95 % (m) | max (m) | RMS horizontal (m) | RMS yaw (deg) | odometer scale |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        k = r["odometer_scale_factor"]
        lines.append(
            f"| {r['imu']} ({r['model']}) | {r['constraints']} | {r['outages']} | {r['median_m']:.3f} | "
            f"{r['p95_m']:.3f} | {r['max_m']:.3f} | {r['rms_horizontal_m']:.3f} | {r['rms_yaw_deg']:.3f} | "
            + ("" if k is None else f"{100 * k:.3f} %") + " |")
    (a.out / "table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
