//! Where a training step's time goes, phase by phase (issue 20, item 3; docs/benchmarks.md):
//! forward and backward of the network, then the optimizer's phases (zeroing, clipping,
//! AdamW, EMA), at one width, batch 32 of random (6, 200) windows, 2 libtorch threads.
//!
//!     cargo run --release -p vimu-model --example step_phases -- [C] [STEPS]
//!
//! prints milliseconds per step, averaged over STEPS steps (default 40) after 20 of warm-up.

use std::time::Instant;

use tch::{Device, Kind, Tensor, nn};
use vimu_model::config::NetConfig;
use vimu_model::net::{UNet, init_weights};
use vimu_model::optim::{self, AdamW, FlatVars};

fn arg<T: std::str::FromStr>(i: usize, default: T) -> T {
    match std::env::args().nth(i) {
        None => default,
        Some(s) => s.parse().unwrap_or_else(|_| {
            eprintln!("argument {i}: cannot read {s:?}");
            std::process::exit(2)
        }),
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (c, steps): (i64, usize) = (arg(1, 16), arg(2, 40));
    tch::set_num_threads(2);
    let cfg = NetConfig {
        channels: c,
        ..Default::default()
    };
    let vs = nn::VarStore::new(Device::Cpu);
    let net = UNet::new(&vs.root(), &cfg);
    init_weights(&vs, 1);
    let mut ema_vs = nn::VarStore::new(Device::Cpu);
    let _ema = UNet::new(&ema_vs.root(), &cfg);
    ema_vs.copy(&vs)?;
    let (flat, ema) = (FlatVars::new(&vs)?, FlatVars::new(&ema_vs)?);
    let mut opt = AdamW::new(&flat, 1e-4);
    let x = Tensor::randn([32, 6, 200], (Kind::Float, Device::Cpu));
    let t = Tensor::randint(1000, [32], (Kind::Int64, Device::Cpu));
    // Seconds in: forward + backward, zero, clip, AdamW, EMA.
    let mut sums = [0.0f64; 5];
    for i in 0..20 + steps {
        let t0 = Instant::now();
        let loss = (net.forward(&x, &t, &x, true) - &x).square().mean(Kind::Float);
        let t1 = Instant::now();
        flat.zero_grad();
        let t2 = Instant::now();
        loss.backward();
        let t3 = Instant::now();
        flat.clip_grad_norm(1.0);
        let t4 = Instant::now();
        opt.step(&flat, 1e-3);
        let t5 = Instant::now();
        optim::ema_update(&ema, &flat, 0.999, i as u64);
        let t6 = Instant::now();
        let _ = loss.double_value(&[]);
        if i >= 20 {
            let d = |a: Instant, b: Instant| (b - a).as_secs_f64();
            sums[0] += d(t0, t1) + d(t2, t3);
            for (s, (a, b)) in sums[1..].iter_mut().zip([(t1, t2), (t3, t4), (t4, t5), (t5, t6)]) {
                *s += d(a, b);
            }
        }
    }
    let ms = sums.map(|s| s / steps as f64 * 1e3);
    println!(
        "C = {c}, ms per step: forward + backward {:.2}, zero {:.3}, clip {:.3}, AdamW {:.3}, EMA {:.3}",
        ms[0], ms[1], ms[2], ms[3], ms[4]
    );
    Ok(())
}
