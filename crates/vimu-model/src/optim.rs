//! AdamW with decoupled weight decay, global gradient-norm clipping, warm-up + cosine learning
//! rate and an EMA of the weights, written out here (rather than tch's optimizer) so that the
//! optimizer state can be checkpointed and a resumed run continues bit for bit.

use std::collections::BTreeMap;
use std::path::Path;

use tch::{Kind, Tensor, nn::VarStore};

use crate::error::{ModelError, Result};

/// All variables (weights and batch-norm running statistics) by name.
pub fn all_vars(vs: &VarStore) -> BTreeMap<String, Tensor> {
    vs.variables().into_iter().collect()
}

/// Learning rate at optimizer step `step` (0-based) of `total`.
pub fn lr_at(step: u64, total: u64, peak: f64, warmup: u64, min_frac: f64) -> f64 {
    if step < warmup {
        return peak * (step + 1) as f64 / warmup as f64;
    }
    let span = total.saturating_sub(warmup).max(1) as f64;
    let p = ((step - warmup) as f64 / span).min(1.0);
    peak * (min_frac + (1.0 - min_frac) * 0.5 * (1.0 + (std::f64::consts::PI * p).cos()))
}

/// A var store's variables moved into one buffer per kind of use, so that the optimizer,
/// the clipping, the zeroing and the EMA are a few operations on long vectors instead of a
/// few per variable: at the quick preset's width (52 tensors, 37,364 weights) those per-variable
/// operations cost as much as a tenth of a training step (docs/benchmarks.md).
///
/// Every variable keeps its tensor (and its name in the var store and the checkpoints); its
/// storage becomes a slice of `data`, and a trainable variable's gradient a slice of `grad`,
/// where backward accumulates in place. The layout is the variables by name: trainable
/// matrices and kernels (rank ≥ 2, which take weight decay) first, the other trainable ones
/// next, then the floating-point buffers (batch-norm running statistics), which only the EMA
/// touches; integer buffers stay apart.
#[derive(Debug)]
pub struct FlatVars {
    data: Tensor,
    grad: Tensor,
    n_decay: i64,
    n_train: i64,
    /// (name, offset, shape) of each floating-point variable, in layout order.
    layout: Vec<(String, i64, Vec<i64>)>,
    ints: Vec<(String, Tensor)>,
}

impl FlatVars {
    /// Moves the variables of `vs` (with their current values) into the buffers. Call it
    /// before the first backward: a gradient that exists already is carried over.
    pub fn new(vs: &VarStore) -> Result<Self> {
        let vars = all_vars(vs);
        let rank = |t: &Tensor| {
            if !t.is_floating_point() {
                3
            } else if !t.requires_grad() {
                2
            } else if t.dim() >= 2 {
                0
            } else {
                1
            }
        };
        let mut order: Vec<(&String, &Tensor)> = vars.iter().collect();
        order.sort_by_key(|(_, t)| rank(t)); // stable: name order within each group
        let kind = order.first().map_or(Kind::Float, |(_, t)| t.kind());
        let device = vs.device();
        let (mut layout, mut ints) = (Vec::new(), Vec::new());
        let (mut total, mut n_decay, mut n_train) = (0i64, 0i64, 0i64);
        for (name, t) in &order {
            match rank(t) {
                3 => {
                    ints.push(((*name).clone(), t.shallow_clone()));
                    continue;
                }
                _ if t.kind() != kind => {
                    return Err(ModelError::Config(format!(
                        "variable {name} is {:?}, the others {kind:?}: one buffer holds one kind",
                        t.kind()
                    )));
                }
                r => {
                    layout.push(((*name).clone(), total, t.size()));
                    total += t.numel() as i64;
                    if r == 0 {
                        n_decay = total;
                    }
                    if r <= 1 {
                        n_train = total;
                    }
                }
            }
        }
        let flat = FlatVars {
            data: Tensor::zeros([total], (kind, device)),
            grad: Tensor::zeros([n_train], (kind, device)),
            n_decay,
            n_train,
            layout,
            ints,
        };
        for (name, off, shape) in &flat.layout {
            move_into(&flat.data, *off, shape, &mut vars[name].shallow_clone())?;
        }
        // Backward adds into a gradient in place once the gradient exists; a zero-weighted
        // sum makes it exist for every trainable variable, and each is then moved into `grad`.
        let touch = flat
            .trainable_layout()
            .iter()
            .map(|(name, _, _)| vars[name].sum(kind) * 0.0)
            .reduce(|a, b| a + b);
        if let Some(touch) = touch {
            touch.backward();
            for (name, off, shape) in flat.trainable_layout() {
                move_into(&flat.grad, *off, shape, &mut vars[name].grad())?;
            }
        }
        Ok(flat)
    }

    /// The (name, offset, shape) of the trainable variables: the layout's first entries.
    fn trainable_layout(&self) -> &[(String, i64, Vec<i64>)] {
        let k = self.layout.partition_point(|(_, off, _)| *off < self.n_train);
        &self.layout[..k]
    }

    /// Number of trainable weights.
    pub fn trainable_count(&self) -> i64 {
        self.n_train
    }

    /// The trainable variables' values, and their gradients.
    fn trainable(&self) -> (Tensor, &Tensor) {
        (self.data.narrow(0, 0, self.n_train), &self.grad)
    }

    pub fn zero_grad(&self) {
        let _ = self.grad.shallow_clone().zero_();
    }

    /// Scales the gradients so that their global norm is at most `max`; returns the norm
    /// before clipping.
    pub fn clip_grad_norm(&self, max: f64) -> f64 {
        tch::no_grad(|| {
            let norm = self
                .grad
                .pow_tensor_scalar(2)
                .sum(Kind::Double)
                .double_value(&[])
                .sqrt();
            if norm > max {
                let _ = self.grad.shallow_clone().g_mul_scalar_(max / (norm + 1e-12));
            }
            norm
        })
    }

    /// The names and shapes, to check that an EMA copy has the same layout.
    fn same_layout(&self, other: &FlatVars) -> bool {
        self.layout == other.layout
            && self.ints.len() == other.ints.len()
            && self.ints.iter().zip(&other.ints).all(|(a, b)| a.0 == b.0)
    }
}

/// `buf[off..]` seen as a tensor of `shape`.
fn slice_of(buf: &Tensor, off: i64, shape: &[i64]) -> Tensor {
    buf.narrow(0, off, shape.iter().product()).view(shape)
}

/// Copies `t` into `buf[off..]` and makes that slice its storage.
fn move_into(buf: &Tensor, off: i64, shape: &[i64], t: &mut Tensor) -> Result<()> {
    let slot = slice_of(buf, off, shape);
    tch::no_grad(|| slot.shallow_clone().f_copy_(t))?;
    t.set_data(&slot);
    Ok(())
}

#[derive(Debug)]
pub struct AdamW {
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    pub weight_decay: f64,
    pub step: i64,
    m: Tensor,
    v: Tensor,
    /// (name, offset, shape) of the trainable variables, for the checkpoint.
    layout: Vec<(String, i64, Vec<i64>)>,
}

impl AdamW {
    pub fn new(vars: &FlatVars, weight_decay: f64) -> Self {
        let z = || vars.grad.zeros_like().detach();
        AdamW {
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay,
            step: 0,
            m: z(),
            v: z(),
            layout: vars.trainable_layout().to_vec(),
        }
    }

    /// One AdamW update at learning rate `lr`. Decay applies to weight matrices and kernels
    /// only (tensors of rank ≥ 2), not to biases or normalization gains.
    pub fn step(&mut self, vars: &FlatVars, lr: f64) {
        self.step += 1;
        let bc1 = 1.0 - self.beta1.powi(self.step as i32);
        let bc2 = 1.0 - self.beta2.powi(self.step as i32);
        let (mut p, g) = vars.trainable();
        tch::no_grad(|| {
            let (m, v) = (&mut self.m, &mut self.v);
            let _ = m.g_mul_scalar_(self.beta1);
            let _ = m.g_add_(&(g * (1.0 - self.beta1)));
            let _ = v.g_mul_scalar_(self.beta2);
            let _ = v.g_add_(&(g.square() * (1.0 - self.beta2)));
            if self.weight_decay > 0.0 && vars.n_decay > 0 {
                let _ = p
                    .narrow(0, 0, vars.n_decay)
                    .g_mul_scalar_(1.0 - lr * self.weight_decay);
            }
            let upd = (&*m / bc1) / ((&*v / bc2).sqrt() + self.eps) * lr;
            let _ = p.g_sub_(&upd);
        });
    }

    /// The moments as one tensor per variable, named `m.<variable>` and `v.<variable>`.
    fn named_moments(&self) -> Vec<(String, Tensor)> {
        let mut out = Vec::with_capacity(2 * self.layout.len());
        for (prefix, buf) in [("m", &self.m), ("v", &self.v)] {
            for (name, off, shape) in &self.layout {
                out.push((format!("{prefix}.{name}"), slice_of(buf, *off, shape)));
            }
        }
        out
    }

    /// Writes m, v and the step count (safetensors).
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut named = self.named_moments();
        named.push(("step".into(), Tensor::from_slice(&[self.step])));
        Tensor::write_safetensors(&named, path)?;
        Ok(())
    }

    pub fn load(&mut self, path: &Path) -> Result<()> {
        let map: BTreeMap<String, Tensor> = Tensor::read_safetensors(path)?.into_iter().collect();
        let missing = |k: &str| ModelError::ckpt(path, format!("optimizer state lacks {k}"));
        tch::no_grad(|| -> Result<()> {
            for (k, mut t) in self.named_moments() {
                let src = map.get(&k).ok_or_else(|| missing(&k))?;
                t.f_copy_(src)
                    .map_err(|e| ModelError::ckpt(path, format!("{k}: {e}")))?;
            }
            Ok(())
        })?;
        self.step = map.get("step").ok_or_else(|| missing("step"))?.int64_value(&[0]);
        Ok(())
    }
}

/// ema ← d·ema + (1 − d)·p for every variable (running statistics included), with the usual
/// ramp d = min(decay, (1 + n)/(10 + n)) so that short runs are not stuck at the initial weights.
pub fn ema_update(ema: &FlatVars, src: &FlatVars, decay: f64, n: u64) {
    debug_assert!(ema.same_layout(src));
    let d = decay.min((1.0 + n as f64) / (10.0 + n as f64));
    tch::no_grad(|| {
        let mut e = ema.data.shallow_clone();
        let _ = e.g_mul_scalar_(d);
        let _ = e.g_add_(&(&src.data * (1.0 - d)));
        for ((_, e), (_, p)) in ema.ints.iter().zip(&src.ints) {
            e.shallow_clone().copy_(p);
        }
    });
}

/// Checks that `ema` is laid out as `src` (the same network), for [`ema_update`].
pub fn check_ema_layout(ema: &FlatVars, src: &FlatVars) -> Result<()> {
    if ema.same_layout(src) {
        Ok(())
    } else {
        Err(ModelError::Config(
            "the EMA network's variables differ from the network's".into(),
        ))
    }
}

/// Writes every variable of a var store, in name order, to `path` (safetensors).
pub fn save_vars(vs: &VarStore, path: &Path) -> Result<()> {
    let named: Vec<(String, Tensor)> = all_vars(vs).into_iter().collect();
    Tensor::write_safetensors(&named, path)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::{Device, nn};

    #[test]
    fn lr_schedule_warms_up_then_decays_to_the_floor() {
        assert!((lr_at(0, 1000, 1.0, 10, 0.1) - 0.1).abs() < 1e-12);
        assert!((lr_at(9, 1000, 1.0, 10, 0.1) - 1.0).abs() < 1e-12);
        assert!((lr_at(10, 1000, 1.0, 10, 0.1) - 1.0).abs() < 1e-12);
        assert!((lr_at(505, 1000, 1.0, 10, 0.1) - 0.55).abs() < 1e-12);
        assert!((lr_at(1000, 1000, 1.0, 10, 0.1) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn adamw_first_step_moves_each_weight_by_lr_against_its_gradient_sign() {
        // With bias correction, the first Adam step is lr·g/(|g| + eps) = ±lr per element.
        let vs = nn::VarStore::new(Device::Cpu);
        let w = vs.root().var_copy("w", &Tensor::from_slice(&[1.0f32, -2.0, 3.0]));
        let flat = FlatVars::new(&vs).unwrap();
        let mut opt = AdamW::new(&flat, 0.0);
        flat.zero_grad();
        let loss = (&w * Tensor::from_slice(&[2.0f32, -1.0, 0.5])).sum(Kind::Float);
        loss.backward();
        opt.step(&flat, 0.1);
        let got: Vec<f32> = Vec::try_from(&w).unwrap();
        let want = [0.9f32, -1.9, 2.9];
        for (a, b) in got.iter().zip(want) {
            assert!((a - b).abs() < 1e-6, "{got:?}");
        }
    }

    #[test]
    fn gradient_clipping_bounds_the_global_norm() {
        let vs = nn::VarStore::new(Device::Cpu);
        let w = vs.root().var_copy("w", &Tensor::from_slice(&[0.0f32, 0.0]));
        let flat = FlatVars::new(&vs).unwrap();
        (&w * Tensor::from_slice(&[3.0f32, 4.0]))
            .sum(Kind::Float)
            .backward();
        let n = flat.clip_grad_norm(1.0);
        assert!((n - 5.0).abs() < 1e-6);
        let g: Vec<f32> = Vec::try_from(w.grad()).unwrap();
        assert!((g[0] - 0.6).abs() < 1e-6 && (g[1] - 0.8).abs() < 1e-6);
    }

    fn trainable(vs: &VarStore) -> BTreeMap<String, Tensor> {
        vs.variables()
            .into_iter()
            .filter(|(_, t)| t.requires_grad())
            .collect()
    }

    /// A small network with a matrix, a bias, a norm gain and a batch-norm buffer.
    fn small_net(vs: &nn::VarStore) -> (nn::Linear, nn::BatchNorm) {
        let lin = nn::linear(vs.root() / "lin", 3, 2, Default::default());
        let bn = nn::batch_norm1d(vs.root() / "bn", 2, Default::default());
        (lin, bn)
    }

    fn forward(net: &(nn::Linear, nn::BatchNorm), x: &Tensor) -> Tensor {
        use tch::nn::{Module, ModuleT};
        net.1.forward_t(&net.0.forward(x), true).square().sum(Kind::Float)
    }

    #[test]
    fn the_flat_buffers_give_the_per_variable_updates() {
        // Two copies of a network: one in the buffers, stepped by AdamW with decay and a clip;
        // the other stepped per variable by the formulas, from gradients of its own backward.
        tch::manual_seed(3);
        let a = nn::VarStore::new(Device::Cpu);
        let net_a = small_net(&a);
        let mut b = nn::VarStore::new(Device::Cpu);
        let net_b = small_net(&b);
        b.copy(&a).unwrap();
        let flat = FlatVars::new(&a).unwrap();
        assert_eq!(flat.trainable_count(), 3 * 2 + 2 + 2 + 2);
        let mut opt = AdamW::new(&flat, 0.1);
        let x = Tensor::from_slice(&[0.3f32, -1.0, 2.0, 1.5, 0.2, -0.7, -2.0, 0.9, 0.4]).view([3, 3]);
        let (lr, max) = (0.05, 0.5);
        let vb = b.variables();
        let names: Vec<String> = trainable(&b).into_keys().collect();
        let mut m: BTreeMap<String, Tensor> = names.iter().map(|k| (k.clone(), vb[k].zeros_like())).collect();
        let mut v = m
            .iter()
            .map(|(k, t)| (k.clone(), t.zeros_like()))
            .collect::<BTreeMap<_, _>>();
        for step in 1..=3 {
            flat.zero_grad();
            forward(&net_a, &(&x * step as f64)).backward();
            let norm = flat.clip_grad_norm(max);
            opt.step(&flat, lr);
            // The reference, with gradients summed per variable on the host.
            for t in vb.values() {
                let mut g = t.grad();
                if g.defined() {
                    let _ = g.zero_();
                }
            }
            forward(&net_b, &(&x * step as f64)).backward();
            let grads: BTreeMap<String, Tensor> = names.iter().map(|k| (k.clone(), vb[k].grad())).collect();
            let total: f64 = grads
                .values()
                .map(|g| g.square().sum(Kind::Double).double_value(&[]))
                .sum();
            assert!(
                (norm - total.sqrt()).abs() < 1e-9 * norm,
                "{norm} {}",
                total.sqrt()
            );
            let s = if total.sqrt() > max {
                max / (total.sqrt() + 1e-12)
            } else {
                1.0
            };
            let (bc1, bc2) = (1.0 - 0.9f64.powi(step), 1.0 - 0.999f64.powi(step));
            tch::no_grad(|| {
                for k in &names {
                    let g = &grads[k] * s;
                    let mk = &m[k] * 0.9 + &g * 0.1;
                    let vk = &v[k] * 0.999 + g.square() * 0.001;
                    let mut p = vb[k].shallow_clone();
                    if p.dim() >= 2 {
                        let _ = p.g_mul_scalar_(1.0 - lr * 0.1);
                    }
                    let _ = p.g_sub_(&((&mk / bc1) / ((&vk / bc2).sqrt() + 1e-8) * lr));
                    m.insert(k.clone(), mk);
                    v.insert(k.clone(), vk);
                }
            });
        }
        for (k, t) in a.variables() {
            let d = (&t - &vb[&k]).abs().max().double_value(&[]);
            assert!(d < 1e-6, "{k}: {d}");
        }
        // The running statistics live in the buffer too and were updated by batch norm.
        let rm = &a.variables()["bn.running_mean"];
        assert!(rm.abs().sum(Kind::Float).double_value(&[]) > 0.0);
        assert!(rm.equal(&vb["bn.running_mean"]));
    }

    #[test]
    fn the_ema_of_the_buffers_averages_every_floating_variable() {
        tch::manual_seed(4);
        let a = nn::VarStore::new(Device::Cpu);
        let _na = small_net(&a);
        let mut e = nn::VarStore::new(Device::Cpu);
        let _ne = small_net(&e);
        e.copy(&a).unwrap();
        let before = all_vars(&e);
        let before: BTreeMap<String, Tensor> = before.iter().map(|(k, t)| (k.clone(), t.copy())).collect();
        let (fa, fe) = (FlatVars::new(&a).unwrap(), FlatVars::new(&e).unwrap());
        check_ema_layout(&fe, &fa).unwrap();
        tch::no_grad(|| {
            for (k, mut t) in all_vars(&a) {
                if t.is_floating_point() {
                    let _ = t.g_add_scalar_(if k.contains("running_var") { 2.0 } else { 1.0 });
                }
            }
        });
        // n = 0: d = min(0.99, 1/10) = 0.1, so each value moves 0.9 of the way.
        ema_update(&fe, &fa, 0.99, 0);
        for (k, t) in all_vars(&e) {
            if !t.is_floating_point() {
                continue;
            }
            let step = if k.contains("running_var") { 2.0 } else { 1.0 };
            let want = &before[&k] + 0.9 * step;
            let d = (&t - &want).abs().max().double_value(&[]);
            assert!(d < 1e-6, "{k}: {d}");
        }
    }

    #[test]
    fn the_optimizer_state_round_trips_per_variable() {
        let dir = std::env::temp_dir().join(format!("vimu-optim-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("optim.safetensors");
        let a = nn::VarStore::new(Device::Cpu);
        let net = small_net(&a);
        let flat = FlatVars::new(&a).unwrap();
        let mut opt = AdamW::new(&flat, 0.0);
        forward(&net, &Tensor::ones([4, 3], (Kind::Float, Device::Cpu))).backward();
        opt.step(&flat, 0.01);
        opt.save(&path).unwrap();
        let names: Vec<String> = Tensor::read_safetensors(&path)
            .unwrap()
            .into_iter()
            .map(|(k, _)| k)
            .collect();
        assert!(names.contains(&"m.lin.weight".to_string()), "{names:?}");
        assert!(names.contains(&"v.bn.bias".to_string()), "{names:?}");
        let mut back = AdamW::new(&flat, 0.0);
        back.load(&path).unwrap();
        assert_eq!(back.step, 1);
        assert!(back.m.equal(&opt.m) && back.v.equal(&opt.v));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
