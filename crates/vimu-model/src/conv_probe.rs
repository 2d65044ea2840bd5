//! A small 1-D convolutional network fitted to IMU windows: the native-stack smoke check that
//! libtorch loads, runs forward and backward passes and updates weights on this machine.
//!
//! The task has a known exact answer: the target is a 3-tap moving average of the input, per
//! channel, which one 3-wide depthwise-capable convolution represents exactly, so a working
//! backward pass drives the loss towards zero.

use tch::{Device, Kind, Tensor, nn, nn::Module, nn::OptimizerConfig};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProbeReport {
    pub parameters: i64,
    pub loss_first: f64,
    pub loss_last: f64,
    pub steps: usize,
}

/// Fits the probe network on `samples` (rows of 6 channels), cut into windows of `window`.
pub fn fit(
    samples: &[[f64; 6]],
    window: usize,
    steps: usize,
    seed: i64,
) -> Result<ProbeReport, tch::TchError> {
    // libtorch's generator is global: two fits in parallel threads (the tests) would
    // interleave their draws and lose the same-seed-same-result property.
    static TORCH_RNG: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _guard = TORCH_RNG.lock().unwrap_or_else(|e| e.into_inner());
    tch::manual_seed(seed);
    let n_win = samples.len() / window;
    if n_win == 0 {
        return Err(tch::TchError::Shape(format!(
            "{} samples are fewer than one window of {window}",
            samples.len()
        )));
    }
    let flat: Vec<f32> = samples[..n_win * window]
        .iter()
        .flat_map(|r| r.iter().map(|&v| v as f32))
        .collect();
    // [windows, time, channel] -> [windows, channel, time], normalized per channel.
    let x = Tensor::from_slice(&flat)
        .view([n_win as i64, window as i64, 6])
        .permute([0, 2, 1])
        .contiguous();
    let mean = x.mean_dim([0, 2].as_slice(), true, Kind::Float);
    let std = x.std_dim([0, 2].as_slice(), true, true) + 1e-6;
    let x = (x - mean) / std;
    let target = x.avg_pool1d([3], [1], [1], false, false);

    let vs = nn::VarStore::new(Device::Cpu);
    let root = vs.root();
    let cfg = nn::ConvConfig {
        padding: 1,
        ..Default::default()
    };
    let net = nn::seq()
        .add(nn::conv1d(&root / "c1", 6, 16, 3, cfg))
        .add_fn(|t| t.relu())
        .add(nn::conv1d(&root / "c2", 16, 6, 3, cfg));
    let mut opt = nn::Adam::default().build(&vs, 1e-2)?;
    let mut first = f64::NAN;
    let mut last = f64::NAN;
    for step in 0..steps {
        let loss = net.forward(&x).mse_loss(&target, tch::Reduction::Mean);
        opt.backward_step(&loss);
        let l = loss.double_value(&[]);
        if step == 0 {
            first = l;
        }
        last = l;
    }
    let parameters = vs.trainable_variables().iter().map(|t| t.numel() as i64).sum();
    Ok(ProbeReport {
        parameters,
        loss_first: first,
        loss_last: last,
        steps,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn signal(n: usize) -> Vec<[f64; 6]> {
        (0..n)
            .map(|k| {
                let t = k as f64 * 0.01;
                std::array::from_fn(|c| ((c + 1) as f64 * t).sin() + 0.3 * ((7 + c) as f64 * 1.3 * t).cos())
            })
            .collect()
    }

    #[test]
    fn backward_pass_learns_the_moving_average() {
        let r = fit(&signal(2000), 100, 300, 7).unwrap();
        assert_eq!(r.parameters, (6 * 16 * 3 + 16) + (16 * 6 * 3 + 6));
        assert!(r.loss_last < 0.05 * r.loss_first, "{r:?}");
    }

    #[test]
    fn same_seed_same_result() {
        let a = fit(&signal(600), 100, 20, 3).unwrap();
        let b = fit(&signal(600), 100, 20, 3).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn too_few_samples_is_an_error() {
        assert!(fit(&signal(50), 100, 1, 0).is_err());
    }
}
