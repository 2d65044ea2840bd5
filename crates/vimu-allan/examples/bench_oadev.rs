//! Times `allan_deviation_many` (overlapping, octave grid) on raw little-endian f64 channels
//! written by `experiments/allan/bench.py`, and writes the deviations for comparison.
//!
//! `cargo run --release -p vimu-allan --example bench_oadev -- DATA.f64 CHANNELS RATE_HZ OUT.csv`
use std::io::Write;
use std::time::Instant;

use vimu_allan::{AllanOptions, allan_deviation, allan_deviation_many};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 5 {
        return Err("usage: bench_oadev DATA.f64 CHANNELS RATE_HZ OUT.csv".into());
    }
    let bytes = std::fs::read(&a[1])?;
    let channels: usize = a[2].parse()?;
    let rate: f64 = a[3].parse()?;
    let values: Vec<f64> = bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
        .collect();
    let n = values.len() / channels;
    let chans: Vec<&[f64]> = values.chunks_exact(n).collect();
    let opts = AllanOptions::default();
    // Best of three, all channels in parallel threads (one per core).
    let mut best = f64::INFINITY;
    let mut curves = Vec::new();
    for _ in 0..3 {
        let t = Instant::now();
        curves = allan_deviation_many(&chans, rate, &opts)?;
        best = best.min(t.elapsed().as_secs_f64());
    }
    let t = Instant::now();
    for c in &chans {
        allan_deviation(c, rate, &opts)?;
    }
    let single = t.elapsed().as_secs_f64();
    let mut out = std::io::BufWriter::new(std::fs::File::create(&a[4])?);
    writeln!(out, "channel,tau_s,adev")?;
    for (i, c) in curves.iter().enumerate() {
        for p in &c.points {
            writeln!(out, "{i},{},{:e}", p.tau, p.adev)?;
        }
    }
    println!("vimu_parallel_s {best:.4}");
    println!("vimu_single_thread_s {single:.4}");
    println!(
        "samples_per_channel {n} channels {channels} taus {}",
        curves[0].points.len()
    );
    Ok(())
}
