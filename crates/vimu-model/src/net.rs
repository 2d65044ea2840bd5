//! The network of Section III-C-1: a 1-D U-Net with a Transformer bottleneck.
//!
//! ```text
//! [x_t ; c]  (B, 12, L)
//!   enc1  conv k, 12 → C,   stride 1, + emb, BN, ReLU      (B, C,  L)     ── skip ──┐
//!   enc2  conv k, C → 2C,   stride 2, + emb, BN, ReLU      (B, 2C, L/2)             │
//!   enc3  conv k, 2C → 2C,  stride 2, + emb, BN, ReLU      (B, 2C, L/4)             │
//!   bottleneck: `depth` pre-LN Transformer blocks on 2C (MHA, LN, GELU FFN, sinusoidal positions)
//!   upsample ×4 (linear interpolation) to L, concat with enc1 → 1×1 conv 3C → 2C  ◄──┘
//!   dec1  conv k, 2C → 2C, BN, ReLU;  dec2  conv k, 2C → C, BN, ReLU;  dec3  conv k, C → 6
//!   + input skip: 1×1 conv of [x_t ; c], 12 → 6, added to the output
//! ```
//!
//! The input skip is not in the paper: the maps this network must learn are close to linear
//! in its input (ε̂ ≈ x_t at high noise, x̂_0 ≈ c for the deterministic baseline), and through
//! the BN-ReLU stack a small model learned ε̂ ≈ x_t so slowly that it under-predicted the
//! noise at high t and sampling diverged; with the linear path that part is learned at once
//! and the U-Net learns the correction.
//!
//! Step embedding: sinusoidal of width C, MLP (Linear C→2C, GELU, Linear 2C→2C), projected
//! per block to its width and added to its features before BN: in the encoder as the paper
//! says, and also in dec1 and dec2, because the ε̂ the decoder outputs scales with the step
//! (ε = (x_t − √ᾱ x₀)/√(1−ᾱ)) and the decoder would otherwise learn the step only from
//! its input features.
//!
//! The skip resolves the resolution mismatch between enc1 (length L) and the bottleneck
//! (length L/4) by interpolating the bottleneck output up to L, not by pooling enc1 down:
//! ε is white at the sample rate, so predicting it needs the full-resolution path, and the
//! decoder then works at full resolution on the fused features.

use rand::{Rng, SeedableRng};
use tch::nn::{self, Init, Module, ModuleT};
use tch::{Kind, Tensor};

use crate::config::NetConfig;

// Layers are created with constant weights and then filled by [`init_weights`] from a
// seeded ChaCha8 generator: libtorch's own generator is global to the process, so parallel
// runs (tests, or a library user's threads) would interleave their draws.
fn lin_cfg() -> nn::LinearConfig {
    nn::LinearConfig {
        ws_init: Init::Const(0.0),
        bs_init: Some(Init::Const(0.0)),
        bias: true,
    }
}

fn conv_cfg() -> nn::ConvConfig {
    nn::ConvConfig {
        ws_init: Init::Const(0.0),
        bs_init: Init::Const(0.0),
        ..Default::default()
    }
}

/// Fills every weight matrix/kernel and its bias with U(−1/√fan_in, 1/√fan_in) (libtorch's
/// default for linear and convolution layers) from `seed`, in variable-name order; norm
/// gains and offsets keep their constant initial values.
pub fn init_weights(vs: &nn::VarStore, seed: u64) {
    let vars: std::collections::BTreeMap<String, Tensor> = vs.variables().into_iter().collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x1417_0000_0000_0001);
    let fan_in = |w: &Tensor| {
        let s = w.size();
        (s.iter().skip(1).product::<i64>()).max(1) as f64
    };
    tch::no_grad(|| {
        for (name, t) in &vars {
            let weight = if let Some(prefix) = name.strip_suffix("bias") {
                vars.get(&format!("{prefix}weight")).filter(|w| w.dim() >= 2)
            } else if name.ends_with("weight") && t.dim() >= 2 {
                Some(t)
            } else {
                None
            };
            let Some(w) = weight else { continue };
            let b = 1.0 / fan_in(w).sqrt();
            let v: Vec<f32> = (0..t.numel()).map(|_| rng.random_range(-b..b) as f32).collect();
            let mut t = t.shallow_clone();
            t.copy_(&Tensor::from_slice(&v).view(t.size().as_slice()));
        }
    });
}

/// Sinusoidal embedding of width `dim` of positions or steps `t` (any float shape [N]).
pub fn sinusoidal(t: &Tensor, dim: i64) -> Tensor {
    let half = dim / 2;
    let freqs = (Tensor::arange(half, (Kind::Float, t.device())) * (-(10000f64.ln()) / half as f64)).exp();
    let args = t.to_kind(Kind::Float).unsqueeze(-1) * freqs.unsqueeze(0);
    Tensor::cat(&[args.sin(), args.cos()], -1)
}

#[derive(Debug)]
struct ConvBlock {
    conv: nn::Conv1D,
    bn: nn::BatchNorm,
    emb: nn::Linear,
}

impl ConvBlock {
    fn new(p: nn::Path, cin: i64, cout: i64, k: i64, stride: i64, emb_dim: i64) -> Self {
        let cfg = nn::ConvConfig {
            stride,
            padding: k / 2,
            ..conv_cfg()
        };
        ConvBlock {
            conv: nn::conv1d(&p / "conv", cin, cout, k, cfg),
            bn: nn::batch_norm1d(
                &p / "bn",
                cout,
                nn::BatchNormConfig {
                    // tch's default draws the gains from U(0, 1) with the global generator.
                    ws_init: Init::Const(1.0),
                    ..Default::default()
                },
            ),
            emb: nn::linear(&p / "emb", emb_dim, cout, lin_cfg()),
        }
    }

    /// `emb`: this block's projection of the step embedding, (B, cout).
    fn forward(&self, x: &Tensor, emb: &Tensor, train: bool) -> Tensor {
        // Not `+=`: that is an in-place add_ on a tensor autograd still needs.
        let h = self.conv.forward(x) + emb.unsqueeze(-1);
        // In place: batch norm's backward reads its input and statistics, not its output.
        self.bn.forward_t(&h, train).relu_()
    }
}

/// The step embedding projected to every block's width by one matrix product: the blocks'
/// own `emb` layers (their checkpoint names) concatenated, the product split back into one
/// view per block. Five small products and their backward passes become one each.
fn project_steps(blocks: [&ConvBlock; 5], emb: &Tensor) -> Vec<Tensor> {
    let ws: Vec<&Tensor> = blocks.iter().map(|b| &b.emb.ws).collect();
    // lin_cfg() gives every projection a bias.
    let bs: Vec<&Tensor> = blocks.iter().filter_map(|b| b.emb.bs.as_ref()).collect();
    let widths: Vec<i64> = ws.iter().map(|w| w.size()[0]).collect();
    Tensor::cat(&bs, 0)
        .addmm(emb, &Tensor::cat(&ws, 0).tr())
        .split_with_sizes(widths.as_slice(), 1)
}

/// The matrix of linear interpolation from `n` to `len` samples, (n, len), as libtorch's
/// `upsample_linear1d` without corner alignment computes it (single precision, the source
/// coordinate clamped at 0): upsampling is then one matrix product forward and one backward,
/// where the interpolation kernel's own backward pass cost more than the products.
fn interpolation_matrix(n: i64, len: i64) -> Vec<f32> {
    let (n_us, len_us) = (n as usize, len as usize);
    let mut m = vec![0f32; n_us * len_us];
    let scale = n as f32 / len as f32;
    for i in 0..len_us {
        let src = (scale * (i as f32 + 0.5) - 0.5).max(0.0);
        let i0 = (src as usize).min(n_us - 1);
        let i1 = (i0 + 1).min(n_us - 1);
        let l1 = src - i0 as f32;
        m[i0 * len_us + i] += 1.0 - l1;
        m[i1 * len_us + i] += l1;
    }
    m
}

/// Constants of a forward pass that depend only on the window length: the bottleneck's
/// positions and the upsampling matrix, made once per length and device.
#[derive(Debug)]
struct LengthConstants {
    len: i64,
    device: tch::Device,
    positions: Tensor,
    upsample: Tensor,
}

#[derive(Debug)]
struct TransformerBlock {
    ln1: nn::LayerNorm,
    qkv: nn::Linear,
    out: nn::Linear,
    ln2: nn::LayerNorm,
    ff1: nn::Linear,
    ff2: nn::Linear,
    heads: i64,
}

impl TransformerBlock {
    fn new(p: nn::Path, d: i64, heads: i64) -> Self {
        TransformerBlock {
            ln1: nn::layer_norm(&p / "ln1", vec![d], Default::default()),
            qkv: nn::linear(&p / "qkv", d, 3 * d, lin_cfg()),
            out: nn::linear(&p / "out", d, d, lin_cfg()),
            ln2: nn::layer_norm(&p / "ln2", vec![d], Default::default()),
            ff1: nn::linear(&p / "ff1", d, 4 * d, lin_cfg()),
            ff2: nn::linear(&p / "ff2", 4 * d, d, lin_cfg()),
            heads,
        }
    }

    /// x: (B, N, D).
    fn forward(&self, x: &Tensor) -> Tensor {
        let (b, n, d) = x.size3().unwrap_or((0, 0, 0));
        let hd = d / self.heads;
        let qkv = self
            .qkv
            .forward(&self.ln1.forward(x))
            .view([b, n, 3, self.heads, hd])
            .permute([2, 0, 3, 1, 4]);
        let y = attention(&qkv.get(0), &qkv.get(1), &qkv.get(2), hd <= 8).reshape([b, n, d]);
        let x = x + self.out.forward(&y);
        let f = self
            .ff2
            .forward(&self.ff1.forward(&self.ln2.forward(&x)).gelu("none"));
        x + f
    }
}

/// Scaled dot-product attention of (B, heads, N, hd) queries, keys and values, as (B, N,
/// heads, hd). `transposed` computes the same product as Vᵀ·softmax(K·Qᵀ) over the keys'
/// axis: with heads 8 wide that runs the value product with N output columns instead of 8
/// and the softmax across contiguous rows: the attention's forward and backward took 2-21 %
/// less time on 2 CPU threads (medians and minima of two runs); from 16 wide the direct form
/// was as fast or faster (docs/benchmarks.md, "Fewer kernels").
fn attention(q: &Tensor, k: &Tensor, v: &Tensor, transposed: bool) -> Tensor {
    let scale = (q.size()[3] as f64).sqrt();
    if transposed {
        let att_t = (k.matmul(&q.transpose(-2, -1)) / scale).softmax(-2, Kind::Float);
        v.transpose(-2, -1).matmul(&att_t).permute([0, 3, 1, 2])
    } else {
        let att = (q.matmul(&k.transpose(-2, -1)) / scale).softmax(-1, Kind::Float);
        att.matmul(v).permute([0, 2, 1, 3])
    }
}

/// ε_θ(x_t, t, c) (or, for the deterministic baseline, x̂_0(c) with x_t = 0, t = 0).
#[derive(Debug)]
pub struct UNet {
    c: i64,
    emb1: nn::Linear,
    emb2: nn::Linear,
    enc1: ConvBlock,
    enc2: ConvBlock,
    enc3: ConvBlock,
    blocks: Vec<TransformerBlock>,
    fuse: nn::Conv1D,
    dec1: ConvBlock,
    dec2: ConvBlock,
    dec3: nn::Conv1D,
    inskip: nn::Conv1D,
    constants: std::sync::Mutex<Option<LengthConstants>>,
}

impl UNet {
    pub fn new(p: &nn::Path, cfg: &NetConfig) -> Self {
        let c = cfg.channels;
        let k = cfg.kernel;
        let e = 2 * c;
        let blocks = (0..cfg.depth)
            .map(|i| TransformerBlock::new(p / "bottleneck" / i, 2 * c, cfg.heads))
            .collect();
        UNet {
            c,
            emb1: nn::linear(p / "emb1", c, e, lin_cfg()),
            emb2: nn::linear(p / "emb2", e, e, lin_cfg()),
            enc1: ConvBlock::new(p / "enc1", 12, c, k, 1, e),
            enc2: ConvBlock::new(p / "enc2", c, 2 * c, k, 2, e),
            enc3: ConvBlock::new(p / "enc3", 2 * c, 2 * c, k, 2, e),
            blocks,
            fuse: nn::conv1d(p / "fuse", 3 * c, 2 * c, 1, conv_cfg()),
            dec1: ConvBlock::new(p / "dec1", 2 * c, 2 * c, k, 1, e),
            dec2: ConvBlock::new(p / "dec2", 2 * c, c, k, 1, e),
            inskip: nn::conv1d(p / "inskip", 12, 6, 1, conv_cfg()),
            dec3: nn::conv1d(
                p / "dec3",
                c,
                6,
                k,
                nn::ConvConfig {
                    padding: k / 2,
                    ..conv_cfg()
                },
            ),
            constants: std::sync::Mutex::new(None),
        }
    }

    /// The positions of `n` bottleneck tokens and the upsampling matrix for windows of `len`
    /// samples (shallow copies of the cached tensors).
    fn constants(&self, len: i64, n: i64, device: tch::Device) -> (Tensor, Tensor) {
        let mut cached = self.constants.lock().unwrap_or_else(|e| e.into_inner());
        let fresh = |c: &&LengthConstants| c.len == len && c.device == device && c.positions.size()[0] == n;
        if cached.as_ref().filter(fresh).is_none() {
            *cached = Some(LengthConstants {
                len,
                device,
                positions: sinusoidal(&Tensor::arange(n, (Kind::Float, device)), 2 * self.c),
                upsample: Tensor::from_slice(&interpolation_matrix(n, len))
                    .view([n, len])
                    .to_device(device),
            });
        }
        let c = cached.as_ref().expect("filled above");
        (c.positions.shallow_clone(), c.upsample.shallow_clone())
    }

    /// x_t, c: (B, 6, L) normalized; t: (B) int64 step indices. Returns (B, 6, L).
    pub fn forward(&self, x_t: &Tensor, t: &Tensor, cond: &Tensor, train: bool) -> Tensor {
        let len = x_t.size()[2];
        let emb = self
            .emb2
            .forward(&self.emb1.forward(&sinusoidal(t, self.c)).gelu("none"));
        let p = project_steps([&self.enc1, &self.enc2, &self.enc3, &self.dec1, &self.dec2], &emb);
        let input = Tensor::cat(&[x_t, cond], 1);
        let h1 = self.enc1.forward(&input, &p[0], train);
        let h2 = self.enc2.forward(&h1, &p[1], train);
        let h3 = self.enc3.forward(&h2, &p[2], train);
        // (B, 2C, N) → (B, N, 2C) tokens with sinusoidal positions.
        let mut z = h3.transpose(1, 2);
        let (positions, upsample) = self.constants(len, z.size()[1], z.device());
        // Not `+=`: z is a view of enc3's ReLU output, which autograd still needs.
        z = &z + positions.unsqueeze(0);
        for b in &self.blocks {
            z = b.forward(&z);
        }
        let z = z.transpose(1, 2).matmul(&upsample);
        let f = self.fuse.forward(&Tensor::cat(&[h1, z], 1));
        let d = self
            .dec2
            .forward(&self.dec1.forward(&f, &p[3], train), &p[4], train);
        self.dec3.forward(&d) + self.inskip.forward(&input)
    }
}

/// Number of trainable parameters in a var store.
pub fn parameter_count(vs: &nn::VarStore) -> i64 {
    vs.trainable_variables().iter().map(|t| t.numel() as i64).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::Device;

    /// C = 8, 2 heads, kernel 3, initialized from `seed`.
    fn small_net(depth: i64, seed: u64) -> (nn::VarStore, UNet) {
        let vs = nn::VarStore::new(Device::Cpu);
        let cfg = NetConfig {
            predicts: Default::default(),
            channels: 8,
            heads: 2,
            depth,
            kernel: 3,
        };
        let net = UNet::new(&vs.root(), &cfg);
        init_weights(&vs, seed);
        (vs, net)
    }

    #[test]
    fn shapes_round_trip_for_odd_and_even_lengths() {
        let (vs, net) = small_net(2, 0);
        for len in [32i64, 50, 37] {
            let x = (Tensor::arange(3 * 6 * len, (Kind::Float, Device::Cpu)) * 0.37)
                .sin()
                .view([3, 6, len]);
            let t = Tensor::from_slice(&[0i64, 5, 999]);
            let y = net.forward(&x, &t, &x, true);
            assert_eq!(y.size(), vec![3, 6, len]);
        }
        // enc1 (12·8·3+8) + its emb (16·8+8) + BN(2·8) ... counted independently:
        let c = 8i64;
        let k = 3i64;
        let conv = |ci: i64, co: i64, k: i64| ci * co * k + co;
        let lin = |i: i64, o: i64| i * o + o;
        let d = 2 * c;
        let expected = lin(c, d)
            + lin(d, d)
            + conv(12, c, k)
            + lin(d, c)
            + 2 * c
            + conv(c, 2 * c, k)
            + lin(d, 2 * c)
            + 4 * c
            + conv(2 * c, 2 * c, k)
            + lin(d, 2 * c)
            + 4 * c
            + 2 * (2 * d + lin(d, 3 * d) + lin(d, d) + 2 * d + lin(d, 4 * d) + lin(4 * d, d))
            + conv(3 * c, 2 * c, 1)
            + conv(2 * c, 2 * c, k)
            + lin(d, 2 * c)
            + 4 * c
            + conv(2 * c, c, k)
            + lin(d, c)
            + 2 * c
            + conv(c, 6, k)
            + conv(12, 6, 1);
        assert_eq!(parameter_count(&vs), expected);
    }

    #[test]
    fn every_block_with_a_step_projection_uses_it() {
        // dec1/dec2 once ignored the step embedding, leaving their projections untrained.
        let (vs, net) = small_net(1, 1);
        let x = (Tensor::arange(2 * 6 * 16, (Kind::Float, Device::Cpu)) * 0.37)
            .sin()
            .view([2, 6, 16]);
        let c = (&x * 1.3).cos();
        let t = Tensor::from_slice(&[3i64, 70]);
        net.forward(&x, &t, &c, true).square().sum(Kind::Float).backward();
        let vars = vs.variables();
        for blk in ["enc1", "enc2", "enc3", "dec1", "dec2"] {
            let g = vars[&format!("{blk}.emb.weight")].grad();
            assert!(g.defined(), "{blk}: the step embedding gets no gradient");
            let n = g.abs().sum(Kind::Float).double_value(&[]);
            assert!(n > 1e-6, "{blk}: step-embedding gradient {n}");
        }
    }

    #[test]
    fn init_is_seeded_and_scaled_by_fan_in() {
        let cfg = NetConfig::default();
        let a = nn::VarStore::new(Device::Cpu);
        let _n = UNet::new(&a.root(), &cfg);
        init_weights(&a, 5);
        let b = nn::VarStore::new(Device::Cpu);
        let _m = UNet::new(&b.root(), &cfg);
        init_weights(&b, 5);
        let (va, vb) = (a.variables(), b.variables());
        for (k, t) in &va {
            assert!(t.equal(&vb[k]), "{k}");
        }
        // enc2 kernel: fan-in C·k = 32·5; uniform on ±1/√160 has max near the bound.
        let w = &va["enc2.conv.weight"];
        let bound = 1.0 / 160f64.sqrt();
        let mx = w.abs().max().double_value(&[]);
        assert!(mx <= bound && mx > 0.95 * bound, "{mx} vs {bound}");
        assert_eq!(va["enc2.bn.weight"].min().double_value(&[]), 1.0);
    }

    #[test]
    fn the_upsampling_product_is_libtorchs_linear_interpolation() {
        // Odd and even lengths, one token, and no change of length.
        for (n, len) in [(50i64, 200i64), (13, 50), (25, 99), (1, 4), (7, 7)] {
            let z = (Tensor::arange(2 * 3 * n, (Kind::Float, Device::Cpu)) * 0.71)
                .sin()
                .view([2, 3, n]);
            let m = Tensor::from_slice(&interpolation_matrix(n, len)).view([n, len]);
            let want = z.upsample_linear1d([len], false, None::<f64>);
            let err = (z.matmul(&m) - want).abs().max().double_value(&[]);
            assert!(err < 1e-6, "{n} -> {len}: {err}");
        }
    }

    #[test]
    fn one_product_gives_every_blocks_step_projection() {
        let (_vs, net) = small_net(1, 2);
        let emb = (Tensor::arange(3 * 16, (Kind::Float, Device::Cpu)) * 0.37)
            .cos()
            .view([3, 16]);
        let blocks = [&net.enc1, &net.enc2, &net.enc3, &net.dec1, &net.dec2];
        let p = project_steps(blocks, &emb);
        assert_eq!(p.len(), 5);
        for (b, got) in blocks.iter().zip(&p) {
            let want = b.emb.forward(&emb);
            assert_eq!(got.size(), want.size());
            let err = (got - want).abs().max().double_value(&[]);
            assert!(err < 1e-6, "{err}");
        }
    }

    #[test]
    fn both_attention_layouts_compute_the_same_product() {
        for hd in [8i64, 16] {
            let qkv = (Tensor::arange(3 * 2 * 3 * 7 * hd, (Kind::Float, Device::Cpu)) * 0.13)
                .sin()
                .view([3, 2, 3, 7, hd]);
            let (q, k, v) = (qkv.get(0), qkv.get(1), qkv.get(2));
            let a = attention(&q, &k, &v, false);
            let b = attention(&q, &k, &v, true);
            assert_eq!(a.size(), vec![2, 7, 3, hd]);
            let err = (&a - &b).abs().max().double_value(&[]);
            assert!(err < 1e-6, "{hd}: {err}");
            // Against the definition, one query of one head: Σ_j softmax_j(q·k_j/√hd) v_j.
            let (q0, k0, v0) = (q.get(1).get(2).get(4), k.get(1).get(2), v.get(1).get(2));
            let w = (k0.matmul(&q0) / (hd as f64).sqrt()).softmax(0, Kind::Float);
            let want = w.unsqueeze(0).matmul(&v0).squeeze();
            let err = (a.get(1).get(4).get(2) - want).abs().max().double_value(&[]);
            assert!(err < 1e-6, "{hd}: {err}");
        }
    }

    #[test]
    fn sinusoidal_embedding_values() {
        let e = sinusoidal(&Tensor::from_slice(&[0.0f32, 1.0]), 4);
        let v: Vec<f32> = Vec::try_from(e.flatten(0, -1)).unwrap();
        // freqs 1 and 1e-2: [sin 0, sin 0, cos 0, cos 0], [sin 1, sin .01, cos 1, cos .01]
        let want = [
            0.0,
            0.0,
            1.0,
            1.0,
            1f32.sin(),
            0.01f32.sin(),
            1f32.cos(),
            0.01f32.cos(),
        ];
        for (a, b) in v.iter().zip(want) {
            assert!((a - b).abs() < 1e-6);
        }
    }
}
