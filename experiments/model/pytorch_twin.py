#!/usr/bin/env python3
"""vimu's network and training step in PyTorch, for issue 20's side-by-side (item 3).

The network is vimu-model's `UNet` (crates/vimu-model/src/net.rs) layer for layer: step
embedding MLP, three strided conv blocks with the embedding added before BatchNorm, pre-LN
Transformer blocks on 2C channels with sinusoidal positions, linear upsampling, a 1x1 fuse
convolution, two conv blocks with the embedding, the output convolution and the 1x1 input
skip. Its parameter count is checked against vimu's (`vimu-ml bench` prints it). The step is
vimu's (crates/vimu-model/src/train.rs, `Trainer::epoch` and `batch_loss`, with the
default configuration's settings as `vimu-ml bench` runs them: x0-prediction on the residual
target, the random initial bias offset, an axis-wise noise schedule, physics losses off as in
the first epochs): index the batch, offset the bias, draw t and the noise, the forward pass,
the MSE loss, backward, global gradient-norm clip at 1.0, AdamW (PyTorch's fused CPU
implementation, weight decay on matrices and kernels only as vimu's), the EMA update (one
`_foreach` call), and the loss read back to the host. `--unfused` loops over the parameters
for the optimizer, the clip and the EMA instead, as vimu does. The data are random tensors of the bench's shape (640 windows of
6 x 200): the step's cost does not depend on their values.

    PYTHONPATH=... python3 experiments/model/pytorch_twin.py [--channels 16,32,64]

prints, per width, the parameter count and the windows per second of each epoch (the first
includes warm-up), as `vimu-ml bench` does. Needs PyTorch (not a dependency of vimu: see
docs/benchmarks.md for how it was made importable on the CPU-only VM).
"""

import argparse
import json
import math
import time

import torch
import torch.nn as nn
import torch.nn.functional as F


def sinusoidal(t, dim):
    half = dim // 2
    freqs = torch.exp(torch.arange(half, dtype=torch.float32) * (-math.log(10000.0) / half))
    args = t.float().unsqueeze(-1) * freqs.unsqueeze(0)
    return torch.cat([args.sin(), args.cos()], -1)


class ConvBlock(nn.Module):
    def __init__(self, cin, cout, k, stride, emb_dim):
        super().__init__()
        self.conv = nn.Conv1d(cin, cout, k, stride=stride, padding=k // 2)
        self.bn = nn.BatchNorm1d(cout)
        self.emb = nn.Linear(emb_dim, cout) if emb_dim else None

    def forward(self, x, emb):
        h = self.conv(x)
        if self.emb is not None:
            h = h + self.emb(emb).unsqueeze(-1)
        return F.relu(self.bn(h))


class TransformerBlock(nn.Module):
    def __init__(self, d, heads):
        super().__init__()
        self.ln1 = nn.LayerNorm(d)
        self.qkv = nn.Linear(d, 3 * d)
        self.out = nn.Linear(d, d)
        self.ln2 = nn.LayerNorm(d)
        self.ff1 = nn.Linear(d, 4 * d)
        self.ff2 = nn.Linear(4 * d, d)
        self.heads = heads

    def forward(self, x):
        b, n, d = x.shape
        hd = d // self.heads
        qkv = self.qkv(self.ln1(x)).view(b, n, 3, self.heads, hd).permute(2, 0, 3, 1, 4)
        q, k, v = qkv[0], qkv[1], qkv[2]
        att = torch.softmax(q @ k.transpose(-2, -1) / math.sqrt(hd), -1)
        y = (att @ v).permute(0, 2, 1, 3).reshape(b, n, d)
        x = x + self.out(y)
        return x + self.ff2(F.gelu(self.ff1(self.ln2(x))))


class UNet(nn.Module):
    def __init__(self, c, heads=4, depth=1, k=5):
        super().__init__()
        e = 2 * c
        self.c = c
        self.emb1 = nn.Linear(c, e)
        self.emb2 = nn.Linear(e, e)
        self.enc1 = ConvBlock(12, c, k, 1, e)
        self.enc2 = ConvBlock(c, 2 * c, k, 2, e)
        self.enc3 = ConvBlock(2 * c, 2 * c, k, 2, e)
        self.blocks = nn.ModuleList([TransformerBlock(2 * c, heads) for _ in range(depth)])
        self.fuse = nn.Conv1d(3 * c, 2 * c, 1)
        self.dec1 = ConvBlock(2 * c, 2 * c, k, 1, e)
        self.dec2 = ConvBlock(2 * c, c, k, 1, e)
        self.inskip = nn.Conv1d(12, 6, 1)
        self.dec3 = nn.Conv1d(c, 6, k, padding=k // 2)

    def forward(self, x_t, t, cond):
        length = x_t.shape[2]
        emb = self.emb2(F.gelu(self.emb1(sinusoidal(t, self.c))))
        inp = torch.cat([x_t, cond], 1)
        h1 = self.enc1(inp, emb)
        h2 = self.enc2(h1, emb)
        h3 = self.enc3(h2, emb)
        z = h3.transpose(1, 2)
        z = z + sinusoidal(torch.arange(z.shape[1]), 2 * self.c).unsqueeze(0)
        for b in self.blocks:
            z = b(z)
        z = F.interpolate(z.transpose(1, 2), size=length, mode="linear", align_corners=False)
        f = self.fuse(torch.cat([h1, z], 1))
        d = self.dec2(self.dec1(f, emb), emb)
        return self.dec3(d) + self.inskip(inp)


def train_bench(c, epochs, windows, batch, seed, unfused=False):
    torch.manual_seed(seed)
    net = UNet(c)
    ema = UNet(c)
    ema.load_state_dict(net.state_dict())
    params = sum(p.numel() for p in net.parameters() if p.requires_grad)
    decay = [p for p in net.parameters() if p.dim() >= 2]
    other = [p for p in net.parameters() if p.dim() < 2]
    opt = torch.optim.AdamW(
        [{"params": decay, "weight_decay": 1e-4}, {"params": other, "weight_decay": 0.0}],
        lr=2e-3,
        **({"foreach": False} if unfused else {"fused": True}),
    )
    length, steps = 200, 1000
    cond_all = torch.randn(windows, 6, length)
    target_all = torch.randn(windows, 6, length)
    betas = torch.linspace(1e-4, 0.02, steps, dtype=torch.float64)
    # Axis-wise: each axis its own schedule (here the same numbers, the same cost).
    ab = torch.cumprod(1.0 - betas, 0).float().unsqueeze(1).repeat(1, 6)
    b0_cond = torch.full((1, 6, 1), 0.5)
    b0_res = torch.full((1, 6, 1), 0.3)
    total_steps = epochs * math.ceil(windows / batch)
    ema_params = list(ema.parameters())
    net_params = list(net.parameters())
    step, rows = 0, []
    for epoch in range(1, epochs + 1):
        order = torch.randperm(windows)
        start = time.perf_counter()
        for i in range(0, windows, batch):
            idx = order[i : i + batch]
            b = idx.numel()
            cond = cond_all.index_select(0, idx)
            x0 = target_all.index_select(0, idx)
            z = torch.randn(b, 6, 1)
            cond = cond + z * b0_cond
            x0 = x0 - z * b0_res
            t = torch.randint(0, steps, (b,))
            eps = torch.randn(b, 6, length)
            a = ab.index_select(0, t).unsqueeze(-1)
            x_t = a.sqrt() * x0 + (1.0 - a).sqrt() * eps
            pred = net(x_t, t, cond)
            loss = F.mse_loss(pred, x0)
            opt.zero_grad(set_to_none=False)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(net_params, 1.0, foreach=not unfused)
            # vimu's schedule: linear warm-up over 100 steps, cosine to 5 % after.
            if step < 100:
                lr = 2e-3 * (step + 1) / 100
            else:
                q = (step - 100) / max(1, total_steps - 100)
                lr = 2e-3 * (0.05 + 0.95 * 0.5 * (1 + math.cos(math.pi * min(q, 1.0))))
            for g in opt.param_groups:
                g["lr"] = lr
            opt.step()
            d = min(0.999, (1.0 + step) / (10.0 + step))
            with torch.no_grad():
                if unfused:
                    for e, p in zip(ema_params, net_params):
                        e.mul_(d).add_(p * (1.0 - d))
                else:
                    torch._foreach_mul_(ema_params, d)
                    torch._foreach_add_(ema_params, net_params, alpha=1.0 - d)
            step += 1
            if not math.isfinite(loss.item()):
                raise SystemExit(f"loss became {loss.item()}")
        rows.append({"channels": c, "parameters": params, "batch": batch, "epoch": epoch,
                     "windows_per_s": windows / (time.perf_counter() - start)})
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--channels", default="16,32,64")
    ap.add_argument("--epochs", type=int, default=2)
    ap.add_argument("--windows", type=int, default=640)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--unfused", action="store_true",
                    help="a loop over the parameters for AdamW, the clip and the EMA, as vimu's")
    ap.add_argument("--json")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    out = {"torch": torch.__version__, "threads": a.threads, "train": []}
    for c in [int(x) for x in a.channels.split(",")]:
        for r in train_bench(c, a.epochs, a.windows, a.batch, seed=7, unfused=a.unfused):
            print(f"train C = {c} ({r['parameters']} parameters, batch {a.batch}), "
                  f"epoch {r['epoch']}: {r['windows_per_s']:.1f} windows/s")
            out["train"].append(r)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=2)


if __name__ == "__main__":
    main()
