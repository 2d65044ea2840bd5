#!/usr/bin/env python3
"""Ablations of the diffusion model, each one command writing one results table.

    experiments/ablate.py STUDY [STUDY ...] [--out DIR] [--scale F] [--epochs N] [--seed N]

STUDY is one of the names in STUDIES below, or `all`. Every study trains its variants on the
same simulated SmartPNT-like suite (`vimu simulate --suite smartpnt-like --scale F`, made once
under DIR/data), generates the virtual IMU of the held-out test sequence with each, and
evaluates it with `vimu eval imu` (per-axis RMSE against the reference IMU) and, unless
--no-nav, with `vimu nav` (EKF, low-cost stochastic model, GNSS withheld periodically so that
the INS error between fixes shows). Results: DIR/<study>/table.md and table.json, one row per
variant. experiments/summary.py gathers every study's table into one.

Runs are cached: a variant whose run folder holds a finished checkpoint trained with the same
configuration is not retrained. The same seed gives the same tables on the same machine (CPU).
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
AXES = ["gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z"]

# The base model of every study: the quick preset's network with the paper's losses.
BASE = {
    "net": {"channels": 16},
    "schedule": {"kind": "allan_scaled"},
    "train": {"epochs": 40},
}

# name -> list of (variant, config overrides, train method, generate options, init variant).
# `init` names a variant of the same study whose run the variant fine-tunes.
STUDIES = {
    "schedule": [
        ("linear", {"schedule": {"kind": "linear"}}, "diffusion", {}, None),
        ("cosine", {"schedule": {"kind": "cosine"}}, "diffusion", {}, None),
        (
            "allan (Eq. 9)",
            {"schedule": {"kind": "allan", "profile": "scenarios/profiles/hguide-i300.toml"}},
            "diffusion",
            {},
            None,
        ),
        ("allan_scaled", {}, "diffusion", {}, None),
        (
            "allan_scaled, i300 profile",
            {"schedule": {"profile": "scenarios/profiles/hguide-i300.toml"}},
            "diffusion",
            {},
            None,
        ),
    ],
    "losses": [
        ("both on (Eq. 12-13 in physical units)", {}, "diffusion", {}, None),
        ("smoothness off", {"loss": {"lambda_smooth": 0.0}}, "diffusion", {}, None),
        ("integral off", {"loss": {"lambda_integral": 0.0}}, "diffusion", {}, None),
        ("both off", {"loss": {"lambda_smooth": 0.0, "lambda_integral": 0.0}}, "diffusion", {}, None),
        ("both on, normalized", {"loss": {"normalize": True}}, "diffusion", {}, None),
        ("low-frequency term, lambda 1", {"loss": {"lambda_lowfreq": 1.0}}, "diffusion", {}, None),
        ("low-frequency term, lambda 10", {"loss": {"lambda_lowfreq": 10.0}}, "diffusion", {}, None),
        (
            "normalized integral only, no bias offset",
            {"loss": {"normalize": True, "lambda_smooth": 0.0}, "data": {"bias_offset": False}},
            "diffusion",
            {},
            None,
        ),
    ],
    "warmup": [
        ("no warm-up", {"loss": {"warmup_epochs": 0}}, "diffusion", {}, None),
        ("warm-up 10 epochs", {"loss": {"warmup_epochs": 10}}, "diffusion", {}, None),
        ("warm-up 20 epochs", {"loss": {"warmup_epochs": 20}}, "diffusion", {}, None),
    ],
    "bias_offset": [
        ("bias offset on", {"data": {"bias_offset": True}}, "diffusion", {}, None),
        ("bias offset off", {"data": {"bias_offset": False}}, "diffusion", {}, None),
    ],
    "target": [
        ("residual, x0-prediction", {}, "diffusion", {}, None),
        ("residual, eps-prediction", {"net": {"predicts": "eps"}}, "diffusion", {}, None),
        ("reference, x0-prediction", {"data": {"target": "reference"}}, "diffusion", {}, None),
        (
            "reference, eps-prediction (paper literal)",
            {"data": {"target": "reference"}, "net": {"predicts": "eps"}},
            "diffusion",
            {},
            None,
        ),
    ],
    "sampler": [
        ("DDIM 10", {}, "diffusion", {"sampler": "ddim", "steps": 10}, None),
        ("DDIM 20", {}, "diffusion", {"sampler": "ddim", "steps": 20}, None),
        ("DDIM 50", {}, "diffusion", {"sampler": "ddim", "steps": 50}, None),
        ("DDPM 1000", {}, "diffusion", {"sampler": "ddpm"}, None),
        ("DDIM 20, mean of 4", {}, "diffusion", {"sampler": "ddim", "steps": 20, "samples": 4}, None),
        ("DDIM 20, mean of 16", {}, "diffusion", {"sampler": "ddim", "steps": 20, "samples": 16}, None),
        ("DDIM 20, keep low-cost averages over 5 s", {}, "diffusion", {"steps": 20, "keep_lowcost": 5}, None),
    ],
    "baselines": [
        ("low-pass", {}, "lowpass", {}, None),
        ("deterministic network", {}, "deterministic", {}, None),
        ("diffusion, DDIM 20", {}, "diffusion", {"sampler": "ddim", "steps": 20}, None),
    ],
    # Fine-tuning data: scenarios/suites/finetune-adis16405.toml at the same scale (an ADIS16405
    # as the low-cost sensor, 2 training sequences: the stand-in for a small real paired set, of
    # which none is available offline); every variant is tested on its test sequence.
    "pretraining": [
        ("pre-trained on the suite (no fine-tuning)", {}, "diffusion", {}, None),
        ("fine-tuning set only, from scratch", {}, "diffusion", {"data": "finetune"}, None),
        (
            "pre-trained, then fine-tuned",
            {"train": {"epochs": 20}},
            "diffusion",
            {"data": "finetune"},
            "pre-trained on the suite (no fine-tuning)",
        ),
        (
            "pre-trained, then fine-tuned with its statistics refitted",
            {"train": {"epochs": 20}},
            "diffusion",
            {"data": "finetune", "refit_norm": True},
            "pre-trained on the suite (no fine-tuning)",
        ),
    ],
}


# The stochastic model `vimu nav` uses for a study's test sequence: that of its low-cost sensor.
ERROR_MODEL = {"pretraining": "adis16405"}


def deep_merge(a, b):
    out = json.loads(json.dumps(a))
    for k, v in b.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = v
    return out


def toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    raise TypeError(f"cannot write {v!r} as TOML")


def to_toml(cfg):
    lines = []
    for table, kv in cfg.items():
        lines.append(f"[{table}]")
        lines.extend(f"{k} = {toml_value(v)}" for k, v in kv.items())
    return "\n".join(lines) + "\n"


def slug(name):
    return "".join(c if c.isalnum() else "-" for c in name.lower()).strip("-").replace("--", "-")


class Runner:
    def __init__(self, args):
        self.args = args
        self.out = Path(args.out).resolve()
        self.bin = Path(args.bin).resolve() if args.bin else None
        # Training key -> run folder, so variants that differ only in generation share a run.
        self.trained = {}

    def run(self, argv, log):
        """Runs vimu with argv, appending its output to log; stops the study on failure."""
        with open(log, "a") as f:
            f.write("$ vimu " + " ".join(map(str, argv)) + "\n")
            f.flush()
            t0 = time.monotonic()
            r = subprocess.run([str(self.bin), *map(str, argv)], stdout=f, stderr=subprocess.STDOUT, cwd=ROOT)
            dt = time.monotonic() - t0
        if r.returncode != 0:
            sys.exit(f"vimu {argv[0]} failed (exit {r.returncode}); see {log}")
        return dt

    def build(self):
        if self.bin is None:
            target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
            subprocess.run(["cargo", "build", "--release", "-q", "--bin", "vimu"], cwd=ROOT, check=True)
            self.bin = target / "release" / "vimu"

    def data(self, name, suite, scale, seed):
        """A simulated suite (made once per suite, scale and seed)."""
        d = self.out / name
        stamp = d / "made-with.json"
        st = self.bin.stat()
        want = {"suite": suite, "scale": scale, "seed": seed, "program": [st.st_size, st.st_mtime_ns]}
        if stamp.exists() and json.loads(stamp.read_text()) == want:
            return d
        shutil.rmtree(d, ignore_errors=True)
        d.mkdir(parents=True)
        argv = ["simulate", "--suite", suite, "--scale", scale, "--seed", seed, "--out", d]
        self.run(argv, self.out / f"{name}.log")
        stamp.write_text(json.dumps(want))
        return d

    def test_sequence(self, data):
        seqs = sorted(p for p in (data / "test").iterdir() if (p / "meta.toml").exists())
        return seqs[0]

    def variant(self, study, vname, over, method, gen, init_dir, data, test, emodel):
        vdir = self.out / study / slug(vname)
        run = vdir / "run"
        vdir.mkdir(parents=True, exist_ok=True)
        log = vdir / "log.txt"
        cfg = deep_merge(BASE, over)
        cfg.setdefault("train", {})["seed"] = self.args.seed
        if self.args.epochs and "epochs" not in over.get("train", {}):
            cfg["train"]["epochs"] = self.args.epochs
        text = to_toml(cfg)
        st = self.bin.stat()
        # A rebuilt program retrains: the cache must not outlive the code that made it.
        key = {"config": text, "method": method, "data": str(data), "init": str(init_dir)}
        key["refit_norm"] = bool(gen.get("refit_norm"))
        key["program"] = [st.st_size, st.st_mtime_ns]
        keyf = vdir / "trained-with.json"
        train_s = None
        kj = json.dumps(key, sort_keys=True)
        if kj in self.trained:
            run, train_s = self.trained[kj]
        elif not (keyf.exists() and json.loads(keyf.read_text()) == key and (run / "checkpoint.json").exists()):
            shutil.rmtree(run, ignore_errors=True)
            (vdir / "config.toml").write_text(text)
            argv = ["train", "--data", data, "--config", vdir / "config.toml", "--method", method]
            argv += ["--out", run, "--device", "cpu", "--threads", "2", "--quiet"]
            if init_dir is not None:
                argv += ["--init", init_dir]
                if gen.get("refit_norm"):
                    argv.append("--refit-norm")
            train_s = self.run(argv, log)
            keyf.write_text(json.dumps(key))
        else:
            ck = json.loads((run / "checkpoint.json").read_text())
            train_s = sum(h["seconds"] for h in ck["state"]["history"])
        self.trained[kj] = (run, train_s)
        virt = vdir / "virtual.csv"
        argv = ["generate", "--model", run, "--sequence", test, "--out", virt, "--device", "cpu", "--threads", "2"]
        argv += ["--quiet", "--seed", self.args.seed]
        for k in ("sampler", "steps", "samples", "keep_lowcost"):
            if k in gen:
                argv += [f"--{k.replace('_', '-')}", gen[k]]
        gen_s = self.run(argv, log)
        self.run(["eval", "imu", "--sequence", test, "--virtual", virt, "--out", vdir / "eval"], log)
        rmse = json.loads((vdir / "eval" / "imu_rmse.json").read_text())
        row = {
            "variant": vname,
            "method": method,
            "virtual": {a: rmse[a]["virtual"] for a in AXES},
            "raw": {a: rmse[a]["raw"] for a in AXES},
            "improvement_pct": {a: rmse[a]["improvement_pct"] for a in AXES},
            "raw_1s": {a: rmse[a]["raw_1s"] for a in AXES},
            "virtual_1s": {a: rmse[a]["virtual_1s"] for a in AXES},
            "train_s": train_s,
            "generate_s": gen_s,
        }
        if not self.args.no_nav:
            row["nav"] = self.nav(test, virt, vdir / "nav", log, emodel)
        return run, row

    def nav(self, test, imu, out, log, emodel):
        """EKF of `imu` (a file or `lowcost`) on the test sequence into `out`; its metrics."""
        argv = ["nav", "--sequence", test, "--imu", imu, "--solver", "ekf", "--error-model", emodel]
        argv += ["--outage-every", self.args.outage_every, "--outage-length", self.args.outage_length, "--out", out]
        self.run(argv, log)
        return json.loads((out / "metrics.json").read_text())


def nav_summary(m):
    """Horizontal position RMS (m) and yaw RMS (deg) of a metrics.json."""
    rms = m["rms"] if "rms" in m else m
    h = (rms["e"] ** 2 + rms["n"] ** 2) ** 0.5
    return h, rms["yaw"]


def write_table(study, rows, raw_nav, path, args, study_test):
    head = ["variant"] + [f"{a}" for a in AXES] + ["mean impr. %", "1 s means impr. %"]
    if raw_nav is not None:
        head += ["EKF horiz. RMS m", "EKF yaw RMS deg"]
    head += ["train s", "generate s"]
    units = (
        "RMSE of the virtual IMU against the reference on the test sequence (gyro rad/s, accel m/s²); "
        "`1 s means`: the mean over axes of the improvement in the RMS of the error's 1 s averages, "
        "the part of the error a navigation filter integrates."
    )
    lines = [f"# Ablation: {study}", "", units, ""]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "---|" * len(head))
    raw = rows[0]["raw"]
    cells = ["raw low-cost"] + [f"{raw[a]:.5f}" for a in AXES] + ["0.0", "0.0"]
    if raw_nav is not None:
        h, y = nav_summary(raw_nav)
        cells += [f"{h:.3f}", f"{y:.4f}"]
    cells += ["", ""]
    lines.append("| " + " | ".join(cells) + " |")
    for r in rows:
        mean = sum(r["improvement_pct"][a] for a in AXES) / 6
        lf = sum(100 * (1 - r["virtual_1s"][a] / r["raw_1s"][a]) for a in AXES) / 6
        cells = [r["variant"]] + [f"{r['virtual'][a]:.5f}" for a in AXES] + [f"{mean:.1f}", f"{lf:.1f}"]
        if raw_nav is not None:
            h, y = nav_summary(r["nav"])
            cells += [f"{h:.3f}", f"{y:.4f}"]
        cells += [f"{r['train_s']:.0f}", f"{r['generate_s']:.1f}"]
        lines.append("| " + " | ".join(cells) + " |")
    lines += [
        "",
        f"Data: `vimu simulate --suite smartpnt-like --scale {args.scale} --seed {args.seed}`; "
        f"test sequence `{study_test}`; base model {json.dumps(BASE)} with seed {args.seed}.",
    ]
    if raw_nav is not None:
        lines.append(
            f"Navigation: `vimu nav --solver ekf --error-model {ERROR_MODEL.get(study, 'lowcost')} "
            f"--outage-every {args.outage_every} "
            f"--outage-length {args.outage_length}` on the test sequence (RMS over the whole run)."
        )
    path.write_text("\n".join(lines) + "\n")


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("studies", nargs="+", help=f"one or more of {', '.join(STUDIES)}, or all")
    p.add_argument("--out", default="runs/ablate")
    p.add_argument("--scale", type=float, default=0.02, help="suite scale (1 = the paper's durations)")
    p.add_argument("--epochs", type=int, default=0, help="override the base model's epochs")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--bin", help="vimu binary (default: cargo build --release)")
    p.add_argument("--no-nav", action="store_true", help="skip the navigation column")
    p.add_argument("--outage-every", type=float, default=10.0)
    p.add_argument("--outage-length", type=float, default=5.0)
    args = p.parse_args()
    names = list(STUDIES) if args.studies == ["all"] else args.studies
    for n in names:
        if n not in STUDIES:
            sys.exit(f"unknown study {n!r}: use one of {', '.join(STUDIES)} or all")
    r = Runner(args)
    r.out.mkdir(parents=True, exist_ok=True)
    r.build()
    data = r.data("data", "smartpnt-like", args.scale, args.seed)
    for study in names:
        t0 = time.monotonic()
        sdir = r.out / study
        sdir.mkdir(parents=True, exist_ok=True)
        rows, runs = [], {}
        need_ft = any(g.get("data") == "finetune" for _, _, _, g, _ in STUDIES[study])
        ft = r.data("data-finetune", "scenarios/suites/finetune-adis16405.toml", args.scale, args.seed) if need_ft else None
        test = r.test_sequence(ft if need_ft else data)
        emodel = ERROR_MODEL.get(study, "lowcost")
        for vname, over, method, gen, init in STUDIES[study]:
            d = ft if gen.get("data") == "finetune" else data
            init_dir = runs[init] if init else None
            print(f"[{study}] {vname} ...", flush=True)
            run, row = r.variant(study, vname, over, method, gen, init_dir, d, test, emodel)
            runs[vname] = run
            rows.append(row)
        raw_nav = None if args.no_nav else r.nav(test, "lowcost", sdir / "raw-nav", sdir / "log.txt", emodel)
        (sdir / "table.json").write_text(
            json.dumps({"study": study, "raw_nav": raw_nav, "rows": rows, "args": vars(args)}, indent=1)
        )
        write_table(study, rows, raw_nav, sdir / "table.md", args, test.relative_to(r.out))
        print(f"[{study}] {time.monotonic() - t0:.0f} s -> {sdir / 'table.md'}", flush=True)
        print((sdir / "table.md").read_text())


if __name__ == "__main__":
    main()
