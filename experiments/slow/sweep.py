#!/usr/bin/env python3
"""Can a model of the slow error earn navigation gains? The sweep of issue 17.

    experiments/slow/sweep.py DATA [DATA ...] --out DIR [--bin VIMU] [--steps N]
        [--solver ekf smoother] [--error-model lowcost reference] [--tests K]
        [--diffusion-epochs E]

DATA is a simulated suite folder (`vimu simulate --suite smartpnt-like ... --thermal-scale F`,
with train/ and test/; the test sequences' power-ons are their own). For each DATA:

    raw            the low-cost file
    slow, T seen   `vimu train` with [slow] enabled (temperature and its rate as inputs),
                   then `vimu generate --no-fast`: the low-cost IMU minus the slow estimate
    slow, T unseen the same model without the temperature (time since switch-on instead)
    classical      a manufacturer's thermal calibration: per channel, bias = p0 + p1·ΔT + p2·ΔT²
                   and scale factor q·ΔT, fitted by least squares on the training sequences'
                   1 s means against the error-free low-cost IMU (the truth a calibration
                   table has), applied to the test sequence with its reported temperature
    paper          (with --diffusion-epochs) the quick preset's diffusion model, and
    both           the diffusion model trained on the slow-corrected signal, on top of it
                   (the slow model with the temperature seen; "both, T unseen" without it)
    ideal          the error-free low-cost IMU (the bound)

go through `vimu nav` with each solver and stochastic model; the table gives horizontal and
attitude RMS and the gap closed toward the bound, (raw − stream)/(raw − ideal) under the same
stochastic model, and the paper's comparison: the stream under the high-grade model against
raw under the low-cost one. Results: DIR/table.md, DIR/table.json.
"""

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "experiments" / "nav"))
sys.path.insert(0, str(ROOT / ".deps" / "py"))
import numpy as np  # noqa: E402
from error_bands import HEADER, read_increments, vimu_binary  # noqa: E402
from error_sources import horiz, nav  # noqa: E402
from error_sources import attitude as att  # noqa: E402
from error_sources import share as gap  # noqa: E402

# The quick preset's network (vimu paper --quick: C = 16); epochs and windows per epoch
# bounded so that a variant trains in minutes on two cores.
QUICK_MODEL = """method = "diffusion"
[net]
channels = 16
[train]
epochs = {epochs}
max_windows_per_epoch = {windows}
seed = 1
"""


def run(argv):
    r = subprocess.run([str(a) for a in argv], capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"failed: {' '.join(map(str, argv))}\n{r.stderr[-3000:]}")
    return r


def read_temperature(path):
    with open(path) as f:
        head = f.readline().strip()
    if not head.endswith(",temp_c"):
        sys.exit(f"{path}: line 1: no temp_c column (simulate with a profile that has [thermal])")
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)[:, -1]


def block_means(x, n):
    m = len(x) // n
    return x[: m * n].reshape(m, n, *x.shape[1:]).mean(axis=1)


def classical_fit(train_dirs, block=200):
    """Per channel least squares of the 1 s error on (1, ΔT, ΔT², ΔT·signal)."""
    rows = [[] for _ in range(6)]
    ys = [[] for _ in range(6)]
    for d in train_dirs:
        low, ideal = read_increments(d / "imu_lowcost.csv"), read_increments(d / "imu_ideal_lowcost.csv")
        temp = read_temperature(d / "imu_lowcost.csv") - 25.0
        dt = low[:, 1:2]
        e = block_means(low[:, 2:] / dt - ideal[:, 2:] / dt, block)
        sig = block_means(ideal[:, 2:] / dt, block)
        tb = block_means(temp, block)
        for c in range(6):
            rows[c].append(np.column_stack([np.ones_like(tb), tb, tb * tb, tb * sig[:, c]]))
            ys[c].append(e[:, c])
    return [np.linalg.lstsq(np.vstack(rows[c]), np.concatenate(ys[c]), rcond=None)[0] for c in range(6)]


def classical_apply(coef, seq, out):
    low = read_increments(seq / "imu_lowcost.csv")
    temp = read_temperature(seq / "imu_lowcost.csv") - 25.0
    dt = low[:, 1]
    rate = low[:, 2:] / dt[:, None]
    fixed = np.empty_like(rate)
    for c in range(6):
        p = coef[c]
        # raw = (1 + q·ΔT)·true + b(ΔT): invert for the true signal.
        fixed[:, c] = (rate[:, c] - (p[0] + p[1] * temp + p[2] * temp * temp)) / (1.0 + p[3] * temp)
    with open(out, "w") as f:
        f.write(HEADER + "\n")
        for k in range(len(low)):
            f.write(",".join(repr(float(v)) for v in (low[k, 0], dt[k], *(fixed[k] * dt[k]))) + "\n")


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("data", type=Path, nargs="+")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--bin", type=Path)
    p.add_argument("--steps", type=int, default=1500, help="slow model training steps")
    p.add_argument("--solver", nargs="+", default=["ekf", "smoother"])
    p.add_argument("--error-model", nargs="+", default=["lowcost", "reference"])
    p.add_argument("--tests", type=int, default=1, help="test sequences per DATA (first K)")
    p.add_argument("--diffusion-epochs", type=int, default=0, help="also the paper model and both (0: off)")
    p.add_argument("--diffusion-windows", type=int, default=6000, help="training windows per epoch of the diffusion model")
    p.add_argument("--only", nargs="+", help="streams to run besides raw and ideal (default: all)")
    a = p.parse_args()
    vimu = vimu_binary(a.bin)
    a.out.mkdir(parents=True, exist_ok=True)
    table, lines = {}, []
    for data in a.data:
        label = data.name
        od = a.out / label
        od.mkdir(parents=True, exist_ok=True)
        tests = sorted(q.parent for q in (data / "test").glob("*/meta.toml"))[: a.tests]
        trains = sorted(q.parent for q in (data / "train").glob("*/meta.toml"))
        if not tests or not trains:
            sys.exit(f"{data}: needs train/*/ and test/*/ sequence folders")
        runs = {}
        want = lambda name: a.only is None or name in a.only
        for name, temperature in (("slow, T seen", "true"), ("slow, T unseen", "false")):
            if not want(name):
                continue
            cfg = od / f"{name.replace(', ', '_').replace(' ', '_')}.toml"
            cfg.write_text(f'method = "lowpass"\n[slow]\nenabled = true\ntemperature = {temperature}\nsteps = {a.steps}\n')
            run_dir = od / cfg.stem
            run([vimu, "train", "--data", data, "--config", cfg, "--out", run_dir, "--quiet"])
            runs[name] = (run_dir, ["--no-fast"])
        if a.diffusion_epochs > 0:
            for name, slow in (("paper", None), ("both", "true"), ("both, T unseen", "false")):
                if not want(name):
                    continue
                stem = name.replace(", ", "_").replace(" ", "_")
                cfg = od / f"{stem}.toml"
                text = QUICK_MODEL.format(epochs=a.diffusion_epochs, windows=a.diffusion_windows)
                if slow is not None:
                    text += f"[slow]\nenabled = true\ntemperature = {slow}\nsteps = {a.steps}\n"
                cfg.write_text(text)
                run([vimu, "train", "--data", data, "--config", cfg, "--out", od / stem, "--quiet"])
                runs[name] = (od / stem, ["--steps", "20"])
        coef = classical_fit(trains)
        (od / "classical.json").write_text(json.dumps([c.tolist() for c in coef], indent=1))
        for seq in tests:
            streams = [("raw", "lowcost")]
            for name, (rd, extra) in runs.items():
                f = od / f"{seq.name}_{rd.name}.csv"
                run([vimu, "generate", "--model", rd, "--sequence", seq, "--out", f, "--quiet", *extra])
                streams.append((name, f))
            if want("classical"):
                f = od / f"{seq.name}_classical.csv"
                classical_apply(coef, seq, f)
                streams.append(("classical", f))
            streams.append(("ideal", "ideal-lowcost"))
            res = {}
            for solver in a.solver:
                for model in a.error_model:
                    for name, imu in streams:
                        out = od / "nav" / seq.name / solver / model / name.replace(", ", "_").replace(" ", "_")
                        res[(solver, model, name)] = nav(vimu, seq, imu, solver, model, out)
                        print(f"{label}/{seq.name} {solver} {model} {name}: done", file=sys.stderr)
            for solver in a.solver:
                key = f"{label}/{seq.name}/{solver}"
                lines += [f"### {key}", "",
                          "| stream | model | horiz. RMS (m) | attitude RMS (deg) | gap closed, horiz. | gap closed, attitude | vs raw under lowcost: horiz. | attitude |",
                          "| --- | --- | --- | --- | --- | --- | --- | --- |"]
                entry = {}
                for model in a.error_model:
                    raw, ideal = res[(solver, model, "raw")], res[(solver, model, "ideal")]
                    base = res.get((solver, "lowcost", "raw"))
                    for name, _ in streams:
                        r = res[(solver, model, name)]
                        gh, ga = gap(raw, r, ideal, horiz), gap(raw, r, ideal, att)
                        vh = None if base is None else 1.0 - horiz(r) / horiz(base)
                        va = None if base is None else 1.0 - att(r) / att(base)
                        fmt = lambda x: "–" if x is None else f"{100 * x:+.0f} %"
                        lines.append(f"| {name} | {model} | {horiz(r):.3f} | {att(r):.4f} | {fmt(gh)} | {fmt(ga)} | {fmt(vh)} | {fmt(va)} |")
                        entry[f"{model}/{name}"] = {"rms": r, "horizontal_m": horiz(r), "attitude_deg": att(r),
                                                    "gap_closed_horizontal": gh, "gap_closed_attitude": ga,
                                                    "gain_vs_raw_lowcost_horizontal": vh, "gain_vs_raw_lowcost_attitude": va}
                lines.append("")
                table[key] = entry
    head = ["Slow-error sweep (experiments/slow/sweep.py). `gap closed`: (raw − stream)/(raw − ideal) under the "
            "same stochastic model; `vs raw under lowcost`: 1 − stream/raw with raw navigated under the low-cost "
            "model (the paper's comparison when the stream is navigated under the reference model).", ""]
    (a.out / "table.md").write_text("\n".join(head + lines))
    (a.out / "table.json").write_text(json.dumps(table, indent=1))
    print("\n".join(head + lines))


if __name__ == "__main__":
    main()
