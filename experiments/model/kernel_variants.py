#!/usr/bin/env python3
"""Two layouts of vimu-model's attention and two ways of its upsampling, timed in turn.

The measurement behind two choices in crates/vimu-model/src/net.rs (issue 20, item 3;
docs/benchmarks.md, "Fewer kernels"): `attention` with `transposed` (V^T softmax(K Q^T)
over the keys' axis) against the direct softmax(Q K^T) V, and the bottleneck's linear
upsampling as libtorch's interpolation kernel against a product with its interpolation
matrix. Both programs run the same libtorch kernels, so PyTorch times them here with the
network's shapes (batch 32, 4 heads, 50 tokens upsampled to 200 samples, widths 2C for C =
16, 32, 64), forward and backward, 2 threads.

    PYTHONPATH=<a PyTorch 2.13 install> python3 experiments/model/kernel_variants.py [REPS]

prints per width the median and the minimum over REPS (default 15) rounds of 60 calls, the
variants of a round run one after the other.
"""

import math
import statistics
import sys
import time

import torch
import torch.nn.functional as F


def timed(variants, reps, calls=60):
    for f in variants.values():
        for _ in range(20):
            f()
    res = {k: [] for k in variants}
    for _ in range(reps):
        for name, f in variants.items():
            start = time.perf_counter()
            for _ in range(calls):
                f()
            res[name].append((time.perf_counter() - start) / calls * 1e3)
    return {k: (statistics.median(v), min(v)) for k, v in res.items()}


def attention_variants(c):
    b, n, d, h = 32, 50, 2 * c, 4
    hd = d // h
    qkv0 = torch.randn(b, n, 3 * d, requires_grad=True)
    gy = torch.randn(b, n, d)

    def heads():
        qkv = qkv0.view(b, n, 3, h, hd).permute(2, 0, 3, 1, 4)
        return qkv[0], qkv[1], qkv[2]

    def direct():
        q, k, v = heads()
        att = torch.softmax(q @ k.transpose(-2, -1) / math.sqrt(hd), -1)
        (att @ v).permute(0, 2, 1, 3).reshape(b, n, d).backward(gy)

    def transposed():
        q, k, v = heads()
        att_t = torch.softmax(k @ q.transpose(-2, -1) / math.sqrt(hd), -2)
        (v.transpose(-2, -1) @ att_t).permute(0, 3, 1, 2).reshape(b, n, d).backward(gy)

    return {"attention direct": direct, "attention transposed": transposed}


def upsample_variants(c):
    b, d, n, length = 32, 2 * c, 50, 200
    z = torch.randn(b, d, n, requires_grad=True)
    g = torch.randn(b, d, length)
    src = ((torch.arange(length, dtype=torch.float32) + 0.5) * (n / length) - 0.5).clamp(min=0)
    i0 = src.floor().long().clamp(max=n - 1)
    i1 = (i0 + 1).clamp(max=n - 1)
    w1 = src - i0
    m = torch.zeros(n, length)
    cols = torch.arange(length)
    m.index_put_((i0, cols), 1 - w1, accumulate=True)
    m.index_put_((i1, cols), w1, accumulate=True)
    want = F.interpolate(z, size=length, mode="linear", align_corners=False)
    assert (z @ m - want).abs().max().item() < 1e-5

    def kernel():
        F.interpolate(z, size=length, mode="linear", align_corners=False).backward(g)

    def product():
        (z @ m).backward(g)

    return {"upsample kernel": kernel, "upsample product": product}


def main():
    reps = int(sys.argv[1]) if len(sys.argv) > 1 else 15
    torch.set_num_threads(2)
    torch.manual_seed(0)
    for c in (16, 32, 64):
        for variants in (attention_variants(c), upsample_variants(c)):
            cells = [f"{k} {med:.3f} / {mn:.3f}" for k, (med, mn) in timed(variants, reps).items()]
            print(f"C = {c}, ms median / min: " + ", ".join(cells))


if __name__ == "__main__":
    main()
