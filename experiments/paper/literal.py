#!/usr/bin/env python3
"""Does the paper's Table IV gain come from geometry its model learned? The paper-literal study.

    experiments/paper/literal.py [--seeds 1 2] [--out DIR] [--bin VIMU] [--config FILE]

For each seed, two `vimu paper` runs of the quick preset (full-length Data09 test sequence),
both with `nav.uncalibrated_lowcost = true`:

- `lowcost`: vimu's default, the model's target is the reference moved into the low-cost IMU's
  axes and site, so the virtual IMU keeps the low-cost geometry;
- `as_recorded`: the paper's literal x0, the reference as recorded in its own axes and at its
  own site (`[model.data] geometry = "as_recorded"`); the virtual IMU is navigated with the
  reference's mounting and lever arm. It reuses the first run's simulated data.

Then the four combinations of (a) the literal target and (b) raw navigation without the
low-cost IMU's mounting and lever arm (a user who never calibrated them), per solver, with the
stochastic models of the paper (raw under the low-cost model, virtual under the high-grade one):
RMS E/N/U and yaw/pitch/roll, and the position and attitude improvements by the paper's
formula. Written to DIR/literal.md and DIR/literal.json.
"""

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent.parent
AXES = ["e", "n", "u", "yaw", "pitch", "roll"]
PAPER = {
    "raw": [0.791, 1.072, 2.162, 0.393, 0.014, 0.017],
    "virtual": [0.412, 0.443, 0.761, 0.070, 0.007, 0.008],
}


def fail(msg):
    print(f"literal.py: {msg}", file=sys.stderr)
    sys.exit(1)


def config_text(vimu, geometry, bias_offset=True):
    out = subprocess.run([vimu, "paper", "--print-config"], capture_output=True, text=True, check=True).stdout
    if "uncalibrated_lowcost = false" not in out or "[model.data]" not in out:
        fail("unexpected `vimu paper --print-config` layout")
    out = out.replace("uncalibrated_lowcost = false", "uncalibrated_lowcost = true")
    extra = "" if bias_offset else "\nbias_offset = false"
    return out.replace("[model.data]", f'[model.data]\ngeometry = "{geometry}"{extra}', 1)


def run_paper(vimu, cfg_text, seed, run, reuse=None):
    if (run / "table4.json").is_file() and (run / "manifest.toml").is_file():
        print(f"== {run}: done, kept", file=sys.stderr)
        return
    run.mkdir(parents=True, exist_ok=True)
    cfg = run / "literal-config.toml"
    cfg.write_text(cfg_text)
    argv = [vimu, "paper", "--config", str(cfg), "--seed", str(seed), "--out", str(run)]
    if reuse is not None:
        # Same seed, same suite: the simulated data and every navigation run but the virtual
        # IMU's are the other run's, byte for byte; they are kept and the rest is run.
        if not (run / "data").exists():
            os.symlink(reuse.resolve() / "data", run / "data")
        (run / ".stages").mkdir(exist_ok=True)
        (run / ".stages" / "simulate").write_text("done\n")
        for d in (reuse / ".stages").glob("nav *"):
            if d.name != "nav virtual" and not (run / ".stages" / d.name).exists():
                shutil.copytree(d, run / ".stages" / d.name)
        for d in (reuse / "nav").iterdir():
            if not d.name.startswith("virtual__") and not (run / "nav" / d.name).exists():
                shutil.copytree(d, run / "nav" / d.name)
        argv.append("--resume")
    log = run / "literal.log"
    t0 = time.time()
    with open(log, "w") as f:
        r = subprocess.run(argv, stdout=f, stderr=subprocess.STDOUT)
    if r.returncode != 0:
        fail(f"{' '.join(argv)} failed (exit {r.returncode}); see {log}")
    print(f"== {run}: {time.time() - t0:.0f} s", file=sys.stderr)


def rms(t4, key):
    v = t4.get(key)
    if v is None:
        fail(f"table4.json has no {key}")
    return [v["rms"][a] for a in AXES]


def improvement(base, new):
    n = lambda v: math.sqrt(sum(x * x for x in v))
    return 100.0 * (1.0 - n(new) / n(base))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    p.add_argument("--out", type=Path, default=ROOT / "runs" / "literal")
    p.add_argument("--bin", help="vimu binary (default: cargo build --release)")
    p.add_argument(
        "--no-bias-offset",
        action="store_true",
        help="also the literal target without the b0 augmentation (a third run per seed, `as_recorded_nob0`)",
    )
    a = p.parse_args()
    vimu = a.bin
    if vimu is None:
        subprocess.run(["cargo", "build", "--release", "-q", "--bin", "vimu"], cwd=ROOT, check=True)
        vimu = str(ROOT / "target" / "release" / "vimu")
    rows = []
    for seed in a.seeds:
        base = a.out / f"seed{seed}" / "lowcost"
        lit = a.out / f"seed{seed}" / "as_recorded"
        run_paper(vimu, config_text(vimu, "lowcost"), seed, base)
        run_paper(vimu, config_text(vimu, "as_recorded"), seed, lit, reuse=base)
        t_base = json.loads((base / "table4.json").read_text())
        t_lit = json.loads((lit / "table4.json").read_text())
        variants = {"lowcost": t_base, "as_recorded": t_lit}
        if a.no_bias_offset:
            nob0 = a.out / f"seed{seed}" / "as_recorded_nob0"
            run_paper(vimu, config_text(vimu, "as_recorded", bias_offset=False), seed, nob0, reuse=base)
            variants["as_recorded_nob0"] = json.loads((nob0 / "table4.json").read_text())
        for name, t in variants.items():
            ck = json.loads((a.out / f"seed{seed}" / name / "model" / "checkpoint.json").read_text())
            for solver in ["ekf", "smoother"]:
                rows.append(
                    {
                        "seed": seed,
                        "model": name,
                        "model_solver": solver,
                        "sigma_b0": ck["sigma_b0"],
                        "virtual_rms": rms(t, f"virtual/{solver}/reference"),
                        "gap_closed_rms": t[f"gap_closed/{solver}/reference"]["rms"],
                    }
                )
        t3_base = json.loads((base / "table3.json").read_text())
        t3_lit = json.loads((lit / "table3.json").read_text())
        for solver in ["ekf", "smoother"]:
            raw = {
                False: rms(t_base, f"lowcost/{solver}/lowcost"),
                True: rms(t_base, f"lowcost-uncalibrated/{solver}/lowcost"),
            }
            virt = {
                False: rms(t_base, f"virtual/{solver}/reference"),
                True: rms(t_lit, f"virtual/{solver}/reference"),
            }
            bound = rms(t_base, f"ideal-lowcost/{solver}/reference")
            for a_lit in (False, True):
                for b_uncal in (False, True):
                    rows.append(
                        {
                            "seed": seed,
                            "solver": solver,
                            "a_literal_target": a_lit,
                            "b_uncalibrated_raw": b_uncal,
                            "raw_rms": raw[b_uncal],
                            "virtual_rms": virt[a_lit],
                            "bound_rms": bound,
                            "position_improvement_pct": improvement(raw[b_uncal][:3], virt[a_lit][:3]),
                            "attitude_improvement_pct": improvement(raw[b_uncal][3:], virt[a_lit][3:]),
                        }
                    )
        rows.append(
            {
                "seed": seed,
                "table3": {
                    ax: {
                        "raw_sensor_only": t3_base[ax]["raw_sensor_only"],
                        "raw_as_recorded": t3_base[ax]["raw_as_recorded"],
                        "virtual_lowcost_geometry": t3_base[ax]["virtual"],
                        "virtual_as_recorded": t3_lit[ax]["virtual"],
                    }
                    for ax in t3_base
                },
            }
        )
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "literal.json").write_text(json.dumps(rows, indent=2) + "\n")
    f3 = lambda v: " / ".join(f"{x:.3f}" for x in v)
    md = [
        "| seed | solver | (a) literal target | (b) uncalibrated raw | raw E/N/U m | raw yaw/pitch/roll deg "
        "| virtual E/N/U m | virtual yaw/pitch/roll deg | position impr. | attitude impr. |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if "solver" not in r or "model" in r:
            continue
        md.append(
            f"| {r['seed']} | {r['solver']} | {'yes' if r['a_literal_target'] else 'no'} | "
            f"{'yes' if r['b_uncalibrated_raw'] else 'no'} | {f3(r['raw_rms'][:3])} | {f3(r['raw_rms'][3:])} | "
            f"{f3(r['virtual_rms'][:3])} | {f3(r['virtual_rms'][3:])} | {r['position_improvement_pct']:.1f}% | "
            f"{r['attitude_improvement_pct']:.1f}% |"
        )
    md.append(
        f"| paper | | | | {f3(PAPER['raw'][:3])} | {f3(PAPER['raw'][3:])} | {f3(PAPER['virtual'][:3])} | "
        f"{f3(PAPER['virtual'][3:])} | {improvement(PAPER['raw'][:3], PAPER['virtual'][:3]):.1f}% | "
        f"{improvement(PAPER['raw'][3:], PAPER['virtual'][3:]):.1f}% |"
    )
    md += ["", "Each model's virtual IMU under the high-grade model, its σ_b0 (rad/s, m/s²) and the gap it "
           "closed toward the error-free low-cost IMU (RMS, position / attitude).", "",
           "| seed | model | solver | σ_b0 gyro x/y/z | σ_b0 accel x/y/z | virtual E/N/U m | virtual yaw/pitch/roll deg | gap closed |",
           "|---|---|---|---|---|---|---|---|"]
    pct = lambda x: "n/a" if x is None else f"{100 * x:.0f}%"
    for r in rows:
        if "model" not in r:
            continue
        s0 = r["sigma_b0"]
        md.append(
            f"| {r['seed']} | {r['model']} | {r['model_solver']} | {' / '.join(f'{x:.4f}' for x in s0[:3])} | "
            f"{' / '.join(f'{x:.4f}' for x in s0[3:])} | {f3(r['virtual_rms'][:3])} | {f3(r['virtual_rms'][3:])} | "
            f"{pct(r['gap_closed_rms']['position'])} / {pct(r['gap_closed_rms']['attitude'])} |"
        )
    md += ["", "Table III (RMSE, rad/s and m/s²): raw against the reference moved to the low-cost site "
           "(sensor only) and as recorded; virtual of each model in its own geometry.", "",
           "| seed | axis | raw, sensor only | raw, as recorded | virtual (lowcost geometry) | virtual (as recorded) |",
           "|---|---|---|---|---|---|"]
    for r in rows:
        if "table3" not in r:
            continue
        for ax, v in r["table3"].items():
            md.append(
                f"| {r['seed']} | {ax} | {v['raw_sensor_only']:.4f} | {v['raw_as_recorded']:.4f} | "
                f"{v['virtual_lowcost_geometry']:.4f} | {v['virtual_as_recorded']:.4f} |"
            )
    (a.out / "literal.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))


if __name__ == "__main__":
    main()
