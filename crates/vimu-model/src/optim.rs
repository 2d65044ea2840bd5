//! AdamW with decoupled weight decay, global gradient-norm clipping, warm-up + cosine learning
//! rate and an EMA of the weights, written out here (rather than tch's optimizer) so that the
//! optimizer state can be checkpointed and a resumed run continues bit for bit.

use std::collections::BTreeMap;
use std::path::Path;

use tch::{Kind, Tensor, nn::VarStore};

use crate::error::{ModelError, Result};

/// Trainable variables of a var store by name, in name order (a fixed order keeps every
/// reduction over them deterministic).
pub fn trainable(vs: &VarStore) -> BTreeMap<String, Tensor> {
    vs.variables()
        .into_iter()
        .filter(|(_, t)| t.requires_grad())
        .collect()
}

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

#[derive(Debug)]
pub struct AdamW {
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    pub weight_decay: f64,
    pub step: i64,
    m: BTreeMap<String, Tensor>,
    v: BTreeMap<String, Tensor>,
}

impl AdamW {
    pub fn new(params: &BTreeMap<String, Tensor>, weight_decay: f64) -> Self {
        let z = |t: &Tensor| t.zeros_like().detach();
        AdamW {
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay,
            step: 0,
            m: params.iter().map(|(k, t)| (k.clone(), z(t))).collect(),
            v: params.iter().map(|(k, t)| (k.clone(), z(t))).collect(),
        }
    }

    /// Scales the gradients so that their global norm is at most `max`; returns the norm
    /// before clipping.
    pub fn clip_grad_norm(params: &BTreeMap<String, Tensor>, max: f64) -> f64 {
        tch::no_grad(|| {
            let mut total = 0.0;
            for p in params.values() {
                let g = p.grad();
                if g.defined() {
                    total += g.pow_tensor_scalar(2).sum(Kind::Double).double_value(&[]);
                }
            }
            let norm = total.sqrt();
            if norm > max {
                let s = max / (norm + 1e-12);
                for p in params.values() {
                    let mut g = p.grad();
                    if g.defined() {
                        let _ = g.g_mul_scalar_(s);
                    }
                }
            }
            norm
        })
    }

    pub fn zero_grad(params: &BTreeMap<String, Tensor>) {
        for p in params.values() {
            let mut g = p.grad();
            if g.defined() {
                let _ = g.zero_();
            }
        }
    }

    /// One AdamW update at learning rate `lr`. Decay applies to weight matrices and kernels
    /// only (tensors of rank ≥ 2), not to biases or normalization gains.
    pub fn step(&mut self, params: &BTreeMap<String, Tensor>, lr: f64) {
        self.step += 1;
        let bc1 = 1.0 - self.beta1.powi(self.step as i32);
        let bc2 = 1.0 - self.beta2.powi(self.step as i32);
        tch::no_grad(|| {
            for (name, p) in params {
                let g = p.grad();
                if !g.defined() {
                    continue;
                }
                let (Some(m), Some(v)) = (self.m.get_mut(name), self.v.get_mut(name)) else {
                    continue;
                };
                let _ = m.g_mul_scalar_(self.beta1);
                let _ = m.g_add_(&(&g * (1.0 - self.beta1)));
                let _ = v.g_mul_scalar_(self.beta2);
                let _ = v.g_add_(&(g.square() * (1.0 - self.beta2)));
                let mut p = p.shallow_clone();
                if self.weight_decay > 0.0 && p.dim() >= 2 {
                    let _ = p.g_mul_scalar_(1.0 - lr * self.weight_decay);
                }
                let upd = (&*m / bc1) / ((&*v / bc2).sqrt() + self.eps) * lr;
                let _ = p.g_sub_(&upd);
            }
        });
    }

    /// Writes m, v and the step count (safetensors).
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut named: Vec<(String, Tensor)> = Vec::new();
        for (k, t) in &self.m {
            named.push((format!("m.{k}"), t.shallow_clone()));
        }
        for (k, t) in &self.v {
            named.push((format!("v.{k}"), t.shallow_clone()));
        }
        named.push(("step".into(), Tensor::from_slice(&[self.step])));
        Tensor::write_safetensors(&named, path)?;
        Ok(())
    }

    pub fn load(&mut self, path: &Path) -> Result<()> {
        let map: BTreeMap<String, Tensor> = Tensor::read_safetensors(path)?.into_iter().collect();
        let missing = |k: &str| ModelError::ckpt(path, format!("optimizer state lacks {k}"));
        tch::no_grad(|| -> Result<()> {
            for (k, t) in self.m.iter_mut() {
                let src = map.get(&format!("m.{k}")).ok_or_else(|| missing(k))?;
                t.f_copy_(src)?;
            }
            for (k, t) in self.v.iter_mut() {
                let src = map.get(&format!("v.{k}")).ok_or_else(|| missing(k))?;
                t.f_copy_(src)?;
            }
            Ok(())
        })?;
        self.step = map.get("step").ok_or_else(|| missing("step"))?.int64_value(&[0]);
        Ok(())
    }
}

/// ema ← d·ema + (1 − d)·p for every variable (running statistics included), with the usual
/// ramp d = min(decay, (1 + n)/(10 + n)) so that short runs are not stuck at the initial weights.
pub fn ema_update(ema: &VarStore, src: &VarStore, decay: f64, n: u64) {
    let d = decay.min((1.0 + n as f64) / (10.0 + n as f64));
    let s = all_vars(src);
    tch::no_grad(|| {
        for (k, mut e) in all_vars(ema) {
            if let Some(p) = s.get(&k) {
                if e.is_floating_point() {
                    let _ = e.g_mul_scalar_(d);
                    let _ = e.g_add_(&(p * (1.0 - d)));
                } else {
                    e.copy_(p);
                }
            }
        }
    });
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
        let params = trainable(&vs);
        let mut opt = AdamW::new(&params, 0.0);
        let loss = (&w * Tensor::from_slice(&[2.0f32, -1.0, 0.5])).sum(Kind::Float);
        loss.backward();
        opt.step(&params, 0.1);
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
        let params = trainable(&vs);
        (&w * Tensor::from_slice(&[3.0f32, 4.0]))
            .sum(Kind::Float)
            .backward();
        let n = AdamW::clip_grad_norm(&params, 1.0);
        assert!((n - 5.0).abs() < 1e-6);
        let g: Vec<f32> = Vec::try_from(w.grad()).unwrap();
        assert!((g[0] - 0.6).abs() < 1e-6 && (g[1] - 0.8).abs() < 1e-6);
    }
}
