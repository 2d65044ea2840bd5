//! The training windows and normalization as libtorch tensors.

use tch::{Kind, Tensor};

use crate::data::{Normalization, PairedSequence, residual_row};
use crate::error::{ModelError, Result};

impl Normalization {
    /// (1, 6, 1) tensors of mean and std.
    pub fn tensors(&self, device: tch::Device) -> (Tensor, Tensor) {
        let m = Tensor::from_slice(&self.mean.map(|v| v as f32))
            .view([1, 6, 1])
            .to_device(device);
        let s = Tensor::from_slice(&self.std.map(|v| v as f32))
            .view([1, 6, 1])
            .to_device(device);
        (m, s)
    }
}

/// Rows [k0, k0 + len) of a sequence as a normalized (1, 6, len) float tensor.
pub fn rows_tensor(rows: &[[f64; 6]], norm: &Normalization) -> Tensor {
    let len = rows.len() as i64;
    let mut flat = vec![0f32; 6 * rows.len()];
    for (k, r) in rows.iter().enumerate() {
        let z = norm.apply(r);
        for c in 0..6 {
            flat[c * rows.len() + k] = z[c] as f32;
        }
    }
    Tensor::from_slice(&flat).view([1, 6, len])
}

/// All training windows, normalized: condition and x₀ (N, 6, L).
#[derive(Debug)]
pub struct WindowSet {
    pub cond: Tensor,
    pub target: Tensor,
}

impl WindowSet {
    /// Conditions normalized by `norm`; x₀ is the reference normalized by `norm`, or, with
    /// `residual`, reference − low-cost normalized by those statistics.
    pub fn build(
        seqs: &[PairedSequence],
        norm: &Normalization,
        residual: Option<&Normalization>,
        window: usize,
        stride: usize,
    ) -> Result<Self> {
        let mut c = Vec::new();
        let mut t = Vec::new();
        for s in seqs {
            for st in s.window_starts(window, stride) {
                let (cw, tw) = (&s.cond[st..st + window], &s.target[st..st + window]);
                c.push(rows_tensor(cw, norm));
                t.push(match residual {
                    None => rows_tensor(tw, norm),
                    Some(r) => {
                        let res: Vec<[f64; 6]> = cw.iter().zip(tw).map(|(a, b)| residual_row(a, b)).collect();
                        rows_tensor(&res, r)
                    }
                });
            }
        }
        if c.is_empty() {
            return Err(ModelError::Data(format!(
                "no sequence is as long as one window of {window} samples"
            )));
        }
        Ok(WindowSet {
            cond: Tensor::cat(&c, 0).to_kind(Kind::Float),
            target: Tensor::cat(&t, 0).to_kind(Kind::Float),
        })
    }

    pub fn len(&self) -> usize {
        self.cond.size()[0] as usize
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}
