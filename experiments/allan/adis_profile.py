#!/usr/bin/env python3
"""Build scenarios/profiles/adis16405.toml from `vimu allan` fits of the three recordings.

  for f in imu2 imu3 imu4; do
    vimu allan --input ../shared/data/real/adis16405-static/$f.csv.gz --out runs/allan/$f
  done
  python3 experiments/allan/adis_profile.py runs/allan

Noise terms: per axis, the mean over the three recordings of the fitted value; the spread
(min..max) goes into `sources`. Deterministic terms: from the data README (output LSBs) and
the ADIS16405 data sheet (as recalled; no copy offline).
"""
import os
import sys
import tomllib

FILES = ["imu2", "imu3", "imu4"]
GYRO = ["quantization_urad", "arw_deg_sqrt_h", "bias_instability_deg_h", "rrw_deg_h_sqrt_h", "rate_ramp_deg_h2"]
ACC = ["quantization_mm_s", "vrw_m_s_sqrt_h", "bias_instability_ug", "rrw_m_s_h_sqrt_h", "rate_ramp_m_s_h2"]


def num(x):
    s = f"{x:.4g}"
    return s if ("." in s or "e" in s) else s + ".0"


def fmt(v):
    return "[" + ", ".join(num(x) for x in v) + "]"


def main():
    root = sys.argv[1]
    fits = [tomllib.load(open(os.path.join(root, f, "noise.toml"), "rb")) for f in FILES]
    here = os.path.dirname(os.path.abspath(__file__))
    out = os.path.join(here, "..", "..", "scenarios", "profiles", "adis16405.toml")
    lines = []
    spread = []
    for triad, keys in [("gyro", GYRO), ("accel", ACC)]:
        block = [f"[{triad}.noise]"]
        for k in keys:
            per = [f[triad]["noise"][k] for f in fits]
            mean = [sum(p[a] for p in per) / 3 for a in range(3)]
            block.append(f"{k} = {fmt(mean)}")
            spread.append(f"{triad}.{k} per recording (imu2; imu3; imu4): " + "; ".join(fmt(p) for p in per))
        lines.append("\n".join(block))
    sources = [
        "noise terms: mean over the three recordings of shared/data/real/adis16405-static (University of Calgary, R package imudata, CC BY-NC-SA 4.0) of the `vimu allan` weighted NNLS fit, full files, octave grid",
        *spread,
        "lsb: 0.05 deg/s gyro, 3.33 mg accel (exact count steps of the recordings, shared/data/README.md)",
        "turn-on bias 3 deg/s and 50 mg, misalignment 0.05 deg = 0.87 mrad, gyro linear-acceleration effect 0.05 deg/s/g = 180 deg/h/g: ADIS16405 data sheet as recalled [unverified, no copy offline]",
        "scale factor: not known from the recordings; 1 % (1e4 ppm) as a MEMS class figure [not from a data sheet]",
        "bias instability synthesized as a Gauss-Markov sum 0.01 s .. 1e4 s (flat floor over the recorded tau range)",
    ]
    text = [
        "# Analog Devices ADIS16405 MEMS IMU, fitted from the three shared static recordings (100 Hz, 2.78 h each).",
        "# Made by experiments/allan/adis_profile.py (command at its top).",
        'name = "ADIS16405"',
        'description = "MEMS IMU; Allan terms fitted from three static recordings"',
        "sources = [\n" + "".join(f"  {s!r},\n".replace("'", '"') for s in sources) + "]",
        "sample_rate_hz = 100.0",
        "",
        "[gyro]\nturn_on_bias_deg_h = [10800.0, 10800.0, 10800.0]\nscale_factor_ppm = [10000.0, 10000.0, 10000.0]\nmisalignment_mrad = 0.87\ng_sensitivity_deg_h_per_g = 180.0\nlsb_deg_s = 0.05",
        "",
        lines[0],
        "",
        '[gyro.bias_instability_model]\nkind = "gauss_markov_sum"\ntau_min_s = 0.01\ntau_max_s = 10000.0\nterms_per_decade = 2',
        "",
        "[accel]\nturn_on_bias_mg = [50.0, 50.0, 50.0]\nscale_factor_ppm = [10000.0, 10000.0, 10000.0]\nmisalignment_mrad = 0.87\nlsb_mg = 3.33",
        "",
        lines[1],
        "",
        '[accel.bias_instability_model]\nkind = "gauss_markov_sum"\ntau_min_s = 0.01\ntau_max_s = 10000.0\nterms_per_decade = 2',
        "",
    ]
    open(out, "w").write("\n".join(text))
    print("wrote", out)


if __name__ == "__main__":
    main()
