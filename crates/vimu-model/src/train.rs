//! Training: diffusion (ε prediction, Eq. 7, plus the physics losses of Eq. 11-14 after the
//! warm-up), the deterministic baseline (same backbone, x̂_0 directly) and the low-pass fit.
//!
//! All randomness of a run (window order, diffusion steps, noise, bias offsets) comes from one
//! ChaCha8 generator seeded from `train.seed` and saved in every checkpoint, and the network
//! initialization from another one seeded the same way (never libtorch's process-global
//! generator), so on CPU the same seed gives the same model, also with runs in parallel
//! threads, and a resumed run continues exactly where the interrupted one stopped.

use std::path::{Path, PathBuf};
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use tch::{Device, Kind, Tensor, nn::VarStore};

use crate::checkpoint::{self, Checkpoint, EpochRecord, RngState, TrainState};
use crate::config::{Config, Geometry, Method, Prediction, ScheduleKind, Target};
use crate::data::{self, Normalization, PairedSequence};
use crate::error::{ModelError, Result};
use crate::net::{UNet, parameter_count};
use crate::optim::{self, AdamW, FlatVars};
use crate::schedule::{Schedule, profile_sigmas};
use crate::slow::SlowModel;
use crate::windows::WindowSet;

/// Training and validation sequences of a data set.
#[derive(Clone, Debug)]
pub struct TrainData {
    pub train: Vec<PairedSequence>,
    pub val: Vec<PairedSequence>,
    /// Where the targets are seen from; a run's configuration must agree.
    pub geometry: Geometry,
}

impl TrainData {
    /// `dir/train/` (required) and `dir/val/` (optional) sequence folders, the reference moved
    /// into the low-cost IMU's axes and site.
    pub fn load(dir: &Path) -> Result<Self> {
        Self::load_as(dir, Geometry::Lowcost)
    }

    /// The same, the reference seen from `geometry` (`[data] geometry` of the run).
    pub fn load_as(dir: &Path, geometry: Geometry) -> Result<Self> {
        let train = data::load_folder(&dir.join("train"), geometry)?;
        let vdir = dir.join("val");
        let val = if vdir.is_dir() {
            data::load_folder(&vdir, geometry)?
        } else {
            Vec::new()
        };
        Ok(TrainData { train, val, geometry })
    }

    pub fn any_interpolated(&self) -> bool {
        self.train.iter().chain(&self.val).any(|s| s.interpolated)
    }

    /// The same sequences with the slow model's estimate taken off the low-cost signal: what
    /// the diffusion model then learns to correct.
    pub fn corrected_by(&self, slow: &SlowModel) -> Result<Self> {
        let fix = |s: &PairedSequence| -> Result<PairedSequence> {
            let mut out = s.clone();
            slow.correct(&mut out.cond, s.temp_c.as_deref(), s.dt)
                .map_err(|e| ModelError::Data(format!("{}: {e}", s.name)))?;
            Ok(out)
        };
        Ok(TrainData {
            train: self.train.iter().map(fix).collect::<Result<_>>()?,
            val: self.val.iter().map(fix).collect::<Result<_>>()?,
            geometry: self.geometry,
        })
    }
}

/// How to run [`train`].
#[derive(Clone, Debug)]
pub struct TrainOptions {
    pub out: PathBuf,
    /// Continue the run in `out` from its checkpoint (its stored configuration is used).
    pub resume: bool,
    /// Start from the weights, normalization and schedule of another run (fine-tuning).
    pub init: Option<PathBuf>,
    /// With `init`: statistics (normalization, σ_b0) from the new data, not the initial run's.
    /// The weights then see inputs on a new scale at first and adapt to it; for a sensor whose
    /// errors are far from the pre-training sensor's, that beats clipping them.
    pub refit_norm: bool,
    pub device: Device,
    /// Stop after this epoch even if the configuration asks for more (a planned interruption;
    /// used by tests and for running in slices).
    pub stop_after_epoch: Option<usize>,
    pub progress: bool,
}

impl TrainOptions {
    pub fn new(out: impl Into<PathBuf>) -> Self {
        TrainOptions {
            out: out.into(),
            resume: false,
            init: None,
            refit_norm: false,
            device: Device::Cpu,
            stop_after_epoch: None,
            progress: false,
        }
    }
}

/// A network and its EMA twin.
pub struct Nets {
    pub vs: VarStore,
    pub net: UNet,
    pub ema_vs: VarStore,
    pub ema: UNet,
}

impl Nets {
    pub fn new(cfg: &Config, device: Device) -> Result<Self> {
        let vs = VarStore::new(device);
        let net = UNet::new(&vs.root(), &cfg.net);
        crate::net::init_weights(&vs, cfg.train.seed);
        let mut ema_vs = VarStore::new(device);
        let ema = UNet::new(&ema_vs.root(), &cfg.net);
        ema_vs.copy(&vs)?;
        Ok(Nets { vs, net, ema_vs, ema })
    }
}

/// Normal(0, 1) f32 values from the run's generator.
pub fn normals(rng: &mut ChaCha8Rng, n: usize) -> Vec<f32> {
    (0..n).map(|_| rng.sample::<f32, _>(StandardNormal)).collect()
}

fn load_profile_sigmas(cfg: &Config, rate_hz: f64) -> Result<Option<([f64; 6], [f64; 6])>> {
    match &cfg.schedule.profile {
        None => Ok(None),
        Some(p) => {
            let prof = vimu_allan::SensorProfile::load(p)?;
            Ok(Some(profile_sigmas(&prof, rate_hz)))
        }
    }
}

/// The fresh checkpoint of a run on `data` (statistics, schedule, no training yet).
pub fn prepare(cfg: &Config, data: &TrainData) -> Result<Checkpoint> {
    cfg.validate()?;
    let norm = Normalization::fit(&data.train)?;
    let residual_norm = match cfg.data.target {
        Target::Residual => Some(Normalization::fit_residual(&data.train)?),
        Target::Reference => None,
    };
    // The scale of x₀ per axis, against which the schedule measures each axis's noise.
    let x0_norm = residual_norm.unwrap_or(norm);
    let dt = data::median_dt(&data.train[0].times);
    if !(dt.is_finite() && dt > 0.0) {
        return Err(ModelError::Data(
            "cannot tell the sample interval of the training data".into(),
        ));
    }
    let sig = load_profile_sigmas(cfg, 1.0 / dt)?;
    let levels = match (cfg.schedule.kind, sig) {
        // Allan-derived level of each axis over one window, in units of x₀.
        (ScheduleKind::AllanScaled, Some((w, rw))) => {
            let tau = cfg.data.window as f64 * dt;
            std::array::from_fn(|i| (w[i].powi(2) + rw[i].powi(2) * tau).sqrt() / x0_norm.std[i])
        }
        _ => data::noise_levels(&data.train, &x0_norm),
    };
    let schedule = Schedule::from_config(&cfg.schedule, sig, levels)?.params;
    Ok(Checkpoint {
        format: checkpoint::FORMAT.into(),
        config: cfg.clone(),
        norm,
        residual_norm,
        physics_scale: data::physics_scale(&data.train, cfg.data.window, dt),
        sigma_b0: data::sigma_b0(&data.train, cfg.data.window, cfg.data.stride),
        schedule,
        dt,
        lowpass_widths: None,
        parameters: 0,
        train_sequences: data.train.iter().map(|s| s.name.clone()).collect(),
        val_sequences: data.val.iter().map(|s| s.name.clone()).collect(),
        state: TrainState {
            epoch: 0,
            step: 0,
            rng: RngState::of(cfg.train.seed, &ChaCha8Rng::seed_from_u64(cfg.train.seed)),
            history: Vec::new(),
        },
    })
}

/// The residual target's statistics as (1, 6, 1) tensors, and σ_b0 in its units.
struct ResidualCtx {
    mean: Tensor,
    std: Tensor,
    b0_scale: Tensor,
}

/// Per-batch tensors the losses need, built once per run.
struct LossCtx {
    ab: Tensor,
    mean: Tensor,
    std: Tensor,
    b0_scale: Tensor,
    residual: Option<ResidualCtx>,
    /// Divisors of L_smooth and L_integral.
    scale: [f64; 2],
    dt: f64,
}

/// The losses of one batch.
pub struct BatchLoss {
    pub total: Tensor,
    pub simple: f64,
    pub smooth: f64,
    pub integral: f64,
    pub lowfreq: f64,
}

/// Per window of an error `d` (B, 6, L): k × the mean square of its means over blocks of k
/// samples (a white error gives its variance, a constant error c gives k c²).
pub fn lowfreq_term(d: &Tensor, k: i64) -> Tensor {
    let m = d.avg_pool1d([k], [k], [0], false, true);
    m.square().mean_dim([1, 2].as_slice(), false, Kind::Float) * k as f64
}

#[allow(clippy::too_many_arguments)]
fn batch_loss(
    cfg: &Config,
    net: &UNet,
    ctx: &LossCtx,
    cond: &Tensor,
    x0: &Tensor,
    rng: &mut ChaCha8Rng,
    physics: bool,
    train: bool,
) -> BatchLoss {
    let (b, _, l) = x0.size3().unwrap_or((0, 0, 0));
    let dev = x0.device();
    let mut cond = cond.shallow_clone();
    let mut x0 = x0.shallow_clone();
    if cfg.data.bias_offset && train {
        let z = Tensor::from_slice(&normals(rng, (b * 6) as usize))
            .view([b, 6, 1])
            .to_device(dev);
        cond = &cond + &z * &ctx.b0_scale;
        // The low-cost sensor with another bias b₀ has the same reference, so its residual
        // is reference − (low-cost + b₀).
        if let Some(r) = &ctx.residual {
            x0 = &x0 - &z * &r.b0_scale;
        }
    }
    let x0 = &x0;
    let (simple, x0_hat, w) = match cfg.method {
        Method::Diffusion | Method::Lowpass => {
            let steps = ctx.ab.size()[0];
            let t: Vec<i64> = (0..b).map(|_| rng.random_range(0..steps)).collect();
            let t = Tensor::from_slice(&t).to_device(dev);
            let eps = Tensor::from_slice(&normals(rng, (b * 6 * l) as usize))
                .view([b, 6, l])
                .to_device(dev);
            let ab = ctx.ab.index_select(0, &t).unsqueeze(-1);
            let (sa, s1a) = (ab.sqrt(), (ab.ones_like() - &ab).sqrt());
            let x_t = &sa * x0 + &s1a * &eps;
            let pred = net.forward(&x_t, &t, &cond, train);
            match cfg.net.predicts {
                Prediction::Eps => {
                    let simple = pred.mse_loss(&eps, tch::Reduction::Mean);
                    let x0_hat = (&x_t - &s1a * &pred) / &sa;
                    // x̂_0 from ε is (x_t − √(1−ᾱ)ε̂)/√ᾱ: at large t a small ε error is
                    // magnified by 1/√ᾱ (up to ~160×), so the physics terms are weighted by
                    // ᾱ per window.
                    let w = ab.mean_dim([1, 2].as_slice(), false, Kind::Float);
                    (simple, x0_hat, w)
                }
                Prediction::X0 => {
                    let simple = pred.mse_loss(x0, tch::Reduction::Mean);
                    (simple, pred, Tensor::ones([b], (Kind::Float, dev)))
                }
            }
        }
        Method::Deterministic => {
            let zeros = x0.zeros_like();
            let t = Tensor::zeros([b], (Kind::Int64, dev));
            let pred = net.forward(&zeros, &t, &cond, train);
            let simple = pred.mse_loss(x0, tch::Reduction::Mean);
            (simple, pred, Tensor::ones([b], (Kind::Float, dev)))
        }
    };
    let mut total = simple.shallow_clone();
    let (mut smooth_v, mut integ_v, mut lf_v) = (0.0, 0.0, 0.0);
    if cfg.loss.lambda_lowfreq > 0.0 {
        let k = cfg.loss.lowfreq_block.clamp(1, l as usize) as i64;
        let per = lowfreq_term(&(&x0_hat - x0), k);
        let lf = (&w * per).sum(Kind::Float) / (w.sum(Kind::Float) + 1e-12);
        lf_v = lf.double_value(&[]);
        total = &total + lf * cfg.loss.lambda_lowfreq;
    }
    if physics {
        // Physical units (rad/s, m/s²): Eq. (11) bias = low-cost − generated.
        let cp = &cond * &ctx.std + &ctx.mean;
        let physical = |x: &Tensor| match &ctx.residual {
            Some(r) => &cp + x * &r.std + &r.mean,
            None => x * &ctx.std + &ctx.mean,
        };
        let xp = physical(&x0_hat);
        let tp = physical(x0);
        let bias = cp - &xp;
        let db = bias.narrow(2, 1, l - 1) - bias.narrow(2, 0, l - 1);
        let vnorm =
            |x: &Tensor| (x.square().sum_dim_intlist([1].as_slice(), false, Kind::Float) + 1e-12).sqrt();
        // Eq. (12): mean over time of ‖Δb‖ for the gyro and the accel triad.
        let smooth = (vnorm(&db.narrow(1, 0, 3)) + vnorm(&db.narrow(1, 3, 3))).mean_dim(
            [1].as_slice(),
            false,
            Kind::Float,
        );
        // Eq. (13): ‖cumsum(x̂_gyro Δt) − cumsum(x_gyro Δt)‖ over the window.
        let e = (xp.narrow(1, 0, 3) - tp.narrow(1, 0, 3)).cumsum(2, Kind::Float) * ctx.dt;
        let integ = vnorm(&e).mean_dim([1].as_slice(), false, Kind::Float);
        let wsum = w.sum(Kind::Float) + 1e-12;
        let smooth = (&w * smooth).sum(Kind::Float) / &wsum / ctx.scale[0];
        let integ = (&w * integ).sum(Kind::Float) / &wsum / ctx.scale[1];
        smooth_v = smooth.double_value(&[]);
        integ_v = integ.double_value(&[]);
        total = total + smooth * cfg.loss.lambda_smooth + integ * cfg.loss.lambda_integral;
    }
    BatchLoss {
        simple: simple.double_value(&[]),
        total,
        smooth: smooth_v,
        integral: integ_v,
        lowfreq: lf_v,
    }
}

/// Mean simple loss of the EMA network on `ws`, with a fixed generator (deterministic).
fn validate(cfg: &Config, net: &UNet, ctx: &LossCtx, ws: &WindowSet) -> f64 {
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.train.seed ^ 0x005e_ed0f_7a11);
    let n = ws.len() as i64;
    let bs = cfg.train.batch as i64;
    let mut sum = 0.0;
    let mut count = 0.0;
    tch::no_grad(|| {
        let mut k = 0;
        while k < n {
            let m = bs.min(n - k);
            let c = ws.cond.narrow(0, k, m);
            let x = ws.target.narrow(0, k, m);
            let l = batch_loss(cfg, net, ctx, &c, &x, &mut rng, false, false);
            sum += l.simple * m as f64;
            count += m as f64;
            k += m;
        }
    });
    sum / count.max(1.0)
}

/// What a training run did.
#[derive(Clone, Debug)]
pub struct TrainSummary {
    pub checkpoint: Checkpoint,
    pub windows: usize,
    pub seconds: f64,
}

fn read_init(path: &Path) -> Result<Checkpoint> {
    let c = Checkpoint::read(path)?;
    if c.config.method == Method::Lowpass {
        return Err(ModelError::ckpt(
            path,
            "a low-pass run has no weights to start from",
        ));
    }
    Ok(c)
}

/// Trains (or resumes, or fine-tunes) a run and writes its checkpoint after every epoch.
/// Trains a run. With `[slow] enabled` the slow-error model comes first (or, resuming, is
/// read back from the run folder) and the rest of the run learns from the low-cost signal
/// with its estimate taken off.
pub fn train(cfg: &Config, data: &TrainData, opts: &TrainOptions) -> Result<TrainSummary> {
    let slow_cfg = if opts.resume {
        Checkpoint::read(&opts.out)?.config.slow
    } else {
        cfg.slow.clone()
    };
    if !slow_cfg.enabled {
        return train_run(cfg, data, opts);
    }
    let slow = match (opts.resume, SlowModel::load(&opts.out)?) {
        (true, Some(m)) => m,
        _ => {
            let m = SlowModel::train(&slow_cfg, &data.train, opts.progress)?;
            m.save(&opts.out)?;
            m
        }
    };
    train_run(cfg, &data.corrected_by(&slow)?, opts)
}

fn train_run(cfg: &Config, data: &TrainData, opts: &TrainOptions) -> Result<TrainSummary> {
    let started = Instant::now();
    let out = &opts.out;
    let mut ck = start_checkpoint(cfg, data, opts)?;
    if ck.config.data.geometry != data.geometry {
        return Err(ModelError::Data(format!(
            "the run's [data] geometry is {:?} but the data were loaded as {:?} (load them with TrainData::load_as)",
            ck.config.data.geometry, data.geometry
        )));
    }
    let cfg = ck.config.clone();
    tch::set_num_threads(cfg.train.threads);
    if cfg.method == Method::Lowpass {
        ck.lowpass_widths = Some(crate::lowpass::fit_widths(&data.train));
        ck.state.epoch = cfg.train.epochs;
        ck.write(out, None, None, None)?;
        return Ok(TrainSummary {
            checkpoint: ck,
            windows: 0,
            seconds: started.elapsed().as_secs_f64(),
        });
    }
    let device = opts.device;
    let (nets, flat, opt) = build_nets(&cfg, &ck, opts)?;
    ck.parameters = parameter_count(&nets.vs);
    let ctx = loss_context(&cfg, &ck, device)?;
    let (ws, val) = window_sets(&cfg, &ck, data, device)?;
    let n = ws.len();
    let per_epoch = if cfg.train.max_windows_per_epoch > 0 {
        n.min(cfg.train.max_windows_per_epoch)
    } else {
        n
    };
    let batches = per_epoch.div_ceil(cfg.train.batch) as u64;
    let mut rng = ck.state.rng.restore()?;
    let last = opts
        .stop_after_epoch
        .unwrap_or(cfg.train.epochs)
        .min(cfg.train.epochs);
    let bar = crate::progress_bar(
        opts.progress,
        batches * (last.saturating_sub(ck.state.epoch)) as u64,
        "{elapsed_precise} [{bar:30}] {pos}/{len} {msg}",
    );
    let mut tr = Trainer {
        cfg: &cfg,
        nets,
        flat,
        opt,
        ctx,
        ws,
        total_steps: batches * cfg.train.epochs as u64,
    };
    let mut windows_done = 0usize;
    for epoch in ck.state.epoch + 1..=last {
        let t0 = Instant::now();
        let physics = epoch > cfg.loss.warmup_epochs
            && (cfg.loss.lambda_smooth > 0.0 || cfg.loss.lambda_integral > 0.0);
        // Fisher-Yates from the run's generator: the order is part of the saved state.
        let mut order: Vec<i64> = (0..n as i64).collect();
        for i in (1..n).rev() {
            let j = rng.random_range(0..=i);
            order.swap(i, j);
        }
        order.truncate(per_epoch);
        let sums = tr.epoch(epoch, last, &order, physics, &mut rng, &mut ck, &bar)?;
        windows_done += sums.windows;
        let pe = per_epoch as f64;
        let secs = t0.elapsed().as_secs_f64();
        let val_loss = val.as_ref().map(|v| validate(&cfg, &tr.nets.ema, &tr.ctx, v));
        ck.state.rng = RngState::of(cfg.train.seed, &rng);
        ck.state.epoch = epoch;
        ck.state.history.push(EpochRecord {
            epoch,
            loss: sums.total / pe,
            simple: sums.simple / pe,
            smooth: sums.smooth / pe,
            integral: sums.integral / pe,
            lowfreq: sums.lowfreq / pe,
            val: val_loss,
            lr: sums.lr,
            seconds: secs,
            windows_per_s: pe / secs.max(1e-9),
        });
        ck.write(out, Some(&tr.nets.vs), Some(&tr.nets.ema_vs), Some(&tr.opt))?;
        if let Some(v) = val_loss {
            bar.println(format!("epoch {epoch}: train {:.4} val {v:.4}", sums.total / pe));
        }
    }
    bar.finish_and_clear();
    Ok(TrainSummary {
        checkpoint: ck,
        windows: windows_done,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// The checkpoint a run starts from: the saved one (`resume`), or a fresh one, with the
/// statistics, schedule and network of an initial run (`init`) where there is one.
fn start_checkpoint(cfg: &Config, data: &TrainData, opts: &TrainOptions) -> Result<Checkpoint> {
    let out = &opts.out;
    Ok(if opts.resume {
        Checkpoint::read(out)?
    } else {
        let mut ck = prepare(cfg, data)?;
        if let Some(init) = &opts.init {
            let ic = read_init(init)?;
            // The weights only mean something with the statistics and schedule they were
            // trained with, so those come from the initial run (unless asked to refit the
            // statistics); the rest from `cfg`.
            if opts.refit_norm {
                ck.residual_norm = match ic.config.data.target {
                    Target::Residual => Some(Normalization::fit_residual(&data.train)?),
                    Target::Reference => None,
                };
            } else {
                ck.norm = ic.norm;
                ck.residual_norm = ic.residual_norm;
                ck.sigma_b0 = ic.sigma_b0;
            }
            ck.config.data.target = ic.config.data.target;
            ck.schedule = ic.schedule;
            ck.config.net = ic.config.net;
            ck.config.schedule = ic.config.schedule;
            ck.config.data.window = ic.config.data.window;
            ck.config.data.geometry = ic.config.data.geometry;
        }
        ck
    })
}

/// The network, its EMA copy and the optimizer: fresh, resumed, or from an initial run.
fn build_nets(cfg: &Config, ck: &Checkpoint, opts: &TrainOptions) -> Result<(Nets, Flats, AdamW)> {
    let (out, device) = (&opts.out, opts.device);
    let mut nets = Nets::new(cfg, device)?;
    if opts.resume {
        checkpoint::load_vars(&mut nets.vs, &out.join(checkpoint::MODEL))?;
        checkpoint::load_vars(&mut nets.ema_vs, &out.join(checkpoint::EMA))?;
    } else if let Some(init) = &opts.init {
        checkpoint::load_vars(&mut nets.vs, &init.join(checkpoint::EMA))?;
        nets.ema_vs.copy(&nets.vs)?;
    }
    let flat = Flats {
        net: FlatVars::new(&nets.vs)?,
        ema: FlatVars::new(&nets.ema_vs)?,
    };
    optim::check_ema_layout(&flat.ema, &flat.net)?;
    let mut opt = AdamW::new(&flat.net, cfg.train.weight_decay);
    if opts.resume {
        opt.load(&out.join(checkpoint::OPTIM))?;
        if opt.step as u64 != ck.state.step {
            return Err(ModelError::ckpt(
                out,
                format!(
                    "optimizer state is at step {} but checkpoint.json at {}",
                    opt.step, ck.state.step
                ),
            ));
        }
    }
    Ok((nets, flat, opt))
}

/// The network's and the EMA's variables, each in one buffer.
struct Flats {
    net: FlatVars,
    ema: FlatVars,
}

/// The tensors every batch's loss needs: ᾱ per step and axis, the normalization, the b₀
/// scales and the physics-loss divisors.
fn loss_context(cfg: &Config, ck: &Checkpoint, device: Device) -> Result<LossCtx> {
    let schedule = Schedule::from_params(&ck.schedule)?;
    let ab: Vec<f32> = schedule
        .alpha_bar()
        .iter()
        .flat_map(|a| a.map(|v| v as f32))
        .collect();
    let (mean, std) = ck.norm.tensors(device);
    let b0 = Tensor::from_slice(&std::array::from_fn::<f32, 6, _>(|i| {
        (ck.sigma_b0[i] / ck.norm.std[i]) as f32
    }))
    .view([1, 6, 1])
    .to_device(device);
    let residual = ck.residual_norm.map(|r| {
        let (mean, std) = r.tensors(device);
        let b0_scale = Tensor::from_slice(&std::array::from_fn::<f32, 6, _>(|i| {
            (ck.sigma_b0[i] / r.std[i]) as f32
        }))
        .view([1, 6, 1])
        .to_device(device);
        ResidualCtx { mean, std, b0_scale }
    });
    Ok(LossCtx {
        ab: Tensor::from_slice(&ab)
            .view([schedule.steps() as i64, 6])
            .to_device(device),
        mean,
        std,
        b0_scale: b0,
        residual,
        scale: if cfg.loss.normalize {
            ck.physics_scale
        } else {
            [1.0, 1.0]
        },
        dt: ck.dt,
    })
}

/// The training windows (every `stride` samples) and the validation windows (one per
/// window length), on the device.
fn window_sets(
    cfg: &Config,
    ck: &Checkpoint,
    data: &TrainData,
    device: Device,
) -> Result<(WindowSet, Option<WindowSet>)> {
    let window = cfg.data.window;
    let rn = ck.residual_norm.as_ref();
    let ws = WindowSet::build(&data.train, &ck.norm, rn, window, cfg.data.stride)?;
    let ws = WindowSet {
        cond: ws.cond.to_device(device),
        target: ws.target.to_device(device),
    };
    let val = if data.val.is_empty() {
        None
    } else {
        let v = WindowSet::build(&data.val, &ck.norm, rn, window, window)?;
        Some(WindowSet {
            cond: v.cond.to_device(device),
            target: v.target.to_device(device),
        })
    };
    Ok((ws, val))
}

/// The sums of one epoch's losses (weighted by batch size), its last learning rate and the
/// windows it saw.
struct EpochSums {
    total: f64,
    simple: f64,
    smooth: f64,
    integral: f64,
    lowfreq: f64,
    lr: f64,
    windows: usize,
}

/// What the optimizer steps work on.
struct Trainer<'a> {
    cfg: &'a Config,
    nets: Nets,
    flat: Flats,
    opt: AdamW,
    ctx: LossCtx,
    ws: WindowSet,
    total_steps: u64,
}

impl Trainer<'_> {
    /// One epoch over the windows in `order`, a batch a step.
    #[allow(clippy::too_many_arguments)]
    fn epoch(
        &mut self,
        epoch: usize,
        last: usize,
        order: &[i64],
        physics: bool,
        rng: &mut ChaCha8Rng,
        ck: &mut Checkpoint,
        bar: &indicatif::ProgressBar,
    ) -> Result<EpochSums> {
        let (cfg, nets, flat, ctx, ws) = (self.cfg, &self.nets, &self.flat, &self.ctx, &self.ws);
        let device = ws.cond.device();
        let (mut s_tot, mut s_simple, mut s_smooth, mut s_int, mut s_lf) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let mut lr = 0.0;
        let mut windows_done = 0usize;
        let total_steps = self.total_steps;
        for chunk in order.chunks(cfg.train.batch) {
            let idx = Tensor::from_slice(chunk).to_device(device);
            let c = ws.cond.index_select(0, &idx);
            let x = ws.target.index_select(0, &idx);
            let l = batch_loss(cfg, &nets.net, ctx, &c, &x, rng, physics, true);
            flat.net.zero_grad();
            l.total.backward();
            flat.net.clip_grad_norm(cfg.train.grad_clip);
            lr = optim::lr_at(
                ck.state.step,
                total_steps,
                cfg.train.lr,
                cfg.train.warmup_steps as u64,
                cfg.train.lr_min_frac,
            );
            self.opt.step(&flat.net, lr);
            optim::ema_update(&flat.ema, &flat.net, cfg.train.ema_decay, ck.state.step);
            ck.state.step += 1;
            let tot = l.total.double_value(&[]);
            if !tot.is_finite() {
                return Err(ModelError::Data(format!(
                    "loss became {tot} at epoch {epoch}, step {}; lower train.lr",
                    ck.state.step
                )));
            }
            let m = chunk.len() as f64;
            s_tot += tot * m;
            s_simple += l.simple * m;
            s_smooth += l.smooth * m;
            s_int += l.integral * m;
            s_lf += l.lowfreq * m;
            windows_done += chunk.len();
            bar.inc(1);
            bar.set_message(format!(
                "epoch {epoch}/{last} loss {tot:.4} simple {:.4} smooth {:.2e} integral {:.2e}",
                l.simple, l.smooth, l.integral
            ));
        }
        Ok(EpochSums {
            total: s_tot,
            simple: s_simple,
            smooth: s_smooth,
            integral: s_int,
            lowfreq: s_lf,
            lr,
            windows: windows_done,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_low_frequency_term_is_the_variance_of_white_error_and_k_c2_of_a_constant() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let (b, l, k) = (64i64, 200i64, 50i64);
        let white = Tensor::from_slice(&normals(&mut rng, (b * 6 * l) as usize)).view([b, 6, l]) * 0.3;
        let got = lowfreq_term(&white, k).mean(Kind::Float).double_value(&[]);
        // 64 × 6 × 4 block means, each of variance 0.09/k: the estimate is within a few per cent.
        assert!((got - 0.09).abs() < 0.01, "{got}");
        let c = Tensor::full([2, 6, l], 0.2, (Kind::Float, Device::Cpu));
        let got = lowfreq_term(&c, k);
        for i in 0..2 {
            assert!((got.double_value(&[i]) - 50.0 * 0.04).abs() < 1e-5);
        }
    }
}
