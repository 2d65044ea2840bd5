//! Mechanization throughput (one core, 200 Hz increments of a moving, turning vehicle) and the
//! cost of exact ideal-increment generation from analytic and 1 kHz spline trajectories.
//! Run: `cargo bench -p vimu-core --bench mechanization`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use nalgebra::Vector3;
use std::hint::black_box;
use vimu_core::{
    AnalyticTrajectory, Euler, Geodetic, IncrementSample, Mechanizer, NavState, Quadrature, SplineTrajectory,
    ideal_increments, uniform_times,
};

fn increments(n: usize, dt: f64) -> Vec<IncrementSample> {
    // Slowly varying rates and forces, so that every term of the algorithm does real work.
    (1..=n)
        .map(|k| {
            let t = k as f64 * dt;
            let w = Vector3::new(
                0.01 * (0.7 * t).sin(),
                0.02 * (0.3 * t).cos(),
                0.1 * (0.1 * t).sin(),
            );
            let f = Vector3::new(0.5 * (0.2 * t).sin(), 0.3 * (0.5 * t).cos(), -9.79);
            IncrementSample {
                t,
                dt,
                dtheta: w * dt,
                dvel: f * dt,
            }
        })
        .collect()
}

fn bench_mechanization(c: &mut Criterion) {
    let n = 10_000;
    let incs = increments(n, 0.005);
    let start = NavState {
        t: 0.0,
        pos: Geodetic::from_degrees(30.5, 114.3, 20.0),
        vel_ned: Vector3::new(10.0, 2.0, 0.0),
        att: Euler::from_degrees(0.5, 1.0, 30.0).to_quat(),
    };
    let mut g = c.benchmark_group("mechanization");
    g.throughput(Throughput::Elements(n as u64));
    g.bench_function("ned_two_sample_10k_steps", |b| {
        b.iter(|| {
            let mut m = Mechanizer::new(start);
            for s in &incs {
                m.update(black_box(s)).unwrap();
            }
            black_box(*m.state())
        })
    });
    g.finish();
}

fn bench_ideal_increments(c: &mut Criterion) {
    // The simulator's inner loop: exact increments (2 sub-steps x 5-point Gauss-Legendre).
    let n = 1_000;
    let tr = AnalyticTrajectory::test_drive();
    let times = uniform_times(100.0, 0.005, n).unwrap();
    // The same path as 1 kHz local samples through the spline trajectory.
    let samples = tr
        .local_samples(&uniform_times(99.0, 0.001, 7000).unwrap(), false)
        .unwrap();
    let sp = SplineTrajectory::from_local(tr.frame(), &samples).unwrap();
    let mut g = c.benchmark_group("ideal_increments");
    g.throughput(Throughput::Elements(n as u64));
    g.bench_function("analytic_1k_at_200hz", |b| {
        b.iter(|| ideal_increments(&tr, black_box(&times), Quadrature::default()).unwrap())
    });
    g.bench_function("spline_1khz_1k_at_200hz", |b| {
        b.iter(|| ideal_increments(&sp, black_box(&times), Quadrature::default()).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench_mechanization, bench_ideal_increments);
criterion_main!(benches);
