#!/usr/bin/env python3
"""Which mapping of a sensor profile's bias terms navigates best: `vimu nav --bias-model`.

    experiments/nav/bias_models.py DIR [DIR ...] [--out OUT] [--bin VIMU] [--solver ekf]
        [--every 120] [--length 30] [--models lumped datasheet]

DIR is a sequence folder or a folder of them (searched two levels deep for meta.toml), e.g.
a suite simulated with a seed other than the paper's, so that no sequence was used to choose
anything. Each sequence's low-cost IMU (with the low-cost profile) and reference IMU (the
reference profile) goes through `vimu nav` once per mapping, with GNSS withheld for LENGTH s at
the end of every EVERY s (the stochastic model decides how the filter bridges them). Per run:
RMS of E, N, U (m) and yaw (deg), and the horizontal error at the end of the outages (median,
max). The summary averages each figure over the sequences. Results: OUT/table.md,
OUT/table.json.
"""

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from error_bands import vimu_binary  # noqa: E402

STREAMS = [("lowcost", "lowcost"), ("reference", "reference")]


def sequences(dirs):
    out = []
    for d in dirs:
        if (d / "meta.toml").is_file():
            out.append(d)
            continue
        out.extend(sorted(p.parent for p in d.glob("*/meta.toml")))
        out.extend(sorted(p.parent for p in d.glob("*/*/meta.toml")))
    return out


def run(vimu, seq, imu, model, mapping, solver, every, length, out):
    argv = [str(vimu), "nav", "--sequence", str(seq), "--imu", imu, "--solver", solver,
            "--error-model", model, "--bias-model", mapping, "--out", str(out)]
    if every > 0:
        argv += ["--outage-every", str(every), "--outage-length", str(length)]
    r = subprocess.run(argv, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"vimu nav failed on {seq} {imu} ({mapping}):\n{r.stderr}")
    rms = json.loads((out / "metrics.json").read_text())["rms"]
    ends = []
    if every > 0:
        ends = sorted(float(x.split(",")[2]) for x in (out / "outages.csv").read_text().splitlines()[1:])
    return {
        "e": rms["e"], "n": rms["n"], "u": rms["u"], "yaw": rms["yaw"],
        "outage_median": ends[len(ends) // 2] if ends else None,
        "outage_max": ends[-1] if ends else None,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dirs", nargs="+", type=Path)
    ap.add_argument("--out", type=Path, default=Path("runs/bias-models"))
    ap.add_argument("--bin", type=Path, default=None)
    ap.add_argument("--solver", default="ekf")
    ap.add_argument("--every", type=float, default=120.0, help="0: no outages")
    ap.add_argument("--length", type=float, default=30.0)
    ap.add_argument("--models", nargs="+", default=["lumped", "datasheet"])
    a = ap.parse_args()
    vimu = vimu_binary(a.bin)
    seqs = sequences(a.dirs)
    if not seqs:
        sys.exit("no sequence folders (meta.toml) under " + " ".join(map(str, a.dirs)))
    rows = []
    for seq in seqs:
        for imu, model in STREAMS:
            for mapping in a.models:
                out = a.out / f"{seq.name}__{imu}__{mapping}"
                r = run(vimu, seq, imu, model, mapping, a.solver, a.every, a.length, out)
                r.update(sequence=seq.name, imu=imu, mapping=mapping)
                rows.append(r)
                print(f"{seq.name:8} {imu:9} {mapping:9} RMS E {r['e']:.3f} N {r['n']:.3f} U {r['u']:.3f} "
                      f"yaw {r['yaw']:.3f}  outage median {r['outage_median']}", flush=True)
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "table.json").write_text(json.dumps(rows, indent=2) + "\n")
    keys = ["e", "n", "u", "yaw", "outage_median", "outage_max"]
    lines = [
        f"`{a.solver}`, " + (f"outages of {a.length:g} s every {a.every:g} s" if a.every > 0 else "no outages")
        + f", {len(seqs)} sequences "
        f"({', '.join(s.name for s in seqs)}): the mean over the sequences of each figure.",
        "",
        "| IMU | bias model | RMS E (m) | RMS N (m) | RMS U (m) | RMS yaw (deg) | outage end, median (m) | outage end, max (m) | sequences best (horizontal RMS) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for imu, _ in STREAMS:
        best = {}
        for seq in seqs:
            cand = [r for r in rows if r["sequence"] == seq.name and r["imu"] == imu]
            b = min(cand, key=lambda r: r["e"] ** 2 + r["n"] ** 2)
            best[b["mapping"]] = best.get(b["mapping"], 0) + 1
        for mapping in a.models:
            sel = [r for r in rows if r["imu"] == imu and r["mapping"] == mapping]
            m = {k: [r[k] for r in sel if r[k] is not None] for k in keys}
            f = {k: (f"{statistics.mean(v):.3f}" if v else "") for k, v in m.items()}
            lines.append(
                f"| {imu} | {mapping} | {f['e']} | {f['n']} | {f['u']} | {f['yaw']} | "
                f"{f['outage_median']} | {f['outage_max']} | {best.get(mapping, 0)} of {len(seqs)} |")
    (a.out / "table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
